//! Backward passes against central finite differences of independent f64
//! reference implementations (so the difference quotient itself is exact to
//! ~1e-9 and the comparison measures the f32 analytic gradient).
//!
//! Tolerance: |analytic - numeric| <= 2e-6 + 1e-4 |numeric| per parameter.
//! Measured: max absolute error ~5e-8 (MLP) and ~8e-8 (PPO loss), the f32
//! rounding of the analytic path.

use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};
use scoop_ppo::PpoConfig;
use scoop_ppo::actor_critic::ActorCritic;
use scoop_ppo::loss::{Batch, Grads, LossWorkspace, ppo_loss};
use scoop_ppo::mlp::{Mlp, MlpCache};

const H: f64 = 1e-6;

/// f64 forward of one sample through flat MLP parameters (same layout as
/// `Mlp::params`), libm `exp_m1` for the ELU.
fn forward64(dims: &[usize], p: &[f64], x: &[f64]) -> Vec<f64> {
    let mut x = x.to_vec();
    let mut off = 0;
    for l in 0..dims.len() - 1 {
        let (i, o) = (dims[l], dims[l + 1]);
        let (w, b) = (&p[off..off + i * o], &p[off + i * o..off + i * o + o]);
        off += i * o + o;
        let mut y: Vec<f64> = (0..o).map(|r| b[r] + (0..i).map(|c| w[r * i + c] * x[c]).sum::<f64>()).collect();
        if l + 2 < dims.len() {
            y.iter_mut().for_each(|v| *v = if *v > 0.0 { *v } else { v.exp_m1() });
        }
        x = y;
    }
    x
}

/// Asserts one parameter's gradient; `worst` keeps (max error / tolerance,
/// max absolute error).
fn check(name: &str, analytic: f32, numeric: f64, worst: &mut (f64, f64)) {
    let err = (analytic as f64 - numeric).abs();
    let tol = 2e-6 + 1e-4 * numeric.abs();
    *worst = (worst.0.max(err / tol), worst.1.max(err));
    assert!(err <= tol, "{name}: analytic {analytic} vs numeric {numeric} (err {err:.2e}, tol {tol:.2e})");
}

#[test]
fn mlp_backward_matches_finite_differences() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
    let dims = [5, 9, 6, 3];
    let net = Mlp::new(&dims, &mut rng);
    let batch = 4;
    let x: Vec<f32> = (0..batch * 5).map(|_| rng.random_range(-2.0f32..2.0)).collect();
    // L = sum c * y, so dL/dy = c.
    let c: Vec<f32> = (0..batch * 3).map(|_| rng.random_range(-1.0f32..1.0)).collect();
    let mut cache = MlpCache::default();
    net.forward(&x, batch, &mut cache);
    let mut grad = vec![0.0; net.num_params()];
    net.backward(&mut cache, &c, &mut grad);

    let p64: Vec<f64> = net.params().iter().map(|&v| v as f64).collect();
    let loss = |p: &[f64]| -> f64 {
        (0..batch)
            .map(|b| {
                let xb: Vec<f64> = x[b * 5..b * 5 + 5].iter().map(|&v| v as f64).collect();
                forward64(&dims, p, &xb).iter().zip(&c[b * 3..b * 3 + 3]).map(|(y, &c)| y * c as f64).sum::<f64>()
            })
            .sum()
    };
    let mut worst = (0.0, 0.0);
    for k in 0..p64.len() {
        let (mut hi, mut lo) = (p64.clone(), p64.clone());
        hi[k] += H;
        lo[k] -= H;
        let numeric = (loss(&hi) - loss(&lo)) / (2.0 * H);
        check(&format!("param {k}"), grad[k], numeric, &mut worst);
    }
    println!("mlp: {} parameters, worst error / tolerance {:.2e}, max abs error {:.2e}", p64.len(), worst.0, worst.1);
}

/// The rsl_rl loss in f64 from flat parameters.
#[allow(clippy::too_many_arguments)]
fn ppo_loss64(ac: &ActorCritic, actor: &[f64], critic: &[f64], log_std: &[f64], b: &Batch<'_>, cfg: &PpoConfig) -> f64 {
    let (od, ad, n) = (ac.obs_dim(), ac.act_dim(), b.len());
    let half_ln_2pi = 0.5 * (2.0 * std::f64::consts::PI).ln();
    let eps = cfg.clip_param as f64;
    let (mut surr, mut vl) = (0.0, 0.0);
    for i in 0..n {
        let obs: Vec<f64> = b.obs[i * od..(i + 1) * od].iter().map(|&v| v as f64).collect();
        let mu = forward64(ac.actor.dims(), actor, &obs);
        let v = forward64(ac.critic.dims(), critic, &obs)[0];
        let lp: f64 = (0..ad)
            .map(|j| {
                let z = (b.actions[i * ad + j] as f64 - mu[j]) / log_std[j].exp();
                -0.5 * z * z - log_std[j] - half_ln_2pi
            })
            .sum();
        let (adv, r) = (b.advantages[i] as f64, (lp - b.old_log_prob[i] as f64).exp());
        surr += (-adv * r).max(-adv * r.clamp(1.0 - eps, 1.0 + eps));
        let (vo, ret) = (b.old_values[i] as f64, b.returns[i] as f64);
        let vc = vo + (v - vo).clamp(-eps, eps);
        vl += ((v - ret).powi(2)).max((vc - ret).powi(2));
    }
    let ent: f64 = log_std.iter().map(|l| 0.5 + half_ln_2pi + l).sum();
    surr / n as f64 + cfg.value_loss_coef as f64 * vl / n as f64 - cfg.entropy_coef as f64 * ent
}

