//! The PPO loss of rsl_rl and its hand-written gradient:
//!
//! `loss = surrogate + value_loss_coef * value_loss - entropy_coef * entropy`
//!
//! - surrogate: `mean(max(-A r, -A clamp(r, 1 - eps, 1 + eps)))`, with
//!   `r = exp(log_prob - old_log_prob)`;
//! - value loss, clipped: `mean(max((V - R)^2, (V_c - R)^2))`,
//!   `V_c = V_old + clamp(V - V_old, -eps, eps)`; unclipped `mean((R - V)^2)`;
//! - entropy of the Gaussian (state independent).
//!
//! Gradients follow PyTorch's autograd conventions at the kinks, so this
//! matches rsl_rl step for step: `max` sends the gradient to the larger
//! argument and splits it in half on a tie; `clamp` passes it where the
//! input lies inside the closed interval.

use crate::actor_critic::{ActorCritic, HALF_LN_2PI};
use crate::config::PpoConfig;
use crate::mlp::MlpCache;

/// One mini-batch of `n` transitions. Rows are row-major.
#[derive(Clone, Copy, Debug)]
pub struct Batch<'a> {
    /// Observations `[n][obs_dim]`.
    pub obs: &'a [f32],
    /// Actions taken `[n][act_dim]`.
    pub actions: &'a [f32],
    /// Their log-probabilities under the rollout policy `[n]`.
    pub old_log_prob: &'a [f32],
    /// The rollout policy's action means `[n][act_dim]`.
    pub old_mean: &'a [f32],
    /// The rollout policy's std `[act_dim]` (state independent, so one row
    /// serves the whole rollout).
    pub old_std: &'a [f32],
    /// The rollout critic's values `[n]`.
    pub old_values: &'a [f32],
    /// Advantages `[n]` (normalized or not, as the trainer chose).
    pub advantages: &'a [f32],
    /// Returns (value targets) `[n]`.
    pub returns: &'a [f32],
}

impl Batch<'_> {
    /// Number of transitions.
    pub fn len(&self) -> usize {
        self.returns.len()
    }

    /// Whether the batch is empty.
    pub fn is_empty(&self) -> bool {
        self.returns.is_empty()
    }
}

/// dLoss/dParams, split like [`ActorCritic`].
#[derive(Clone, Debug, PartialEq)]
pub struct Grads {
    /// Actor gradient (flat, as [`crate::mlp::Mlp::params`]).
    pub actor: Vec<f32>,
    /// Critic gradient.
    pub critic: Vec<f32>,
    /// log-std gradient.
    pub log_std: Vec<f32>,
}

impl Grads {
    /// Zeroed gradients shaped like `ac`.
    pub fn zeros(ac: &ActorCritic) -> Self {
        Self {
            actor: vec![0.0; ac.actor.num_params()],
            critic: vec![0.0; ac.critic.num_params()],
            log_std: vec![0.0; ac.log_std.len()],
        }
    }
}

/// Loss terms of one mini-batch (as rsl_rl logs them).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LossStats {
    /// The total loss that was differentiated.
    pub loss: f32,
    /// Clipped surrogate loss.
    pub surrogate: f32,
    /// Value loss.
    pub value: f32,
    /// Mean entropy.
    pub entropy: f32,
    /// Mean KL(old || new) with rsl_rl's formula (with its `+ 1e-5` inside
    /// the log), from the parameters before this mini-batch's step.
    pub kl: f32,
}

/// Buffers reused across mini-batches.
#[derive(Clone, Debug, Default)]
pub struct LossWorkspace {
    actor: MlpCache,
    critic: MlpCache,
    d_mean: Vec<f32>,
    d_value: Vec<f32>,
}

impl LossWorkspace {
    /// A workspace whose matmuls use up to `threads` rayon threads.
    pub fn with_threads(threads: usize) -> Self {
        Self { actor: MlpCache::with_threads(threads), critic: MlpCache::with_threads(threads), ..Self::default() }
    }
}

/// Gradient weights of `max(a, b)` w.r.t. `(a, b)` (PyTorch: all to the
/// larger, half each on a tie).
fn max_weights(a: f32, b: f32) -> (f32, f32) {
    if a > b {
        (1.0, 0.0)
    } else if a < b {
        (0.0, 1.0)
    } else {
        (0.5, 0.5)
    }
}

