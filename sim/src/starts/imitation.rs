//! Learning from the scripted demonstration ([`crate::tasks::scripted::demo_targets`]:
//! the ground scoop and the toss): recording (observation, action) pairs with
//! noise injected into the executed actions (DART, Laskey et al. 2017: the
//! recorded states then include the drift a learned policy will meet, each
//! labelled with the demonstration's action at that time), and behaviour
//! cloning of the contract's 49-input actor on them, a warm start for PPO.

use rand::SeedableRng;
use rand::rngs::Xoshiro256PlusPlus;
use rand_distr::{Distribution, Normal};
use rayon::prelude::*;
use scoop_toss::observation::OBS_DIM;
use scoop_toss::robot::{ACTION_CLIP, NUM_JOINTS};

use crate::physics::config::SceneConfig;
use crate::physics::world::World;
use crate::tasks::scripted::{DEMO_STEPS, action_for_targets};

/// Recorded pairs: network inputs (scaled as in training) and the
/// demonstration's actions.
#[derive(Clone, Debug, Default)]
pub struct DemoData {
    /// `[n][OBS_DIM]`, scaled by [`crate::tasks::training_scales`].
    pub obs: Vec<f32>,
    /// `[n][NUM_JOINTS]`: the demonstration's action at each step.
    pub actions: Vec<f32>,
    /// Rollouts recorded.
    pub rollouts: usize,
    /// Of them, rollouts in which the robot fell (recording stops there).
    pub falls: usize,
    /// Of them, rollouts that loaded the cube despite the noise.
    pub loads: usize,
}

impl DemoData {
    /// Number of pairs.
    pub fn len(&self) -> usize {
        self.actions.len() / NUM_JOINTS
    }

    /// Whether nothing was recorded.
    pub fn is_empty(&self) -> bool {
        self.actions.is_empty()
    }
}

/// Records `rollouts` runs of the demonstration from its first state (the
/// cube on the ground), each `DEMO_STEPS + hold` policy steps long, with
/// Gaussian noise of `noise_std` (action units) added to the executed action
/// (rollout 0 is noise-free).
pub fn record(noise_std: f32, rollouts: usize, hold: usize, seed: u64) -> DemoData {
    record_motion(&crate::tasks::scripted::Motion::DEMO, RecordStart::Demo, noise_std, rollouts, hold, seed, false)
}

/// Where a recorded rollout starts.
#[derive(Clone, Copy)]
pub enum RecordStart<'a> {
    /// The demonstration's first state (the cube 5 cm ahead of the settled
    /// scoop tip).
    Demo,
    /// The settled robot with the cube at (ahead, lateral, yaw) of the scoop
    /// tip ([`crate::tasks::scripted::world_with_cube_at`]).
    Cube(f32, f32, f32),
    /// A settled ground start as training draws it (`SceneConfig::settled_start`):
    /// the cube in the disc of this radius (m) around the demonstration's
    /// place, at a random yaw; a new draw for every rollout.
    Settled(f32),
    /// A ground start as the paper's placement draws it (the robot dropped
    /// from its start height at the default pose, the cube in the disc of
    /// this radius, m): the default pose is held for [`DROP_SETTLE_STEPS`]
    /// while the robot lands, then the motion runs.
    Dropped(f32),
    /// Whole-world states (e.g. [`crate::starts::sti::arrival_states`], where the
    /// approach expert hands over), rollout `r` from state `r % len`; the
    /// default pose is held for the given steps before the motion.
    States(&'a [crate::physics::world::Snapshot], usize),
}

impl core::fmt::Debug for RecordStart<'_> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::Demo => write!(f, "Demo"),
            Self::Cube(a, l, y) => write!(f, "Cube({a}, {l}, {y})"),
            Self::Settled(r) => write!(f, "Settled({r})"),
            Self::Dropped(r) => write!(f, "Dropped({r})"),
            Self::States(s, d) => write!(f, "States({} states, hold {d} steps)", s.len()),
        }
    }
}

/// Policy steps a dropped robot holds the default pose before the motion:
/// the robot of [`crate::tasks::scripted::world_with_cube_at`] (the demonstration's
/// start) is the dropped one after as many (its cube is placed after 25 of
/// them; the robot still sways then).
pub const DROP_SETTLE_STEPS: usize = 50;

