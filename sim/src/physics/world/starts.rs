//! Where an episode starts: the start states a world is given (the
//! scripted demonstration's states, an STI buffer of the other expert's
//! states) and the world's start options that draw from them.
//!
//! The states are data handed to the world ([`World::with_starts`],
//! [`World::set_starts`]); how they are made lives above the physics:
//! stepping a scripted motion in [`crate::tasks::scripted`], rolling an
//! expert out in [`crate::starts`].

use std::sync::Arc;

use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};
use rapier3d::prelude::*;

use super::{BodyState, RobotSnapshot, Snapshot, StartKind, World, heading};
use crate::physics::config::Placement;

/// The start states a world draws its episodes' starts from. Empty by
/// default: every episode starts from the configuration's placement.
#[derive(Clone, Default, Debug)]
pub struct StartStates {
    /// States along a demonstration of the ground scoop (state `k` starts
    /// a [`StartKind::Demo`] episode): what `SceneConfig::settled_start`
    /// and `SceneConfig::ground_scoop_fraction` draw from
    /// ([`crate::tasks::scripted::ground_scoop_starts`] makes them).
    pub demonstration: Option<Arc<[Snapshot]>>,
    /// The other expert's states (STI): when present, every episode starts
    /// from one of them.
    pub sti: Option<Arc<StiBuffer>>,
}

impl StartStates {
    /// Only the demonstration's states.
    pub fn demonstration(states: Arc<[Snapshot]>) -> Self {
        Self { demonstration: Some(states), sti: None }
    }

    /// Only an STI buffer.
    pub fn sti(buffer: Arc<StiBuffer>) -> Self {
        Self { demonstration: None, sti: Some(buffer) }
    }

    /// The demonstration's states, or a clear panic naming the option that
    /// needed them: a world configured to start along the demonstration
    /// but given none is a programming error, not a silent plain start.
    fn demonstration_for(&self, option: &str) -> Arc<[Snapshot]> {
        self.demonstration
            .clone()
            .unwrap_or_else(|| panic!("{option} needs the demonstration's states: give them with World::with_starts"))
    }
}

/// States of one expert's rollouts: the robot's alone (the paper's), or
/// whole worlds with the target kept ([`crate::starts::sti::collect_arrivals`]).
#[derive(Clone)]
pub struct StiBuffer {
    /// The robot states (empty for a buffer of whole worlds).
    pub states: Vec<RobotSnapshot>,
    /// Whole worlds, robot and target (empty for a buffer of robot states).
    pub worlds: Vec<Snapshot>,
    /// Robot states where approach takes over in the main job, each with
    /// its target's place ([`crate::starts::sti::collect_takeovers`]).
    pub takeovers: Vec<Takeover>,
    /// Which expert produced them, its model's content hash and the rule
    /// that kept them: two buffers from the same source are the same, as
    /// collection is deterministic.
    pub source: String,
}

impl std::fmt::Debug for StiBuffer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "StiBuffer({} robot states, {} worlds, {} take-overs, {})",
            self.states.len(),
            self.worlds.len(),
            self.takeovers.len(),
            self.source
        )
    }
}

impl PartialEq for StiBuffer {
    /// Same source and the same robot states (worlds are compared by their
    /// count and source: a snapshot of the physics has no equality).
    fn eq(&self, o: &Self) -> bool {
        self.source == o.source
            && self.states == o.states
            && self.worlds.len() == o.worlds.len()
            && self.takeovers == o.takeovers
    }
}

/// What an STI buffer starts an episode from.
#[derive(Clone, Copy)]
pub enum StiStart<'a> {
    /// A robot state; the objects are placed anew.
    Robot(&'a RobotSnapshot),
    /// A whole world, the target where the other expert left it.
    World(&'a Snapshot),
    /// A robot state, the target moved to where it lay at the take-over.
    Takeover(&'a Takeover),
}

/// A state where approach takes over in the main job (its start, or a
/// hand-back from scoop_toss): the robot, the world position of the
/// object it is to walk to next, and the cubes riding in its tray (their
/// weight on the trunk is what a walk after a load carries).
#[derive(Clone, Debug, PartialEq)]
pub struct Takeover {
    /// The robot's state.
    pub robot: RobotSnapshot,
    /// Where the next target lay, world frame, m.
    pub target: [f32; 3],
    /// The collected cubes inside the tray, world frame.
    pub tray: Vec<BodyState>,
}

impl StiBuffer {
    /// States in the buffer.
    pub fn len(&self) -> usize {
        self.states.len() + self.worlds.len() + self.takeovers.len()
    }

    /// The most cubes any take-over carries in its tray (a scene starting
    /// from this buffer needs that many objects beside the target).
    pub fn tray_capacity(&self) -> usize {
        self.takeovers.iter().map(|t| t.tray.len()).max().unwrap_or(0)
    }

    /// Whether the buffer holds no state.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The state an episode seed selects (`None` when empty).
    pub fn pick(&self, seed: u64) -> Option<StiStart<'_>> {
        if self.is_empty() {
            return None;
        }
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed ^ 0x5354_495f_5049_434b);
        let k = rng.random_range(0..self.len());
        let (s, w) = (self.states.len(), self.worlds.len());
        Some(if k < s {
            StiStart::Robot(&self.states[k])
        } else if k < s + w {
            StiStart::World(&self.worlds[k - s])
        } else {
            StiStart::Takeover(&self.takeovers[k - s - w])
        })
    }
}

