//! Skill Transition-Based Initialization (STI; paper, section 3.2 and
//! appendix D): robot states collected at random time points of one
//! expert's rollouts, from which the *other* expert's fine-tuning episodes
//! start, so each expert learns to take over from where the other leaves
//! the robot.
//!
//! A buffer holds only the robot's state ([`RobotSnapshot`]); goals are
//! sampled as in the initial training ([`crate::physics::world::World`] places the
//! objects anew around the restored robot). As an option ([`collect_arrivals`])
//! it holds whole worlds where approach handed over under an arrival rule,
//! the target kept where approach left it, so scoop_toss learns to start
//! where it will start on the robot. A buffer is rebuilt, deterministically,
//! from the expert's model file and a seed rather than stored: the model
//! file is 0.2 MB, 10 000 states are 8 MB.

use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};
use scoop_toss::model::{Model, Role};
use scoop_toss::policy::PolicyNetwork;
use scoop_toss::robot::NUM_JOINTS;

use crate::physics::config::SceneConfig;
use crate::physics::vec_env::VecEnv;
pub use crate::physics::world::starts::{StiBuffer, StiStart, Takeover};

/// States per buffer (paper: 10 000).
pub const STI_STATES: usize = 10_000;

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
) -> crate::Result<StiBuffer> {
    let net = PolicyNetwork::new(model, role).map_err(crate::Error::model(format!("STI source ({})", role.name())))?;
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
                worlds: Vec::new(),
                takeovers: Vec::new(),
                source: format!("{} {}", role.name(), model.content_hash().unwrap_or_default()),
            });
        }
    }
    Err(crate::Error::Collection(format!(
        "STI collection from {}: only {} of {states} standing states in {max_steps} steps",
        role.name(),
        out.len()
    )))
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
) -> Vec<crate::physics::world::Snapshot> {
    let rule = crate::tasks::approach::Arrival::fixed(radius, speed, pose);
    arrival_states_under(approach, &rule, placement_radius, episodes, time_limit, seed)
}