/// [`record`] for any open-loop `motion` from `start`. With `only_loaded`,
/// the pairs of rollouts that did not load are left out (their counts
/// stay): the open-loop labels are then only those that led to a load from
/// where the noise had taken the robot.
pub fn record_motion(
    motion: &crate::tasks::scripted::Motion,
    start: RecordStart<'_>,
    noise_std: f32,
    rollouts: usize,
    hold: usize,
    seed: u64,
    only_loaded: bool,
) -> DemoData {
    let scales = crate::tasks::training_scales();
    // A fixed state every rollout restores, or a scene whose start each
    // rollout draws anew; then the steps to hold the default pose first.
    let one = |s: crate::physics::world::Snapshot| vec![s];
    let (fixed, cfg, delay) = match start {
        RecordStart::Demo => (one(crate::tasks::scripted::ground_scoop_starts()[0].clone()), SceneConfig::default(), 0),
        RecordStart::Cube(ahead, lateral, yaw) => {
            (one(crate::tasks::scripted::world_with_cube_at(ahead, lateral, yaw).snapshot()), SceneConfig::default(), 0)
        }
        RecordStart::Settled(r) => (Vec::new(), settled_config(r), 0),
        RecordStart::Dropped(r) => {
            (Vec::new(), SceneConfig { settled_start: false, ..settled_config(r) }, DROP_SETTLE_STEPS)
        }
        RecordStart::States(s, delay) => (s.to_vec(), SceneConfig::default(), delay),
    };
    let runs: Vec<(Vec<f32>, Vec<f32>, bool, bool)> = (0..rollouts)
        .into_par_iter()
        .map(|r| {
            let mut w = World::with_starts(
                cfg.clone(),
                crate::tasks::scripted::demonstration_starts(),
                seed.wrapping_add(r as u64),
            );
            if !fixed.is_empty() {
                w.restore(&fixed[r % fixed.len()]);
                w.start_fresh_episode();
            }
            let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed ^ (r as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15));
            let noise = Normal::new(0.0f32, noise_std.max(1e-12)).expect("finite std");
            let (mut obs, mut act) = (Vec::new(), Vec::new());
            let mut info = w.current_info();
            let (mut fell, mut loaded) = (false, false);
            for k in 0..delay + DEMO_STEPS + hold {
                let label = match k.checked_sub(delay) {
                    Some(k) => action_for_targets(&motion.targets(k)),
                    None => [0.0; NUM_JOINTS],
                };
                let mut x = [0.0; OBS_DIM];
                scales.apply(&info.observation, &mut x);
                obs.extend_from_slice(&x);
                act.extend_from_slice(&label);
                let mut a = label;
                if r > 0 && noise_std > 0.0 {
                    for v in &mut a {
                        *v = (*v + noise.sample(&mut rng)).clamp(-ACTION_CLIP, ACTION_CLIP);
                    }
                }
                info = w.step(&a);
                loaded |= info.metrics.load.is_some();
                if info.fallen {
                    fell = true;
                    break;
                }
            }
            (obs, act, fell, loaded)
        })
        .collect();
    let mut d = DemoData { rollouts, ..DemoData::default() };
    for (o, a, fell, loaded) in runs {
        if loaded || !only_loaded {
            d.obs.extend(o);
            d.actions.extend(a);
        }
        d.falls += fell as usize;
        d.loads += loaded as usize;
    }
    d
}

impl DemoData {
    /// Appends `other`'s pairs and counts.
    pub fn extend(&mut self, other: DemoData) {
        self.obs.extend(other.obs);
        self.actions.extend(other.actions);
        self.rollouts += other.rollouts;
        self.falls += other.falls;
        self.loads += other.loads;
    }
}

/// The scene of a settled ground start with the cube in the disc of
/// `radius` m (training's `--settled-start` at that curriculum radius).
pub fn settled_config(radius: f32) -> SceneConfig {
    SceneConfig {
        settled_start: true,
        placement: crate::physics::config::Placement::ScoopFront { radius },
        ..SceneConfig::default()
    }
}

