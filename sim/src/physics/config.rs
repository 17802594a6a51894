//! Scene and episode configuration.

use crate::physics::objects::ObjectKind;

/// Where reset puts the objects.
#[derive(Clone, Debug, PartialEq)]
pub enum Placement {
    /// Uniformly in a disc of `radius` around a point 5 cm in front of the
    /// scoop tip at the default pose (the scoop-and-toss curriculum of the
    /// paper's appendix B: radius 0 at the start, growing to 1.5 m).
    ScoopFront {
        /// Disc radius, m.
        radius: f32,
    },
    /// Uniformly in a disc of `radius` around the base, at least `min` away
    /// (approach task: 5 m; meta-policy scene: 5 objects within 5 m).
    AroundBase {
        /// Disc radius, m.
        radius: f32,
        /// Minimum distance from the base, m.
        min: f32,
    },
    /// Fixed world positions of the object centres (tests, scripted cases).
    Fixed(Vec<[f32; 3]>),
}

/// Episode limits (paper, appendix B.2).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EpisodeConfig {
    /// Time limit for loading the object, s (curriculum: 1 s, +0.5 s per
    /// level).
    pub load_time_limit: f32,
    /// Time the object must stay loaded to end the episode successfully, s.
    pub retain: f32,
    /// Hard timeout, s.
    pub timeout: f32,
    /// End the episode when the robot falls.
    pub terminate_on_fall: bool,
    /// A trunk tilted over [`crate::physics::metrics::DOWN_TILT`] for this long, s,
    /// counts as a fall (`INFINITY`: never; the fall criterion is the
    /// trunk's contact, height and a 60 degree tilt alone).
    pub down_limit: f32,
}

impl Default for EpisodeConfig {
    fn default() -> Self {
        Self { load_time_limit: 20.0, retain: 5.0, timeout: 20.0, terminate_on_fall: true, down_limit: f32::INFINITY }
    }
}

/// Everything that defines a world besides the seed.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneConfig {
    /// The objects in the scene (one for the expert tasks, five cubes for the
    /// meta-policy).
    pub objects: Vec<ObjectKind>,
    /// Where reset places them.
    pub placement: Placement,
    /// Episode limits.
    pub episode: EpisodeConfig,
    /// Solver iterations per physics step.
    pub solver_iterations: usize,
    /// Warm-start the joint constraints from the last step's impulses
    /// (rapier's `warmstart_joints`; default off, as rapier's and as every
    /// shipped model was trained). Measured, not adopted: it costs 2-4% per
    /// step (`bench --noise 2 --worlds 64 --solver-iterations 4
    /// [--warmstart-joints]`), and the main job's 48 int8 episodes
    /// (`handover_episodes --int8 --episodes 48 --solver-iterations N
    /// [--warmstart-joints]`) load 234 against 286 at 8 iterations, 273
    /// against 305 at 4, 73 against 82 at 2.
    pub warmstart_joints: bool,
    /// Armature-like inertia per leg link, kg m^2.
    pub armature: f32,
    /// Initial trunk height, m (the robot drops and settles near 0.28 m,
    /// `tests/physics.rs`).
    pub start_height: f32,
    /// Fraction of resets that put the (first) object resting in the scoop
    /// instead of where `placement` says: an option of the scoop_toss task
    /// (paper: 0), so the toss can be learned before the scoop is.
    pub in_scoop_fraction: f32,
    /// Fraction of resets that start from a state of the demonstration the
    /// world is given ([`crate::physics::world::StartStates`]: robot and
    /// cube mid-motion) instead of the placement: an option of the scoop_toss
    /// task (paper: 0), a reverse curriculum toward the ground scoop.
    pub ground_scoop_fraction: f32,
    /// Start scoop-front placements from the settled robot (the
    /// demonstration's first state: the robot after 1 s at the default
    /// pose) with the cube placed relative to the settled scoop tip, instead
    /// of dropping the robot from `start_height` with the cube placed from
    /// the default pose's kinematics (an option of the scoop_toss task;
    /// paper: not said).
    pub settled_start: bool,
    /// First demonstration state a ground-scoop start may draw (backplay:
    /// the scoop_toss task lowers it as the later states are mastered;
    /// 0 = all of them).
    pub demo_first_state: usize,
    /// Fraction of `Placement::AroundBase` targets drawn behind the robot
    /// (within 30 deg of straight back, same radius law): an option of the
    /// approach task (paper: 0) for the turn-around its falls come from.
    pub rear_fraction: f32,
    /// Changes from the nominal world every episode runs under (an
    /// evaluation's `--friction` and the like; default nominal).
    pub dynamics: crate::physics::dynamics::Dynamics,
    /// Domain randomisation: each episode draws its dynamics from these
    /// ranges (by its seed) instead of using `dynamics`. Starts restored
    /// from a snapshot (STI worlds, settled and demonstration starts) keep
    /// the snapshot's dynamics.
    pub randomization: Option<crate::physics::dynamics::Randomization>,
}

