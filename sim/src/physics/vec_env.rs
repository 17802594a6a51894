//! N independent worlds stepped in parallel with rayon, shaped for an RL
//! trainer.
//!
//! Determinism: each world is a separate rapier3d world stepped by one
//! thread at a time (rapier's own `parallel` feature is off), and every
//! episode's randomness comes from a seed derived from (base seed, world
//! index, episode count). Results are therefore bit-identical for a given
//! seed whatever the thread count or scheduling.

use rayon::prelude::*;
use scoop_toss::robot::NUM_JOINTS;

use crate::physics::config::SceneConfig;
use crate::physics::world::{RobotSnapshot, Snapshot, StartStates, StepInfo, World};

/// Derives the seed of episode `episode` of world `world` (SplitMix64 of the
/// combination: neighbouring worlds get unrelated streams).
pub fn episode_seed(seed: u64, world: usize, episode: u64) -> u64 {
    let mut z = seed ^ (world as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ episode.wrapping_mul(0xD1B5_4A32_D192_ED03);
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The vectorized environment.
pub struct VecEnv {
    seed: u64,
    worlds: Vec<World>,
    episodes: Vec<u64>,
    /// Reset a world automatically when its episode ends: the returned info
    /// then holds the *final* step's metrics and `done`, but its observation
    /// is the first one of the new episode (the usual vectorized-env
    /// convention).
    pub auto_reset: bool,
}

impl VecEnv {
    /// `n` worlds of `config`, reset with seeds derived from `seed`.
    pub fn new(config: SceneConfig, n: usize, seed: u64) -> Self {
        Self::with_starts(config, StartStates::default(), n, seed)
    }

    /// `n` worlds of `config` drawing their starts from `starts`, reset with
    /// seeds derived from `seed`.
    pub fn with_starts(config: SceneConfig, starts: StartStates, n: usize, seed: u64) -> Self {
        let worlds = (0..n)
            .into_par_iter()
            .map(|i| World::with_starts(config.clone(), starts.clone(), episode_seed(seed, i, 0)))
            .collect();
        Self { seed, worlds, episodes: vec![0; n], auto_reset: true }
    }

    /// Gives every world `starts` (from each one's next reset on).
    pub fn set_starts(&mut self, starts: &StartStates) {
        for w in &mut self.worlds {
            w.set_starts(starts.clone());
        }
    }

    /// Number of worlds.
    pub fn len(&self) -> usize {
        self.worlds.len()
    }

    /// Whether there are no worlds.
    pub fn is_empty(&self) -> bool {
        self.worlds.is_empty()
    }

    /// The worlds (read-only).
    pub fn worlds(&self) -> &[World] {
        &self.worlds
    }

    /// World `i`, mutable (curriculum updates via `set_config`, scripted
    /// tests).
    pub fn world_mut(&mut self, i: usize) -> &mut World {
        &mut self.worlds[i]
    }

    /// Steps every world with its action, in parallel on the current rayon
    /// pool.
    ///
    /// # Panics
    /// If `actions.len()` differs from the number of worlds.
    pub fn step(&mut self, actions: &[[f32; NUM_JOINTS]]) -> Vec<StepInfo> {
        assert_eq!(actions.len(), self.worlds.len(), "one action per world");
        let seed = self.seed;
        let auto = self.auto_reset;
        self.worlds
            .par_iter_mut()
            .zip(self.episodes.par_iter_mut())
            .zip(actions.par_iter())
            .enumerate()
            .map(|(i, ((w, ep), a))| {
                let info = w.step(a);
                if auto && info.done.is_some() {
                    *ep += 1;
                    let fresh = w.reset(episode_seed(seed, i, *ep));
                    StepInfo { observation: fresh.observation, state: fresh.state, ..info }
                } else {
                    info
                }
            })
            .collect()
    }

    /// How many resets each world has had (its episode number): with the
    /// seed this is all a freshly reset world depends on, so it is what a
    /// trainer checkpoint stores.
    pub fn episode_counts(&self) -> &[u64] {
        &self.episodes
    }

    /// Resets every world in parallel into episode `counts[i]` (the
    /// counters are set to them): `reset_all_to(&counts)` after a save of
    /// [`VecEnv::episode_counts`] recreates the same worlds bit for bit.
    ///
    /// # Panics
    /// If `counts.len()` differs from the number of worlds.
    pub fn reset_all_to(&mut self, counts: &[u64]) -> Vec<StepInfo> {
        assert_eq!(counts.len(), self.worlds.len(), "one episode count per world");
        self.episodes.copy_from_slice(counts);
        let seed = self.seed;
        self.worlds
            .par_iter_mut()
            .zip(counts.par_iter())
            .enumerate()
            .map(|(i, (w, &ep))| w.reset(episode_seed(seed, i, ep)))
            .collect()
    }

    /// Applies `config` to every world (takes effect at each world's next
    /// reset): curriculum updates.
    pub fn set_config(&mut self, config: &crate::physics::config::SceneConfig) {
        for w in &mut self.worlds {
            w.set_config(config.clone());
        }
    }

    /// Resets world `i` to a new episode.
    pub fn reset(&mut self, i: usize) -> StepInfo {
        self.episodes[i] += 1;
        self.worlds[i].reset(episode_seed(self.seed, i, self.episodes[i]))
    }

    /// Resets world `i` into a stored robot state (STI), objects sampled anew.
    pub fn reset_to(&mut self, i: usize, robot: &RobotSnapshot) -> StepInfo {
        self.episodes[i] += 1;
        self.worlds[i].reset_to(robot, episode_seed(self.seed, i, self.episodes[i]))
    }

    /// Full snapshot of world `i`.
    pub fn snapshot(&self, i: usize) -> Snapshot {
        self.worlds[i].snapshot()
    }

    /// Restores world `i` from a full snapshot.
    pub fn restore(&mut self, i: usize, snapshot: &Snapshot) {
        self.worlds[i].restore(snapshot)
    }
}
