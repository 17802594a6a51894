//! The actor-critic of rsl_rl: separate actor and critic MLPs and a learned,
//! state-independent Gaussian action noise.
//!
//! The noise is parameterized by its log (rsl_rl's `noise_std_type = "log"`)
//! so the std stays positive whatever the optimizer does; with
//! `init_noise_std` 1.0 it starts at 0.

use rand::Rng;
use serde::{Deserialize, Serialize};

use crate::mlp::{ImportError, Mlp};

/// `0.5 * ln(2 pi)`, the constant of the Gaussian log-density.
pub const HALF_LN_2PI: f32 = 0.918_938_5;

/// Actor, critic and log-std: everything the optimizer trains.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ActorCritic {
    /// obs -> action mean.
    pub actor: Mlp,
    /// obs -> value (one output).
    pub critic: Mlp,
    /// Log of the action std, one per action dimension.
    pub log_std: Vec<f32>,
}

impl ActorCritic {
    /// Fresh networks `obs_dim -> hidden.. -> act_dim` and `-> 1`, actor first
    /// from `rng`, then critic.
    pub fn new<R: Rng + ?Sized>(
        obs_dim: usize,
        act_dim: usize,
        actor_hidden: &[usize],
        critic_hidden: &[usize],
        init_noise_std: f32,
        rng: &mut R,
    ) -> Self {
        let dims = |hidden: &[usize], out: usize| {
            let mut d = vec![obs_dim];
            d.extend_from_slice(hidden);
            d.push(out);
            d
        };
        let actor = Mlp::new(&dims(actor_hidden, act_dim), rng);
        let critic = Mlp::new(&dims(critic_hidden, 1), rng);
        Self { actor, critic, log_std: vec![init_noise_std.ln(); act_dim] }
    }

    /// Replaces the actor by an imported one (a warm start); it must map the
    /// same observation and action widths.
    pub fn set_actor(&mut self, actor: Mlp) -> Result<(), ImportError> {
        if actor.in_dim() != self.actor.in_dim() || actor.out_dim() != self.actor.out_dim() {
            return Err(ImportError::Shape(0));
        }
        self.actor = actor;
        Ok(())
    }

    /// Observation width.
    pub fn obs_dim(&self) -> usize {
        self.actor.in_dim()
    }

    /// Action width.
    pub fn act_dim(&self) -> usize {
        self.actor.out_dim()
    }

    /// Total trainable values: actor, critic, log-std (the order of the
    /// optimizer's flat state and of [`crate::loss::Grads`]).
    pub fn num_params(&self) -> usize {
        self.actor.num_params() + self.critic.num_params() + self.log_std.len()
    }

    /// Action std, `exp(log_std)`.
    pub fn std(&self) -> Vec<f32> {
        self.log_std.iter().map(|l| l.exp()).collect()
    }

    /// Entropy of the action distribution (the same for every state):
    /// `sum_j (0.5 + 0.5 ln(2 pi) + log_std_j)`.
    pub fn entropy(&self) -> f32 {
        self.log_std.iter().map(|l| 0.5 + HALF_LN_2PI + l).sum()
    }
}

/// Log-density of `action` under N(`mean`, diag(`std`^2)), with
/// `log_std = ln std`, summed over dimensions.
pub fn log_prob(action: &[f32], mean: &[f32], std: &[f32], log_std: &[f32]) -> f32 {
    let mut s = 0.0f32;
    for (((a, m), sd), ls) in action.iter().zip(mean).zip(std).zip(log_std) {
        let z = (a - m) / sd;
        s += -0.5 * z * z - ls - HALF_LN_2PI;
    }
    s
}
