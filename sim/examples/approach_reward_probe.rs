//! Sizes the approach reward's terms in this sim: mean of each weighted
//! term over worlds stepped with Gaussian actions of a given std (0 =
//! standing at the default pose). Used to choose the r_reg option.
//!
//! `cargo run -p scoop-sim --release --example approach_reward_probe -- 0.5`

use rand::SeedableRng;
use rand::rngs::Xoshiro256PlusPlus;
use rand_distr::{Distribution, Normal};
use scoop_sim::VecEnv;
use scoop_sim::tasks::StepContext;
use scoop_sim::tasks::approach::{Approach, ApproachOptions, ApproachWeights, reward_terms};
use scoop_toss::robot::NUM_JOINTS;

fn main() {
    let std: f32 = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(0.5);
    let (n, steps) = (64, 250);
    let task = Approach::new(ApproachOptions { terminate_on_fall: true, ..Default::default() });
    let mut env = VecEnv::new(task.scene_with_radius(5.0), n, 1);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(2);
    let noise = Normal::new(0.0, std.max(1e-9)).unwrap();
    let mut prev_a = vec![[0.0f32; NUM_JOINTS]; n];
    let mut prev_dq: Vec<_> = env.worlds().iter().map(|w| w.joint_state().1).collect();
    let mut sums = [0.0f64; 5];
    let mut count = 0usize;
    let mut falls = 0usize;
    for _ in 0..steps {
        let actions: Vec<[f32; NUM_JOINTS]> =
            (0..n).map(|_| core::array::from_fn(|_| if std > 0.0 { noise.sample(&mut rng) } else { 0.0 })).collect();
        let infos = env.step(&actions);
        for i in 0..n {
            let ctx = StepContext {
                info: &infos[i],
                world: &env.worlds()[i],
                action: &actions[i],
                prev_action: &prev_a[i],
                prev_dq: &prev_dq[i],
                prev_loaded_objects: 0,
            };
            let t = reward_terms(&ApproachWeights::PAPER, &Approach::new(ApproachOptions::default()).inputs(&ctx));
            if infos[i].done.is_none() {
                for (s, v) in sums.iter_mut().zip([t.velocity, t.heading, t.joint_acc, t.action_rate, t.torque]) {
                    *s += v as f64;
                }
                count += 1;
            } else {
                falls += 1;
            }
            prev_a[i] = actions[i];
            prev_dq[i] = infos[i].state.dq;
        }
    }
    let m: Vec<String> = sums.iter().map(|s| format!("{:.4}", s / count as f64)).collect();
    println!(
        "action std {std}: mean per step velocity {}, heading {}, joint_acc {}, action_rate {}, torque {} ({count} steps, {falls} ended)",
        m[0], m[1], m[2], m[3], m[4]
    );
}
