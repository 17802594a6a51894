//! Training-step timing at batch 4096 (legged_gym's 4096 envs):
//! `cargo run -p scoop-ppo --release --example step_bench -- [batch] [reps] [threads]`.
//!
//! Prints p10/p50/p90 milliseconds of
//! - one MLP step: 49-256-128-64-12 ELU forward + backward + global-norm
//!   clip + Adam;
//! - one PPO mini-batch step: actor and critic forward + backward through
//!   the full loss, clip, Adam over all parameters.

use std::time::Instant;

use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};
use scoop_ppo::actor_critic::ActorCritic;
use scoop_ppo::adam::{Adam, clip_grad_norm};
use scoop_ppo::loss::{Batch, Grads, LossWorkspace, ppo_loss};
use scoop_ppo::mlp::{Mlp, MlpCache};
use scoop_ppo::{PpoConfig, Trainer, point_mass::PointMass};

fn percentiles(mut ms: Vec<f64>) -> String {
    ms.sort_by(f64::total_cmp);
    let p = |q: f64| ms[((ms.len() - 1) as f64 * q).round() as usize];
    format!("p10 {:.2} p50 {:.2} p90 {:.2} ms", p(0.1), p(0.5), p(0.9))
}

fn time(reps: usize, mut f: impl FnMut()) -> Vec<f64> {
    for _ in 0..3 {
        f();
    }
    (0..reps)
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_secs_f64() * 1e3
        })
        .collect()
}

fn main() {
    let args: Vec<usize> = std::env::args().skip(1).map(|a| a.parse().expect("numbers")).collect();
    let batch = args.first().copied().unwrap_or(4096);
    let reps = args.get(1).copied().unwrap_or(30);
    let threads = args.get(2).copied().unwrap_or(1);
    let (od, ad) = (49, 12);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
    let obs: Vec<f32> = (0..batch * od).map(|_| rng.random_range(-1.0f32..1.0)).collect();

    // MLP step.
    let mut net = Mlp::new(&[od, 256, 128, 64, ad], &mut rng);
    let mut cache = MlpCache::with_threads(threads);
    let mut grad = vec![0.0; net.num_params()];
    let d_out: Vec<f32> = (0..batch * ad).map(|_| rng.random_range(-1.0f32..1.0) / batch as f32).collect();
    let mut adam = Adam::new(net.num_params(), 0.9, 0.999, 1e-8);
    let ms = time(reps, || {
        net.forward(&obs, batch, &mut cache);
        net.backward(&mut cache, &d_out, &mut grad);
        clip_grad_norm(&mut [&mut grad], 1.0);
        let s = adam.begin_step(1e-4);
        adam.update(s, 0, net.params_mut(), &grad);
    });
    println!("mlp step (fwd+bwd+clip+adam), batch {batch}, {threads} thread(s): {}", percentiles(ms));

    // PPO mini-batch step.
    let cfg = PpoConfig::default();
    let mut ac = ActorCritic::new(od, ad, &cfg.actor_hidden, &cfg.critic_hidden, 1.0, &mut rng);
    let v = |rng: &mut Xoshiro256PlusPlus, n: usize| (0..n).map(|_| rng.random_range(-1.0f32..1.0)).collect::<Vec<_>>();
    let (actions, old_mean) = (v(&mut rng, batch * ad), v(&mut rng, batch * ad));
    let (old_lp, old_values, adv, ret) =
        (v(&mut rng, batch), v(&mut rng, batch), v(&mut rng, batch), v(&mut rng, batch));
    let old_lp: Vec<f32> = old_lp.iter().map(|x| x - 16.0).collect();
    let old_std = vec![1.0; ad];
    let mut ws = LossWorkspace::with_threads(threads);
    let mut grads = Grads::zeros(&ac);
    let mut adam = Adam::new(ac.num_params(), 0.9, 0.999, 1e-8);
    let ms = time(reps, || {
        let b = Batch {
            obs: &obs,
            actions: &actions,
            old_log_prob: &old_lp,
            old_mean: &old_mean,
            old_std: &old_std,
            old_values: &old_values,
            advantages: &adv,
            returns: &ret,
        };
        ppo_loss(&ac, &b, &cfg, &mut ws, Some(&mut grads));
        clip_grad_norm(&mut [&mut grads.actor, &mut grads.critic, &mut grads.log_std], 1.0);
        let s = adam.begin_step(1e-4);
        let (na, nc) = (grads.actor.len(), grads.critic.len());
        adam.update(s, 0, ac.actor.params_mut(), &grads.actor);
        adam.update(s, na, ac.critic.params_mut(), &grads.critic);
        adam.update(s, na + nc, &mut ac.log_std, &grads.log_std);
    });
    println!("ppo mini-batch step (actor+critic), batch {batch}, {threads} thread(s): {}", percentiles(ms));

    // Trainer overhead on a trivial environment: 4096 worlds x 24 steps,
    // default networks and update (5 epochs x 4 mini-batches of 24576).
    let mut t = Trainer::new(PointMass::new(4096, 1), PpoConfig { num_threads: threads, ..PpoConfig::default() })
        .expect("valid");
    t.iterate();
    let s = t.iterate();
    println!(
        "trainer iteration, 4096 point masses x 24 steps: collect {:.2} s, update {:.2} s, {:.0} steps/s",
        s.collect_s, s.update_s, s.steps_per_s
    );
}