/// Behaviour cloning: a fresh actor of the given hidden widths (seeded)
/// fitted to `data`; returns it and the per-epoch mean squared error.
pub fn clone_actor(
    data: &DemoData,
    hidden: &[usize],
    options: &scoop_ppo::regression::FitOptions,
    seed: u64,
) -> (scoop_toss::mlp::DenseMlp, Vec<f32>) {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let dims: Vec<usize> = core::iter::once(OBS_DIM).chain(hidden.iter().copied()).chain([NUM_JOINTS]).collect();
    let mut net = scoop_ppo::mlp::Mlp::new(&dims, &mut rng);
    let curve = scoop_ppo::regression::fit(&mut net, &data.obs, &data.actions, options, &mut rng);
    (net.to_dense(), curve)
}

/// Refits `mlp` from its current weights to all of `data` (`epochs`
/// passes, Adam at `learning_rate`, the other fit options their defaults),
/// as each round of self-imitation and DAgger does; returns the mean
/// squared error of the first and the last epoch.
pub fn refit(
    mlp: &mut scoop_ppo::mlp::Mlp,
    data: &DemoData,
    epochs: usize,
    learning_rate: f32,
    rng: &mut Xoshiro256PlusPlus,
) -> (f32, f32) {
    let o = scoop_ppo::regression::FitOptions { epochs, learning_rate, ..Default::default() };
    let curve = scoop_ppo::regression::fit(mlp, &data.obs, &data.actions, &o, rng);
    (curve.first().copied().unwrap_or(0.0), curve.last().copied().unwrap_or(0.0))
}

/// Outcomes of episodes from one start.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StartOutcome {
    /// Episodes run.
    pub trials: u64,
    /// Of them, episodes that loaded the cube.
    pub loads: u64,
    /// Of them, episodes in which the robot fell.
    pub falls: u64,
}

/// Outcomes of `net` from each demonstration state (`trials` episodes
/// each), then (the last entry) from `ground_trials` episodes with the cube
/// on the ground in the curriculum's disc of `ground_radius` m (0: level 0)
/// and the robot dropped at the default pose as training starts it (or
/// with `settled_start` from the settled robot, the cube at a random yaw);
/// Gaussian action noise `noise` (0: deterministic), `limit` s to load.
pub fn outcomes_by_start(
    net: &scoop_toss::policy::PolicyNetwork,
    noise: f32,
    trials: u64,
    limit: f32,
    ground_radius: f32,
    ground_trials: u64,
    settled_start: bool,
) -> Vec<StartOutcome> {
    let mut cfg = SceneConfig { settled_start, ..settled_config(ground_radius) };
    cfg.episode.load_time_limit = limit;
    let n = crate::tasks::scripted::DEMO_STATES;
    (0..=n)
        .map(|k| {
            let trials = if k < n { trials } else { ground_trials };
            let r: Vec<(bool, bool)> = (0..trials)
                .into_par_iter()
                .map_init(
                    || net.clone(),
                    |net, t| {
                        let mut w = World::with_starts(cfg.clone(), crate::tasks::scripted::demonstration_starts(), t);
                        if k < n {
                            w.start_from_demo(k);
                        }
                        let mut rng = Xoshiro256PlusPlus::seed_from_u64(t ^ ((k as u64) << 32));
                        let normal = Normal::new(0.0f32, noise.max(1e-12)).expect("finite std");
                        let mut info = w.current_info();
                        let mut a = [0.0; NUM_JOINTS];
                        while info.done.is_none() && info.metrics.load.is_none() {
                            net.run(&info.observation, &mut a);
                            if noise > 0.0 {
                                a.iter_mut().for_each(|v| *v += normal.sample(&mut rng));
                            }
                            info = w.step(&a);
                        }
                        (info.metrics.load.is_some(), info.metrics.fell)
                    },
                )
                .collect();
            StartOutcome {
                trials,
                loads: r.iter().filter(|x| x.0).count() as u64,
                falls: r.iter().filter(|x| x.1).count() as u64,
            }
        })
        .collect()
}