/// [`arrival_states`] under any fixed arrival rule, e.g. one whose disc
/// lies off the ready point ([`crate::tasks::approach::Arrival::offset`]:
/// where approach parks a cube it does not quite reach).
pub fn arrival_states_under(
    approach: &PolicyNetwork,
    rule: &crate::tasks::approach::Arrival,
    placement_radius: f32,
    episodes: u64,
    time_limit: f32,
    seed: u64,
) -> Vec<crate::physics::world::Snapshot> {
    use rayon::prelude::*;
    let mut cfg = SceneConfig {
        placement: crate::physics::config::Placement::AroundBase { radius: placement_radius, min: 0.3 },
        ..SceneConfig::default()
    };
    cfg.episode.load_time_limit = f32::INFINITY;
    cfg.episode.timeout = f32::INFINITY;
    (seed..seed + episodes)
        .into_par_iter()
        .map_init(
            || approach.clone(),
            |net, s| {
                let mut w = crate::physics::world::World::new(cfg.clone(), s);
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

/// An STI buffer of `states` whole worlds where `model` (approach) hands
/// over under the arrival rule `(radius, speed, pose)`, for cubes within
/// 1.5 m (Table 1's last curriculum radius): [`arrival_states`] over
/// episode seeds from `seed` on, in rounds, until enough arrived.
pub fn collect_arrivals(model: &Model, rule: (f32, f32, f32), states: usize, seed: u64) -> crate::Result<StiBuffer> {
    let net = PolicyNetwork::new(model, Role::Approach).map_err(crate::Error::model("STI source (approach)"))?;
    let round = (states as u64).max(64);
    let worlds = in_rounds(seed, round, states, |next| {
        arrival_states(&net, rule, ARRIVAL_PLACEMENT_RADIUS, round, ARRIVAL_TIME_LIMIT, next)
    })
    .map_err(|(got, tried)| {
        crate::Error::Collection(format!("STI arrivals: only {got} of {states} in {tried} approach episodes"))
    })?;
    Ok(StiBuffer {
        states: Vec::new(),
        worlds,
        takeovers: Vec::new(),
        source: format!(
            "approach {} arrivals within {} m below {} m/s, pose {} rad (seed {seed})",
            model.content_hash().unwrap_or_default(),
            rule.0,
            rule.1,
            rule.2
        ),
    })
}

/// Episodes in rounds of `round` seeds from `seed` on, `batch(first seed)`
/// giving what a round kept, until `want` are kept (then exactly `want`,
/// in seed order). A model that never gets there would never fill a
/// buffer: after 20 rounds, `Err((kept, episodes run))`.
fn in_rounds<T>(
    seed: u64,
    round: u64,
    want: usize,
    mut batch: impl FnMut(u64) -> Vec<T>,
) -> Result<Vec<T>, (usize, u64)> {
    let mut kept = Vec::with_capacity(want);
    for r in 0..20 {
        kept.extend(batch(seed + r * round));
        if kept.len() >= want {
            kept.truncate(want);
            return Ok(kept);
        }
    }
    Err((kept.len(), 20 * round))
}

/// Take-over states of the main job (10 cubes within 5 m, the hand-over
/// selector, [`crate::physics::config::collect_scene`]) run with `approach` and
/// `scoop_toss` (f32): every state where approach takes over, the episode's
/// start and each hand-back from scoop_toss, with the place of the object
/// approach then walks to (the next cube after a load, the same one after
/// a miss). Episodes of [`TAKEOVER_EPISODE_S`] s, one per seed from `seed`
/// on, in rounds, until `states` are kept; deterministic. The worlds run
/// `solver_iterations` (the fine-tune's own physics, so a resumed run
/// rebuilds this buffer).
pub fn collect_takeovers(
    approach: &Model,
    scoop_toss: &Model,
    states: usize,
    seed: u64,
    solver_iterations: usize,
) -> crate::Result<StiBuffer> {
    use rayon::prelude::*;
    use scoop_toss::policy::Expert;
    let a = PolicyNetwork::new(approach, Role::Approach).map_err(crate::Error::model("--sti-takeover approach"))?;
    let st = PolicyNetwork::new(scoop_toss, Role::ScoopToss).map_err(crate::Error::model("STI source (scoop_toss)"))?;
    let mut cfg = crate::physics::config::collect_scene(10);
    cfg.episode.timeout = TAKEOVER_EPISODE_S;
    cfg.solver_iterations = solver_iterations;
    let episode = |s: u64| {
        let (mut a, mut st) = (a.clone(), st.clone());
        let mut selector = scoop_toss::handover::Handover::new(Default::default());
        let mut w = crate::physics::world::World::new(cfg.clone(), s);
        let mut info = w.current_info();
        let (mut last, mut out) = (Expert::ScoopToss, Vec::new());
        let mut act = [0.0; NUM_JOINTS];
        while info.done.is_none() {
            let e = selector.choose(&info.observation);
            if e == Expert::Approach
                && last == Expert::ScoopToss
                && let Some(i) = info.target
            {
                let tray = (0..w.num_objects())
                    .filter(|&k| w.object_collected(k) && crate::physics::metrics::in_tray(w.object_in_base(k)))
                    .map(|k| w.object_state(k))
                    .collect();
                out.push(Takeover { robot: w.robot_snapshot(), target: w.object_position(i), tray });
            }
            last = e;
            match e {
                Expert::Approach => a.run(&info.observation, &mut act),
                Expert::ScoopToss => st.run(&info.observation, &mut act),
            }
            info = w.step(&act);
        }
        out
    };
    let round = (states as u64 / 3).max(4);
    let takeovers = in_rounds(seed, round, states, |next| {
        let got: Vec<Vec<Takeover>> = (next..next + round).into_par_iter().map(episode).collect();
        got.into_iter().flatten().collect()
    })
    .map_err(|(got, tried)| {
        crate::Error::Collection(format!("STI take-overs: only {got} of {states} in {tried} main-job episodes"))
    })?;
    Ok(StiBuffer {
        states: Vec::new(),
        worlds: Vec::new(),
        takeovers,
        source: format!(
            "main-job take-overs: approach {}, scoop_toss {} (seed {seed})",
            approach.content_hash().unwrap_or_default(),
            scoop_toss.content_hash().unwrap_or_default()
        ),
    })
}

/// Length of a [`collect_takeovers`] episode, s (shorter than the main
/// job's 100 s: a robot stuck early leaves fewer states per second).
pub const TAKEOVER_EPISODE_S: f32 = 40.0;

/// Where [`collect_arrivals`] places the cubes: within this radius of the
/// base, m (Table 1's 1.5 m).
pub const ARRIVAL_PLACEMENT_RADIUS: f32 = 1.5;

/// Approach episodes that do not arrive within this time leave no state, s.
pub const ARRIVAL_TIME_LIMIT: f32 = 20.0;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::world::{StartKind, StartStates, World};

    /// A buffer of whole worlds: a start restores the robot *and* the
    /// target where they were, as a fresh episode.
    #[test]
    fn world_starts_keep_the_target_where_it_was() {
        let mut w = crate::tasks::scripted::world_with_cube_at(0.07, 0.01, 0.3);
        crate::tasks::scripted::settle(&mut w, 5);
        let cube = w.object_position(0);
        let trunk = w.trunk_pose();
        let buf =
            StiBuffer { states: Vec::new(), worlds: vec![w.snapshot()], takeovers: Vec::new(), source: "test".into() };
        assert!(matches!(buf.pick(9), Some(StiStart::World(_))));
        let starts = StartStates::sti(std::sync::Arc::new(buf));
        for seed in [1, 2] {
            let mut s = World::with_starts(SceneConfig::default(), starts.clone(), seed);
            assert_eq!(s.object_position(0), cube, "the target is where the buffer's world had it");
            assert_eq!(s.trunk_pose().translation, trunk.translation);
            assert_eq!(s.start_kind(), StartKind::Sti);
            assert_eq!(s.steps(), 0, "a fresh episode");
            let m = s.metrics();
            assert!(m.load.is_none() && m.scoop.is_none() && !m.fell && m.loaded_objects == 0, "{m:?}");
            assert_eq!(m.toss_height, cube[2], "the toss height starts at the cube's");
            // A default-config world, placed at the origin, differs.
            let plain = World::new(SceneConfig::default(), seed);
            assert_ne!(plain.object_position(0), cube);
            s.reset(seed + 10);
            assert_eq!(s.object_position(0), cube, "reset starts from the buffer too");
        }
    }

    /// Mixed buffers draw from both kinds, by index.
    #[test]
    fn picks_cover_robot_states_and_worlds() {
        let w = World::new(SceneConfig::default(), 0);
        let takeover = Takeover { robot: w.robot_snapshot(), target: [1.0, 0.0, 0.03], tray: Vec::new() };
        let buf = StiBuffer {
            states: vec![w.robot_snapshot()],
            worlds: vec![w.snapshot()],
            takeovers: vec![takeover],
            source: "mix".into(),
        };
        assert_eq!(buf.len(), 3);
        let mut n = [0; 3];
        for seed in 0..96 {
            match buf.pick(seed) {
                Some(StiStart::Robot(_)) => n[0] += 1,
                Some(StiStart::World(_)) => n[1] += 1,
                Some(StiStart::Takeover(_)) => n[2] += 1,
                None => unreachable!("not empty"),
            }
        }
        assert!(n.iter().all(|&k| k > 10), "robot states, worlds, take-overs: {n:?}");
        let empty = StiBuffer { states: Vec::new(), worlds: Vec::new(), takeovers: Vec::new(), source: String::new() };
        assert!(empty.pick(0).is_none() && empty.is_empty());
    }

    /// A take-over with a cube in its tray: the scene's second object rides
    /// there, counts as collected, and the target stays object 0; a
    /// take-over without one parks it.
    #[test]
    fn takeover_starts_carry_their_tray() {
        let w = World::new(SceneConfig::default(), 3);
        let in_tray = {
            let trunk = w.trunk_pose();
            let c = scoop_toss::robot::tray::FLOOR_CENTER;
            let p = trunk.transform_point(rapier3d::prelude::Vec3::new(c[0], c[1], c[2] + 0.03));
            crate::physics::world::BodyState {
                pose: rapier3d::prelude::Pose::from_translation(p),
                linvel: rapier3d::prelude::Vec3::ZERO,
                angvel: rapier3d::prelude::Vec3::ZERO,
            }
        };
        let loaded = Takeover { robot: w.robot_snapshot(), target: [1.5, 0.5, 0.0255], tray: vec![in_tray] };
        let empty = Takeover { tray: Vec::new(), ..loaded.clone() };
        let buf = StiBuffer { states: Vec::new(), worlds: Vec::new(), takeovers: vec![loaded], source: "t".into() };
        assert_eq!(buf.tray_capacity(), 1);
        let cfg = SceneConfig { objects: vec![crate::physics::objects::ObjectKind::Cube; 2], ..SceneConfig::default() };
        let s = World::with_starts(cfg.clone(), StartStates::sti(std::sync::Arc::new(buf)), 8);
        assert_eq!(s.target(), Some(0));
        assert_eq!(s.object_position(0), [1.5, 0.5, 0.0255]);
        assert_eq!(s.object_state(1).pose, in_tray.pose);
        assert!(s.object_collected(1) && !s.object_collected(0));
        assert!(crate::physics::metrics::in_tray(s.object_in_base(1)));
        let parked = StiBuffer { states: Vec::new(), worlds: Vec::new(), takeovers: vec![empty], source: "e".into() };
        let s = World::with_starts(cfg, StartStates::sti(std::sync::Arc::new(parked)), 8);
        assert!(s.object_position(1)[0] > 40.0 && s.object_collected(1), "parked out of the way");
        assert_eq!(s.target(), Some(0));
    }

    /// A take-over start: the robot where it was (away from the origin,
    /// turned) and the target moved to the recorded place, whatever the
    /// seed's placement drew.
    #[test]
    fn takeover_starts_put_the_target_where_it_lay() {
        let mut w = World::new(SceneConfig::default(), 3);
        let still = [0.0; NUM_JOINTS];
        for _ in 0..40 {
            w.step(&still);
        }
        let robot = w.robot_snapshot();
        let target = [0.8, -0.6, 0.0255];
        let buf = StiBuffer {
            states: Vec::new(),
            worlds: Vec::new(),
            takeovers: vec![Takeover { robot: robot.clone(), target, tray: Vec::new() }],
            source: "t".into(),
        };
        let starts = StartStates::sti(std::sync::Arc::new(buf));
        for seed in [5, 6] {
            let s = World::with_starts(SceneConfig::default(), starts.clone(), seed);
            assert_eq!(s.start_kind(), StartKind::Sti);
            assert_eq!(s.object_position(0), target);
            assert_eq!(s.robot_snapshot(), robot, "the robot is in the recorded state");
            assert_eq!(s.metrics().toss_height, target[2]);
        }
    }

    /// The main job's take-overs: the first is the episode start (default
    /// pose, the nearest cube), the rest hand-backs; the same seed gives
    /// the same buffer.
    #[test]
    fn takeovers_start_with_the_episode_and_are_deterministic() {
        let models = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/handover");
        let load = |r: Role| Model::load(models.join(format!("{}.f32.safetensors", r.name()))).expect("shipped model");
        let (a, st) = (load(Role::Approach), load(Role::ScoopToss));
        let b = collect_takeovers(&a, &st, 6, 7, crate::physics::model::SOLVER_ITERATIONS).expect("take-overs");
        assert_eq!(b.takeovers.len(), 6);
        assert!(b.states.is_empty() && b.worlds.is_empty());
        let first = &b.takeovers[0];
        let w = World::new(crate::physics::config::collect_scene(10), 7);
        assert_eq!(first.robot, w.robot_snapshot(), "the first take-over is the episode's start");
        assert_eq!(Some(first.target), w.target().map(|i| w.object_position(i)));
        assert!(b.takeovers.iter().any(|t| t.robot != first.robot), "hand-backs too");
        assert_eq!(collect_takeovers(&a, &st, 6, 7, crate::physics::model::SOLVER_ITERATIONS).expect("again"), b);
    }

    /// Arrival worlds: exactly as many as asked, the same for the same
    /// seed, each a hand-over under the rule.
    #[test]
    fn arrivals_fill_the_buffer_deterministically() {
        let models = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/handover");
        let a = Model::load(models.join("approach.f32.safetensors")).expect("shipped model");
        let b = collect_arrivals(&a, (0.045, 0.2, 0.33), 4, 11).expect("arrivals");
        assert_eq!((b.worlds.len(), b.states.len(), b.takeovers.len()), (4, 0, 0));
        assert_eq!(collect_arrivals(&a, (0.045, 0.2, 0.33), 4, 11).expect("again"), b);
        let rule = crate::tasks::approach::Arrival::fixed(0.045, 0.2, 0.33);
        for s in &b.worlds {
            let mut w = World::new(SceneConfig::default(), 0);
            w.restore(s);
            let q = w.current_info().state.q;
            assert!(rule.reached_in(0, &w, 0, &q), "a hand-over under the rule");
        }
    }
}
