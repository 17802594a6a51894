//! Trains PPO on the point-mass task and prints the learning curve:
//! `cargo run -p scoop-ppo --release --example train_point_mass -- [iterations] [envs] [seed]`.

use scoop_ppo::point_mass::PointMass;
use scoop_ppo::{PpoConfig, Trainer};

fn main() {
    let args: Vec<usize> = std::env::args().skip(1).map(|a| a.parse().expect("numbers")).collect();
    let iterations = args.first().copied().unwrap_or(100);
    let envs = args.get(1).copied().unwrap_or(64);
    let seed = args.get(2).copied().unwrap_or(3) as u64;
    let cfg = PpoConfig { seed, actor_hidden: vec![32, 32], critic_hidden: vec![32, 32], ..PpoConfig::default() };
    let mut trainer = Trainer::new(PointMass::new(envs, seed + 2), cfg).expect("valid config");
    let start = std::time::Instant::now();
    for _ in 0..iterations {
        let s = trainer.iterate();
        println!(
            "iter {:4} return {:7.2} len {:5.1} success {:4.2} value {:.4} surr {:+.4} kl {:.4} lr {:.1e} std {:.3} t {:.2}s",
            s.iteration,
            s.mean_episode_return.unwrap_or(f32::NAN),
            s.mean_episode_length.unwrap_or(f32::NAN),
            s.success_rate.unwrap_or(f32::NAN),
            s.value_loss,
            s.surrogate_loss,
            s.kl,
            s.learning_rate,
            s.action_std,
            start.elapsed().as_secs_f32()
        );
    }
}