/// Computes the loss on `batch`; with `grads`, also writes its gradient
/// there (overwriting).
pub fn ppo_loss(
    ac: &ActorCritic,
    batch: &Batch<'_>,
    cfg: &PpoConfig,
    ws: &mut LossWorkspace,
    grads: Option<&mut Grads>,
) -> LossStats {
    let n = batch.len();
    let ad = ac.act_dim();
    assert!(n > 0, "empty mini-batch");
    assert_eq!(batch.obs.len(), n * ac.obs_dim(), "obs must be [n][obs_dim]");
    assert_eq!(batch.actions.len(), n * ad, "actions must be [n][act_dim]");
    assert_eq!(batch.old_mean.len(), n * ad, "old_mean must be [n][act_dim]");
    assert_eq!(batch.old_std.len(), ad, "old_std must be [act_dim]");
    for (name, v) in
        [("old_log_prob", batch.old_log_prob), ("old_values", batch.old_values), ("advantages", batch.advantages)]
    {
        assert_eq!(v.len(), n, "{name} must be [n]");
    }
    let inv_n = 1.0 / n as f32;
    let eps = cfg.clip_param;
    let std = ac.std();

    let mean = ac.actor.forward(batch.obs, n, &mut ws.actor);
    let values = ac.critic.forward(batch.obs, n, &mut ws.critic);

    // Sums in f64: the logged means stay accurate for large batches, and
    // the order is fixed, so they are reproducible too.
    let (mut surr_sum, mut value_sum, mut kl_sum) = (0.0f64, 0.0f64, 0.0f64);
    ws.d_mean.resize(n * ad, 0.0);
    ws.d_value.resize(n, 0.0);
    let mut d_log_std = vec![0.0f64; ad];
    #[expect(clippy::needless_range_loop, reason = "one index into eight parallel per-transition arrays")]
    for i in 0..n {
        let row = i * ad..(i + 1) * ad;
        let (a, mu, old_mu) = (&batch.actions[row.clone()], &mean[row.clone()], &batch.old_mean[row.clone()]);

        // Log-probability under the current policy and KL(old || new).
        let mut lp = 0.0f32;
        let mut kl = 0.0f32;
        for j in 0..ad {
            let z = (a[j] - mu[j]) / std[j];
            lp += -0.5 * z * z - ac.log_std[j] - HALF_LN_2PI;
            let (so, dm) = (batch.old_std[j], old_mu[j] - mu[j]);
            kl += (std[j] / so + 1.0e-5).ln() + (so * so + dm * dm) / (2.0 * std[j] * std[j]) - 0.5;
        }
        kl_sum += kl as f64;

        // Clipped surrogate.
        let adv = batch.advantages[i];
        let ratio = (lp - batch.old_log_prob[i]).exp();
        let clamped = ratio.clamp(1.0 - eps, 1.0 + eps);
        let (s1, s2) = (-adv * ratio, -adv * clamped);
        surr_sum += s1.max(s2) as f64;
        let (w1, w2) = max_weights(s1, s2);
        let inside = if (1.0 - eps..=1.0 + eps).contains(&ratio) { 1.0 } else { 0.0 };
        // dL/dlp = dL/dratio * ratio.
        let g_lp = inv_n * ratio * (w1 * -adv + w2 * -adv * inside);
        for j in 0..ad {
            let z = (a[j] - mu[j]) / std[j];
            // dlp/dmu = (a - mu) / std^2; dlp/dlog_std = z^2 - 1.
            ws.d_mean[i * ad + j] = g_lp * z / std[j];
            d_log_std[j] += (g_lp * (z * z - 1.0)) as f64;
        }

        // Value loss.
        let (v, v_old, ret) = (values[i], batch.old_values[i], batch.returns[i]);
        let g_v = if cfg.use_clipped_value_loss {
            let v_clipped = v_old + (v - v_old).clamp(-eps, eps);
            let (l1, l2) = ((v - ret) * (v - ret), (v_clipped - ret) * (v_clipped - ret));
            value_sum += l1.max(l2) as f64;
            let (w1, w2) = max_weights(l1, l2);
            let inside = if (-eps..=eps).contains(&(v - v_old)) { 1.0 } else { 0.0 };
            w1 * 2.0 * (v - ret) + w2 * 2.0 * (v_clipped - ret) * inside
        } else {
            value_sum += ((ret - v) * (ret - v)) as f64;
            2.0 * (v - ret)
        };
        ws.d_value[i] = cfg.value_loss_coef * inv_n * g_v;
    }

    let surrogate = (surr_sum / n as f64) as f32;
    let value = (value_sum / n as f64) as f32;
    let entropy = ac.entropy();
    let stats = LossStats {
        loss: surrogate + cfg.value_loss_coef * value - cfg.entropy_coef * entropy,
        surrogate,
        value,
        entropy,
        kl: (kl_sum / n as f64) as f32,
    };

    if let Some(g) = grads {
        ac.actor.backward(&mut ws.actor, &ws.d_mean, &mut g.actor);
        ac.critic.backward(&mut ws.critic, &ws.d_value, &mut g.critic);
        // The entropy bonus adds -entropy_coef to every log-std gradient
        // (d entropy / d log_std_j = 1).
        for (g, d) in g.log_std.iter_mut().zip(&d_log_std) {
            *g = *d as f32 - cfg.entropy_coef;
        }
    }
    stats
}