impl World {
    /// The configuration's start options, after the world was built from
    /// scratch: an STI state, then (possibly) a ground-scoop state.
    pub(super) fn apply_starts(&mut self, seed: u64) {
        self.apply_sti(seed);
        self.apply_settled_start(seed);
        self.apply_ground_scoop_start(seed);
    }

    /// With the configuration's `settled_start` and a scoop-front
    /// placement: the demonstration's first state (the settled robot), the
    /// cube moved to a uniform point of the placement's disc around its
    /// place there (5 cm in front of the settled scoop tip), at a uniform
    /// yaw.
    fn apply_settled_start(&mut self, seed: u64) {
        let Placement::ScoopFront { radius } = self.config.placement else { return };
        if !self.config.settled_start || self.core.episode.start != StartKind::Ground {
            return;
        }
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed ^ 0x3c6e_f372_fe94_f82b);
        let demo = self.starts.demonstration_for("SceneConfig::settled_start");
        self.restore(&demo[0]);
        // A ground start; the cube keeps its height, so the metrics (toss
        // height) are right before it moves.
        self.start_fresh_episode();
        let p = self.object_position(0);
        let (u, a): (f32, f32) = (rng.random_range(0.0..1.0), rng.random_range(0.0..core::f32::consts::TAU));
        let r = radius * u.sqrt();
        self.set_object(0, [p[0] + r * a.cos(), p[1] + r * a.sin(), p[2]], [0.0; 3]);
        self.set_object_yaw(0, rng.random_range(0.0..core::f32::consts::FRAC_PI_2));
    }

    /// With the configuration's `ground_scoop_fraction`, starts the episode
    /// from a state of the scripted ground scoop instead (drawn from `seed`
    /// on a stream of its own, so the placement's draws are unchanged).
    fn apply_ground_scoop_start(&mut self, seed: u64) {
        let f = self.config.ground_scoop_fraction;
        if f <= 0.0 {
            return;
        }
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed ^ 0x6a09_e667_f3bc_c908);
        if rng.random_range(0.0..1.0f32) >= f {
            return;
        }
        let n = self.starts.demonstration_for("SceneConfig::ground_scoop_fraction").len();
        // Backplay: only the states from `demo_first_state` on.
        let k = rng.random_range(self.config.demo_first_state.min(n - 1)..n);
        self.start_from_demo(k);
    }

    /// Starts a fresh episode from state `k` (clamped to the last) of the
    /// scripted ground-scoop demonstration: full time, no metrics yet.
    pub fn start_from_demo(&mut self, k: usize) {
        let starts = self.starts.demonstration_for("start_from_demo");
        let k = k.min(starts.len() - 1);
        self.restore(&starts[k]);
        self.start_fresh_episode();
        self.core.episode.start = StartKind::Demo(k as u8);
    }

    /// Puts the robot (or, for a buffer of whole worlds, the robot and the
    /// target) into the STI buffer's state that `seed` selects.
    fn apply_sti(&mut self, seed: u64) {
        let Some(buf) = self.starts.sti.clone() else { return };
        match buf.pick(seed) {
            Some(StiStart::Robot(robot)) => self.place_robot(robot),
            Some(StiStart::World(world)) => {
                self.restore(world);
                self.start_fresh_episode();
            }
            Some(StiStart::Takeover(t)) => self.place_takeover(t),
            None => return,
        }
        self.core.episode.start = StartKind::Sti;
    }

    /// A take-over start: the robot in its state, object 0 (the target)
    /// where the take-over's target lay, the next objects as the cubes in
    /// its tray, and any further ones parked in a corner of the ground;
    /// all but the target count as collected.
    fn place_takeover(&mut self, t: &Takeover) {
        self.place_robot(&t.robot);
        let n = self.core.handles.objects.len();
        if n == 0 {
            return;
        }
        self.set_object(0, t.target, [0.0; 3]);
        for i in 1..n {
            let h = self.core.handles.objects[i].body;
            let b = &mut self.core.physics.bodies[h];
            let parked = || {
                BodyState::at_rest(Pose::from_translation(Vec3::new(45.0, -45.0 + 0.3 * i as f32, b.translation().z)))
            };
            t.tray.get(i - 1).copied().unwrap_or_else(parked).apply(b);
            self.core.episode.collected[i] = true;
        }
        self.core.episode.metrics.toss_height = t.target[2];
    }

    /// Moves the robot of a freshly reset world into `robot`'s state,
    /// carrying the objects along with the trunk's planar displacement.
    pub(super) fn place_robot(&mut self, robot: &RobotSnapshot) {
        let c = &mut self.core;
        let old_trunk = *c.trunk();
        for (h, s) in core::iter::once(c.handles.trunk).chain(c.handles.child).zip(&robot.bodies) {
            s.apply(&mut c.physics.bodies[h]);
        }
        // Objects were placed around the default-pose robot at the origin:
        // carry them along with the trunk's planar displacement and yaw.
        let new_trunk = *c.trunk();
        let d = Rotation::from_rotation_z(heading(new_trunk.rotation) - heading(old_trunk.rotation));
        for o in &c.handles.objects {
            let b = &mut c.physics.bodies[o.body];
            let p = b.translation();
            let rel = p - old_trunk.translation;
            let mut np = new_trunk.translation + d * Vec3::new(rel.x, rel.y, 0.0);
            np.z = p.z;
            b.set_position(Pose::from_parts(np, d * b.rotation()), true);
        }
        c.episode.targets = robot.targets;
        c.episode.applied = robot.targets;
        c.episode.action = robot.action;
        c.episode.base_vel_prev = c.base_velocity();
        c.episode.metrics.toss_height = c.target().map(|i| c.object_pos(i)[2]).unwrap_or(0.0);
    }
}