/// Self-imitation (filtered behaviour cloning, as in expert iteration):
/// rollouts of `net` from each of `states` (`per_state` times: the first
/// deterministic, the others with Gaussian action noise `noise`), `limit` s
/// each; the pairs (scaled observation, executed action) of the rollouts
/// that loaded without a fall, up to `hold` steps after the load, are kept.
/// Refitting the actor to them moves its mean towards the actions that
/// loaded from where it failed before. Counts cover every rollout.
pub fn record_successes(
    net: &scoop_toss::policy::PolicyNetwork,
    states: &[crate::physics::world::Snapshot],
    per_state: usize,
    noise: f32,
    limit: f32,
    hold: usize,
    seed: u64,
) -> DemoData {
    let scales = crate::tasks::training_scales();
    let steps = (limit / scoop_toss::robot::CONTROL_DT) as usize;
    let runs: Vec<(Vec<f32>, Vec<f32>, bool, bool)> = (0..states.len() * per_state)
        .into_par_iter()
        .map_init(
            || net.clone(),
            |net, r| {
                let mut w = World::new(SceneConfig::default(), 0);
                w.restore(&states[r / per_state]);
                w.start_fresh_episode();
                let noisy = r % per_state > 0 && noise > 0.0;
                let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed ^ (r as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15));
                let normal = Normal::new(0.0f32, noise.max(1e-12)).expect("finite std");
                let (mut obs, mut act) = (Vec::new(), Vec::new());
                let mut info = w.current_info();
                let mut a = [0.0; NUM_JOINTS];
                let mut left = None;
                for _ in 0..steps + hold {
                    let mut x = [0.0; OBS_DIM];
                    scales.apply(&info.observation, &mut x);
                    net.run(&info.observation, &mut a);
                    if noisy {
                        a.iter_mut().for_each(|v| *v = (*v + normal.sample(&mut rng)).clamp(-ACTION_CLIP, ACTION_CLIP));
                    }
                    obs.extend_from_slice(&x);
                    act.extend_from_slice(&a);
                    info = w.step(&a);
                    if info.fallen {
                        return (obs, act, true, false);
                    }
                    if left.is_none() && info.loaded {
                        left = Some(hold);
                    }
                    match &mut left {
                        Some(0) => break,
                        Some(n) => *n -= 1,
                        None if obs.len() >= steps * OBS_DIM => break,
                        None => {}
                    }
                }
                (obs, act, false, left.is_some())
            },
        )
        .collect();
    let mut d = DemoData { rollouts: runs.len(), ..DemoData::default() };
    for (o, a, fell, loaded) in runs {
        if loaded {
            d.obs.extend(o);
            d.actions.extend(a);
        }
        d.falls += fell as usize;
        d.loads += loaded as usize;
    }
    d
}

/// Loads and falls of `net` (deterministic) from each of `states`, `limit`
/// s each.
pub fn loads_from_states(
    net: &scoop_toss::policy::PolicyNetwork,
    states: &[crate::physics::world::Snapshot],
    limit: f32,
) -> StartOutcome {
    let d = record_successes(net, states, 1, 0.0, limit, 0, 0);
    StartOutcome { trials: d.rollouts as u64, loads: d.loads as u64, falls: d.falls as u64 }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tasks::scripted::demo_targets;

    #[test]
    fn noise_free_recording_is_the_demonstration_and_loads() {
        let d = record(0.0, 1, 10, 1);
        assert_eq!(d.len(), DEMO_STEPS + 10);
        assert_eq!((d.falls, d.loads), (0, 1));
        assert_eq!(&d.actions[..NUM_JOINTS], &action_for_targets(&demo_targets(0)));
        assert!(d.obs.iter().all(|x| x.is_finite()));
    }

    #[test]
    fn settled_recordings_draw_a_new_cube_each_rollout() {
        let d = record_motion(&crate::tasks::scripted::Motion::DEMO, RecordStart::Settled(0.02), 0.0, 2, 0, 3, false);
        assert_eq!(d.len(), 2 * DEMO_STEPS);
        assert_eq!(d.falls, 0);
        // Same robot, same first action, another cube: the first
        // observations differ only in the object's channels.
        let (a, b) = (&d.obs[..OBS_DIM], &d.obs[DEMO_STEPS * OBS_DIM..][..OBS_DIM]);
        assert_eq!(&d.actions[..NUM_JOINTS], &d.actions[DEMO_STEPS * NUM_JOINTS..][..NUM_JOINTS]);
        assert_ne!(a, b);
    }
}
