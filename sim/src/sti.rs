//! Skill Transition-Based Initialization (STI; paper, section 3.2 and
//! appendix D): robot states collected at random time points of one
//! expert's rollouts, from which the *other* expert's fine-tuning episodes
//! start, so each expert learns to take over from where the other leaves
//! the robot.
//!
//! A buffer holds only the robot's state ([`RobotSnapshot`]); goals are
//! sampled as in the initial training ([`crate::world::World`] places the
//! objects anew around the restored robot). It is rebuilt, deterministically,
//! from the expert's model file and a seed rather than stored: the model
//! file is 0.2 MB, 10 000 states are 8 MB.

use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};
use scoop_toss::model::{Model, Role};
use scoop_toss::policy::PolicyNetwork;
use scoop_toss::robot::NUM_JOINTS;

use crate::config::SceneConfig;
use crate::vec_env::VecEnv;
use crate::world::RobotSnapshot;

/// States per buffer (paper: 10 000).
pub const STI_STATES: usize = 10_000;

/// Robot states of one expert's rollouts.
#[derive(Clone, Debug, PartialEq)]
pub struct StiBuffer {
    /// The states.
    pub states: Vec<RobotSnapshot>,
    /// Which expert produced them, and its model's content hash.
    pub source: String,
}

impl StiBuffer {
    /// The state an episode seed selects (`None` when empty).
    pub fn pick(&self, seed: u64) -> Option<&RobotSnapshot> {
        if self.states.is_empty() {
            return None;
        }
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed ^ 0x5354_495f_5049_434b);
        Some(&self.states[rng.random_range(0..self.states.len())])
    }
}

/// Rolls `model` (role `role`) out in `scene` on `worlds` parallel worlds
/// (episodes restart when they end) and keeps the robot's state at random
/// time points (each step with probability `rate`, never a fallen state)
/// until `states` are kept.
pub fn collect(
    model: &Model,
    role: Role,
    scene: SceneConfig,
    states: usize,
    worlds: usize,
    rate: f32,
    seed: u64,
) -> Result<StiBuffer, String> {
    let net = PolicyNetwork::new(model, role).map_err(|e| e.to_string())?;
    let mut nets = vec![net; worlds];
    let mut env = VecEnv::new(scene, worlds, seed);
    env.auto_reset = false;
    let mut obs: Vec<_> = env.reset_all_to(&vec![0; worlds]).iter().map(|i| i.observation).collect();
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let mut actions = vec![[0.0f32; NUM_JOINTS]; worlds];
    let mut out = Vec::with_capacity(states);
    // A policy that falls at once everywhere would never fill the buffer.
    let max_steps = 200 * states.div_ceil(worlds).max(1) * ((1.0 / rate.max(1e-3)) as usize).max(1);
    for _ in 0..max_steps {
        for i in 0..worlds {
            nets[i].run(&obs[i], &mut actions[i]);
        }
        let infos = env.step(&actions);
        for (i, info) in infos.iter().enumerate() {
            obs[i] = info.observation;
            if !info.fallen && out.len() < states && rng.random_range(0.0..1.0f32) < rate {
                out.push(env.worlds()[i].robot_snapshot());
            }
            if info.done.is_some() {
                obs[i] = env.reset(i).observation;
            }
        }
        if out.len() >= states {
            return Ok(StiBuffer {
                states: out,
                source: format!("{} {}", role.name(), model.content_hash().unwrap_or_default()),
            });
        }
    }
    Err(format!(
        "STI collection from {}: only {} of {states} standing states in {max_steps} steps",
        role.name(),
        out.len()
    ))
}