#[test]
fn ppo_loss_gradient_matches_finite_differences() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(11);
    let (od, ad, n) = (4, 3, 16);
    let mut ac = ActorCritic::new(od, ad, &[8, 6], &[7], 1.0, &mut rng);
    ac.log_std = vec![-0.3, 0.1, 0.4];
    let cfg = PpoConfig { entropy_coef: 0.05, ..PpoConfig::default() };
    let obs: Vec<f32> = (0..n * od).map(|_| rng.random_range(-1.5f32..1.5)).collect();
    let actions: Vec<f32> = (0..n * ad).map(|_| rng.random_range(-2.0f32..2.0)).collect();
    // Old log-probs around the current ones, so ratios land both inside and
    // well outside the clip range (never within 1e-3 of its ends, where a
    // central difference would straddle the kink).
    let mut ws = LossWorkspace::default();
    let mut cache = MlpCache::default();
    let mean = ac.actor.forward(&obs, n, &mut cache).to_vec();
    let std = ac.std();
    let old_log_prob: Vec<f32> = (0..n)
        .map(|i| {
            let lp = scoop_ppo::actor_critic::log_prob(
                &actions[i * ad..(i + 1) * ad],
                &mean[i * ad..(i + 1) * ad],
                &std,
                &ac.log_std,
            );
            let shift = [-0.6f32, -0.1, 0.0, 0.1, 0.6][i % 5];
            lp + shift
        })
        .collect();
    let values = ac.critic.forward(&obs, n, &mut cache).to_vec();
    let old_values: Vec<f32> = values.iter().enumerate().map(|(i, v)| v + [-0.5f32, 0.05, 0.5][i % 3]).collect();
    let returns: Vec<f32> = (0..n).map(|_| rng.random_range(-1.0f32..1.0)).collect();
    let advantages: Vec<f32> = (0..n).map(|_| rng.random_range(-1.5f32..1.5)).collect();
    let old_mean: Vec<f32> = mean.iter().map(|m| m + 0.1).collect();
    let old_std: Vec<f32> = std.iter().map(|s| s * 1.1).collect();
    let batch = Batch {
        obs: &obs,
        actions: &actions,
        old_log_prob: &old_log_prob,
        old_mean: &old_mean,
        old_std: &old_std,
        old_values: &old_values,
        advantages: &advantages,
        returns: &returns,
    };
    let mut grads = Grads::zeros(&ac);
    let stats = ppo_loss(&ac, &batch, &cfg, &mut ws, Some(&mut grads));
    assert!(stats.kl > 0.0);

    let to64 = |v: &[f32]| v.iter().map(|&x| x as f64).collect::<Vec<f64>>();
    let (a64, c64, l64) = (to64(ac.actor.params()), to64(ac.critic.params()), to64(&ac.log_std));
    let reference = ppo_loss64(&ac, &a64, &c64, &l64, &batch, &cfg);
    assert!((reference - stats.loss as f64).abs() < 1e-4, "loss {} vs f64 {reference}", stats.loss);

    let mut worst = (0.0, 0.0);
    for j in 0..ad {
        let (mut hi, mut lo) = (l64.clone(), l64.clone());
        hi[j] += H;
        lo[j] -= H;
        let num = (ppo_loss64(&ac, &a64, &c64, &hi, &batch, &cfg) - ppo_loss64(&ac, &a64, &c64, &lo, &batch, &cfg))
            / (2.0 * H);
        check(&format!("log_std {j}"), grads.log_std[j], num, &mut worst);
    }
    for k in (0..a64.len()).step_by(7) {
        let (mut hi, mut lo) = (a64.clone(), a64.clone());
        hi[k] += H;
        lo[k] -= H;
        let num = (ppo_loss64(&ac, &hi, &c64, &l64, &batch, &cfg) - ppo_loss64(&ac, &lo, &c64, &l64, &batch, &cfg))
            / (2.0 * H);
        check(&format!("actor {k}"), grads.actor[k], num, &mut worst);
    }
    for k in (0..c64.len()).step_by(5) {
        let (mut hi, mut lo) = (c64.clone(), c64.clone());
        hi[k] += H;
        lo[k] -= H;
        let num = (ppo_loss64(&ac, &a64, &hi, &l64, &batch, &cfg) - ppo_loss64(&ac, &a64, &lo, &l64, &batch, &cfg))
            / (2.0 * H);
        check(&format!("critic {k}"), grads.critic[k], num, &mut worst);
    }
    println!("ppo loss: worst error / tolerance {:.2e}, max abs error {:.2e}", worst.0, worst.1);
}
