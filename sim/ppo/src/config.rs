//! All hyperparameters in one serializable struct, defaulting to rsl_rl's
//! legged-robot settings (the paper trains with rsl_rl's PPO).

use serde::{Deserialize, Serialize};

/// How the learning rate changes during training.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Schedule {
    /// Constant at [`PpoConfig::learning_rate`].
    Fixed,
    /// rsl_rl's KL-adaptive rule, applied before every mini-batch step:
    /// `lr /= 1.5` if KL > 2 * desired, `lr *= 1.5` if 0 < KL < desired / 2,
    /// clamped to `[lr_min, lr_max]`.
    Adaptive,
}

/// PPO and network hyperparameters. `Default` gives rsl_rl's values.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct PpoConfig {
    /// Seed of the trainer's random stream (initial weights, action noise,
    /// mini-batch shuffles).
    pub seed: u64,
    /// Rollout length per environment per iteration.
    pub num_steps_per_env: usize,
    /// Hidden widths of the actor.
    pub actor_hidden: Vec<usize>,
    /// Hidden widths of the critic.
    pub critic_hidden: Vec<usize>,
    /// Initial action standard deviation (the log-std parameter starts at
    /// its log).
    pub init_noise_std: f32,
    /// Discount.
    pub gamma: f32,
    /// GAE lambda.
    pub lam: f32,
    /// PPO ratio clip, also the value clip.
    pub clip_param: f32,
    /// Weight of the value loss.
    pub value_loss_coef: f32,
    /// Clipped value loss (rsl_rl `use_clipped_value_loss`).
    pub use_clipped_value_loss: bool,
    /// Weight of the entropy bonus.
    pub entropy_coef: f32,
    /// Passes over each rollout.
    pub num_learning_epochs: usize,
    /// Mini-batches per pass.
    pub num_mini_batches: usize,
    /// Global gradient-norm clip.
    pub max_grad_norm: f32,
    /// Clip the actor's (with the noise std) and the critic's gradients to
    /// `max_grad_norm` each, not together (rsl_rl clips them together: a
    /// value loss in the thousands then scales the actor's share down by
    /// whatever the critic's gradient is that mini-batch).
    pub separate_grad_clip: bool,
    /// A fixed learning rate for the critic; `None`: the actor's (adaptive)
    /// one, as rsl_rl (whose KL-driven rate then also slows the critic).
    pub critic_learning_rate: Option<f32>,
    /// Initial (and, with [`Schedule::Fixed`], constant) learning rate.
    pub learning_rate: f32,
    /// Learning-rate schedule.
    pub schedule: Schedule,
    /// KL target of [`Schedule::Adaptive`].
    pub desired_kl: f32,
    /// Lower clamp of the adaptive learning rate.
    pub lr_min: f32,
    /// Upper clamp of the adaptive learning rate.
    pub lr_max: f32,
    /// Normalize advantages over the whole rollout (rsl_rl's default).
    pub normalize_advantage: bool,
    /// Adam beta1.
    pub adam_beta1: f32,
    /// Adam beta2.
    pub adam_beta2: f32,
    /// Adam epsilon.
    pub adam_eps: f32,
    /// Threads the network matmuls may use (rayon's global pool). Results
    /// are bit-reproducible for a given thread count (in practice for any:
    /// the threads split output tiles, never a sum).
    pub num_threads: usize,
}

impl Default for PpoConfig {
    fn default() -> Self {
        Self {
            seed: 1,
            num_steps_per_env: 24,
            actor_hidden: scoop_toss::model::HIDDEN.to_vec(),
            critic_hidden: scoop_toss::model::HIDDEN.to_vec(),
            init_noise_std: 1.0,
            gamma: 0.99,
            lam: 0.95,
            clip_param: 0.2,
            value_loss_coef: 1.0,
            use_clipped_value_loss: true,
            entropy_coef: 0.01,
            num_learning_epochs: 5,
            num_mini_batches: 4,
            max_grad_norm: 1.0,
            separate_grad_clip: false,
            critic_learning_rate: None,
            learning_rate: 1e-3,
            schedule: Schedule::Adaptive,
            desired_kl: 0.01,
            lr_min: 1e-5,
            lr_max: 1e-2,
            normalize_advantage: true,
            adam_beta1: 0.9,
            adam_beta2: 0.999,
            adam_eps: 1e-8,
            num_threads: 1,
        }
    }
}

impl PpoConfig {
    /// Checks the values make sense together; the trainer refuses a config
    /// that fails.
    pub fn validate(&self) -> Result<(), String> {
        let pos = |name: &str, v: f32| if v > 0.0 && v.is_finite() { Ok(()) } else { Err(format!("{name} = {v}")) };
        pos("init_noise_std", self.init_noise_std)?;
        pos("learning_rate", self.learning_rate)?;
        pos("clip_param", self.clip_param)?;
        pos("max_grad_norm", self.max_grad_norm)?;
        pos("desired_kl", self.desired_kl)?;
        if !(0.0..=1.0).contains(&self.gamma) || !(0.0..=1.0).contains(&self.lam) {
            return Err(format!("gamma {} and lam {} must lie in [0, 1]", self.gamma, self.lam));
        }
        if self.num_steps_per_env == 0 || self.num_learning_epochs == 0 || self.num_mini_batches == 0 {
            return Err("num_steps_per_env, num_learning_epochs and num_mini_batches must be positive".into());
        }
        if !(self.lr_min > 0.0 && self.lr_min <= self.lr_max) {
            return Err(format!("need 0 < lr_min {} <= lr_max {}", self.lr_min, self.lr_max));
        }
        if self.actor_hidden.contains(&0) || self.critic_hidden.contains(&0) {
            return Err("hidden widths must be positive".into());
        }
        Ok(())
    }
}