impl Default for SceneConfig {
    /// The scoop-and-toss training scene: one cube 5 cm in front of the scoop.
    fn default() -> Self {
        Self {
            objects: vec![ObjectKind::Cube],
            placement: Placement::ScoopFront { radius: 0.0 },
            episode: EpisodeConfig::default(),
            solver_iterations: crate::physics::model::SOLVER_ITERATIONS,
            warmstart_joints: false,
            armature: crate::physics::model::LINK_ARMATURE,
            start_height: 0.33,
            in_scoop_fraction: 0.0,
            ground_scoop_fraction: 0.0,
            settled_start: false,
            demo_first_state: 0,
            rear_fraction: 0.0,
            dynamics: crate::physics::dynamics::Dynamics::NOMINAL,
            randomization: None,
        }
    }
}

impl SceneConfig {
    /// The dynamics of the episode that `seed` starts.
    pub fn dynamics_for(&self, seed: u64) -> crate::physics::dynamics::Dynamics {
        self.randomization.map_or(self.dynamics, |r| r.draw(seed))
    }

    /// The robot alone (benchmarks of the bare robot, stand tests).
    pub fn robot_only() -> Self {
        Self { objects: Vec::new(), ..Self::default() }
    }

    /// A scene with the given objects at fixed world positions.
    pub fn fixed(objects: Vec<(ObjectKind, [f32; 3])>) -> Self {
        let (kinds, pos) = objects.into_iter().unzip();
        Self { objects: kinds, placement: Placement::Fixed(pos), ..Self::default() }
    }
}

/// Rapier solver iterations of the main job's world (training runs
/// [`crate::physics::model::SOLVER_ITERATIONS`], 4, for throughput). At 4 the
/// joint limits give way: the shipped approach drove the front-right hip up
/// to 0.54 rad past its limit (94 ticks over 0.3 rad in 96 in-process
/// episodes, `handover_episodes --int8 --episodes 96 --over-limit
/// --solver-iterations 4`), which the controller rightly takes for a broken sensor and
/// damps, so the robot falls (24 episodes through the controller: 15 such
/// faults, 19 falls, 70 loaded). At 8 the limits hold (0 ticks over 0.3
/// rad in 48 episodes) and the same 24 episodes load 105 with 10 falls
/// (`sim/examples/handover_episodes.rs --controller --solver-iterations
/// 4|8`).
pub const MAIN_JOB_SOLVER_ITERATIONS: usize = 8;

/// The paper's multi-object evaluation scene: `n` cubes within 5 m of the
/// base, 100 s per episode, an object counts as collected once it stayed in
/// the tray 0.5 s (then the next-nearest becomes the target). A robot tilted
/// over 30 degrees for 1 s has fallen ([`EpisodeConfig::down_limit`]): it can
/// rest on a thigh there and collect nothing more. The physics runs
/// [`MAIN_JOB_SOLVER_ITERATIONS`] solver iterations.
pub fn collect_scene(n: usize) -> SceneConfig {
    SceneConfig {
        solver_iterations: MAIN_JOB_SOLVER_ITERATIONS,
        objects: vec![ObjectKind::Cube; n],
        placement: Placement::AroundBase { radius: 5.0, min: 0.5 },
        episode: EpisodeConfig {
            load_time_limit: 100.0,
            retain: 0.5,
            timeout: 100.0,
            terminate_on_fall: true,
            down_limit: 1.0,
        },
        ..SceneConfig::default()
    }
}
