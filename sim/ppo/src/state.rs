//! The trainer's state between iterations: what a checkpoint stores beside
//! the config (networks, optimizer, learning rate, counters, the random
//! stream and the worlds' running episodes).

use rand::rngs::Xoshiro256PlusPlus;
use serde::{Deserialize, Serialize};

use crate::actor_critic::ActorCritic;
use crate::adam::Adam;

/// Everything that carries over between iterations (and into checkpoints).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrainerState {
    /// Networks and log-std.
    pub ac: ActorCritic,
    /// Optimizer moments and step count.
    pub adam: Adam,
    /// Current learning rate (moves under [`crate::config::Schedule::Adaptive`]).
    pub learning_rate: f32,
    /// Iterations completed.
    pub iteration: u64,
    /// Environment steps taken (summed over worlds).
    pub total_steps: u64,
    /// The random stream (action noise, shuffles).
    pub rng: Xoshiro256PlusPlus,
    /// Current observations `[N][obs_dim]`.
    pub obs: Vec<f32>,
    /// Return so far of each world's running episode (raw rewards).
    pub episode_return: Vec<f32>,
    /// Length so far of each world's running episode.
    pub episode_length: Vec<u32>,
}
