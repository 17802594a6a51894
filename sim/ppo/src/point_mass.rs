//! A small continuous-control task for tests and smoke runs: `N` point
//! masses on a plane, each to be driven to a goal given in its observation.
//!
//! - Observation (6): position, velocity, goal - position.
//! - Action (2): force, clipped to [-1, 1] per axis.
//! - Dynamics: `v <- 0.9 v + 0.1 * 2 a`, `p <- p + 0.1 v` (damped, so a
//!   constant push saturates at speed 2).
//! - Reward: progress plus closeness, `(d_prev - d) * 10 + 0.1 * (1 - min(d, 1))`
//!   (shaped: every step towards the goal pays), and
//!   `-0.01 |a|^2` against thrashing.
//! - Episodes: 50 steps (time-out, with terminal observation), or failure
//!   when the mass leaves the 3 x 3 arena around the origin (reward -1).
//!   Start and goal uniform in [-1, 1]^2. Success: within 0.1 of the goal
//!   when the episode ends.
//!
//! Each world has its own random stream, so results do not depend on how
//! worlds are stepped.

use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};
use serde::{Deserialize, Serialize};

use crate::env::{EpisodeEnd, StepOut, VecEnv};

/// Steps per episode.
pub const EPISODE_STEPS: u32 = 50;
/// Observation width.
pub const OBS_DIM: usize = 6;
/// Action width.
pub const ACT_DIM: usize = 2;

/// One world.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct World {
    pos: [f32; 2],
    vel: [f32; 2],
    goal: [f32; 2],
    steps: u32,
    rng: Xoshiro256PlusPlus,
}

impl World {
    fn reset(&mut self) {
        let mut u = || self.rng.random_range(-1.0f32..1.0);
        self.pos = [u(), u()];
        self.goal = [u(), u()];
        self.vel = [0.0; 2];
        self.steps = 0;
    }

    fn dist(&self) -> f32 {
        ((self.goal[0] - self.pos[0]).powi(2) + (self.goal[1] - self.pos[1]).powi(2)).sqrt()
    }

    fn observe(&self, out: &mut [f32]) {
        out.copy_from_slice(&[
            self.pos[0],
            self.pos[1],
            self.vel[0],
            self.vel[1],
            self.goal[0] - self.pos[0],
            self.goal[1] - self.pos[1],
        ]);
    }
}

/// The vectorized point-mass task.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PointMass {
    worlds: Vec<World>,
}

impl PointMass {
    /// `n` worlds seeded from `seed` (world `i` from `seed` mixed with `i`;
    /// `seed_from_u64` runs SplitMix64, so neighbouring worlds get unrelated
    /// streams).
    pub fn new(n: usize, seed: u64) -> Self {
        let worlds = (0..n as u64)
            .map(|i| {
                let rng = Xoshiro256PlusPlus::seed_from_u64(seed ^ i.wrapping_mul(0x9E37_79B9_7F4A_7C15));
                World { pos: [0.0; 2], vel: [0.0; 2], goal: [0.0; 2], steps: 0, rng }
            })
            .collect();
        Self { worlds }
    }
}

impl VecEnv for PointMass {
    fn num_envs(&self) -> usize {
        self.worlds.len()
    }

    fn obs_dim(&self) -> usize {
        OBS_DIM
    }

    fn act_dim(&self) -> usize {
        ACT_DIM
    }

    fn provides_terminal_obs(&self) -> bool {
        true
    }

    fn reset_all(&mut self, obs: &mut [f32]) {
        for (w, o) in self.worlds.iter_mut().zip(obs.chunks_exact_mut(OBS_DIM)) {
            w.reset();
            w.observe(o);
        }
    }

    fn step(&mut self, actions: &[f32], out: &mut StepOut) {
        for (i, (w, a)) in self.worlds.iter_mut().zip(actions.chunks_exact(ACT_DIM)).enumerate() {
            let a = [a[0].clamp(-1.0, 1.0), a[1].clamp(-1.0, 1.0)];
            let before = w.dist();
            for ((v, p), a) in w.vel.iter_mut().zip(w.pos.iter_mut()).zip(a) {
                *v = 0.9 * *v + 0.2 * a;
                *p += 0.1 * *v;
            }
            w.steps += 1;
            let d = w.dist();
            let failed = w.pos[0].abs() > 1.5 || w.pos[1].abs() > 1.5;
            let timed_out = !failed && w.steps >= EPISODE_STEPS;
            let mut r = (before - d) * 10.0 + 0.1 * (1.0 - d.min(1.0)) - 0.01 * (a[0] * a[0] + a[1] * a[1]);
            if failed {
                r -= 1.0;
            }
            out.rewards[i] = r;
            out.dones[i] = failed || timed_out;
            out.time_outs[i] = timed_out;
            let o = &mut out.obs[i * OBS_DIM..(i + 1) * OBS_DIM];
            if failed || timed_out {
                if timed_out && !out.terminal_obs.is_empty() {
                    w.observe(&mut out.terminal_obs[i * OBS_DIM..(i + 1) * OBS_DIM]);
                }
                out.episodes.push(EpisodeEnd { env: i, success: Some(d < 0.1), metrics: vec![("final_distance", d)] });
                w.reset();
            }
            w.observe(o);
        }
    }

    fn save_state(&self) -> Option<Vec<u8>> {
        bincode::serde::encode_to_vec(self, bincode::config::standard()).ok()
    }

    fn load_state(&mut self, state: &[u8]) -> Result<(), String> {
        let (me, _): (Self, usize) =
            bincode::serde::decode_from_slice(state, bincode::config::standard()).map_err(|e| e.to_string())?;
        if me.worlds.len() != self.worlds.len() {
            return Err(format!("state has {} worlds, this environment {}", me.worlds.len(), self.worlds.len()));
        }
        *self = me;
        Ok(())
    }
}
