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

/// Whole-world states (robot and cube) where `approach` hands over under
/// the arrival rule ([`crate::tasks::approach::arrival_error`] within
/// `radius` m, the trunk slower than `speed` m/s, the joints within `pose`
/// rad of the default pose), for cubes placed
/// uniformly within `placement_radius` m of the base (at least 0.3 m off):
/// the starts the STI appendix describes with the target's position kept,
/// so scoop_toss starts where approach leaves it. One episode per seed
/// `seed..seed + episodes`; episodes that fall or do not arrive within
/// `time_limit` s leave no state.
pub fn arrival_states(
    approach: &PolicyNetwork,
    (radius, speed, pose): (f32, f32, f32),
    placement_radius: f32,
    episodes: u64,
    time_limit: f32,
    seed: u64,
) -> Vec<crate::world::Snapshot> {
    use rayon::prelude::*;
    let mut cfg = SceneConfig {
        placement: crate::config::Placement::AroundBase { radius: placement_radius, min: 0.3 },
        ..SceneConfig::default()
    };
    cfg.episode.load_time_limit = f32::INFINITY;
    cfg.episode.timeout = f32::INFINITY;
    let rule = crate::tasks::approach::Arrival::fixed(radius, speed, pose);
    (seed..seed + episodes)
        .into_par_iter()
        .map_init(
            || approach.clone(),
            |net, s| {
                let mut w = crate::world::World::new(cfg.clone(), s);
                let mut info = w.current_info();
                let mut act = [0.0; NUM_JOINTS];
                for _ in 0..(time_limit / scoop_toss::robot::CONTROL_DT) as usize {
                    if rule.reached_in(0, &w, 0, &info.state.q) {
                        return Some(w.snapshot());
                    }
                    net.run(&info.observation, &mut act);
                    info = w.step(&act);
                    if info.fallen {
                        return None;
                    }
                }
                None
            },
        )
        .flatten()
        .collect()
}
