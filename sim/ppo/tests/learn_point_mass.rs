//! PPO learns the point-mass task (see `scoop_ppo::point_mass`).
//!
//! Criterion, on the deterministic policy (actor mean) over 256 fresh
//! episodes: mean return >= RETURN_THRESHOLD and success (ending within 0.1
//! of the goal) >= SUCCESS_THRESHOLD, checked every 10 iterations. For
//! scale: doing nothing scores 0.9 with no success (printed by the test);
//! driving straight to the goal and holding there ~14-15.

use scoop_ppo::point_mass::{EPISODE_STEPS, PointMass};
use scoop_ppo::{PpoConfig, StepOut, Trainer, VecEnv};

const RETURN_THRESHOLD: f32 = 13.5;
const SUCCESS_THRESHOLD: f32 = 0.95;
const MAX_ITERATIONS: usize = 200;

/// Mean return and success rate of `policy` over the first episode of
/// each of `n` fresh worlds.
fn evaluate(n: usize, mut policy: impl FnMut(&[f32]) -> Vec<f32>) -> (f32, f32) {
    let mut env = PointMass::new(n, 12345);
    let mut obs = vec![0.0; n * env.obs_dim()];
    env.reset_all(&mut obs);
    let mut out = StepOut::new(n, env.obs_dim(), true);
    let (mut ret, mut live, mut success) = (vec![0.0f32; n], vec![true; n], vec![false; n]);
    for _ in 0..EPISODE_STEPS {
        out.episodes.clear();
        env.step(&policy(&obs), &mut out);
        for i in 0..n {
            if live[i] {
                ret[i] += out.rewards[i];
            }
        }
        for e in &out.episodes {
            if live[e.env] {
                success[e.env] = e.success == Some(true);
                live[e.env] = false;
            }
        }
        obs.copy_from_slice(&out.obs);
    }
    (ret.iter().sum::<f32>() / n as f32, success.iter().filter(|&&s| s).count() as f32 / n as f32)
}

/// Trains with `seed` until the criterion holds; returns the iteration.
fn train(seed: u64) -> Option<usize> {
    let cfg = PpoConfig { seed, actor_hidden: vec![32, 32], critic_hidden: vec![32, 32], ..PpoConfig::default() };
    let mut trainer = Trainer::new(PointMass::new(64, seed + 2), cfg).unwrap();
    let start = std::time::Instant::now();
    for it in 1..=MAX_ITERATIONS {
        let s = trainer.iterate();
        if !it.is_multiple_of(10) {
            continue;
        }
        let (ret, success) = evaluate(256, |obs| trainer.act_mean(obs, obs.len() / 6));
        println!(
            "seed {seed} iter {it:3}: eval return {ret:6.2} success {success:.2} | train return {:6.2} kl {:.4} lr {:.1e} std {:.2} | {:.1} s",
            s.mean_episode_return.unwrap_or(f32::NAN),
            s.kl,
            s.learning_rate,
            s.action_std,
            start.elapsed().as_secs_f32()
        );
        if ret >= RETURN_THRESHOLD && success >= SUCCESS_THRESHOLD {
            return Some(it);
        }
    }
    None
}

#[test]
fn ppo_learns_point_mass() {
    let (zero_ret, zero_success) = evaluate(256, |obs| vec![0.0; obs.len() / 3]);
    println!("do-nothing policy: return {zero_ret:.2}, success {zero_success:.2}");
    // Three seeds, so a lucky one cannot carry the test.
    for seed in [3, 4, 5] {
        let reached = train(seed);
        assert!(
            reached.is_some(),
            "seed {seed}: never reached return {RETURN_THRESHOLD} / success {SUCCESS_THRESHOLD}"
        );
    }
}
