//! One simulated world: reset, the 50 Hz policy step with 4 PD substeps at
//! 200 Hz, the robot's sensors, the paper's metrics, snapshots.

use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};
use rapier3d::prelude::*;
use scoop_toss::kinematics::{leg_poses, scoop_center_from_joints};
use scoop_toss::observation::{Observation, RobotState, build_observation};
use scoop_toss::robot::{
    self, CONTROL_DT, DECIMATION, DEFAULT_POSE, KD, KP, Leg, NUM_JOINTS, PHYSICS_DT, Q_MAX, Q_MIN, scoop, tray,
};

use crate::physics::build::{self, BuildSpec, Handles, Physics, joint_axis};
use crate::physics::config::{Placement, SceneConfig};
use crate::physics::metrics::{self, EpisodeMetrics};

pub mod starts;
pub use starts::StartStates;

/// Standard gravity, m/s^2, along world -z (defined with the stepping,
/// [`build::step`]).
pub use crate::physics::build::GRAVITY;

/// Why an episode ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DoneReason {
    /// The object was loaded and stayed in the tray for the retain time.
    Loaded,
    /// The object was not loaded within the (curriculum) load time limit.
    LoadTimeLimit,
    /// The robot fell.
    Fell,
    /// The hard timeout.
    Timeout,
}

/// Where an episode started (diagnostics: load rates by start; the
/// curriculum gate counts only the start it gates).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum StartKind {
    /// The robot at the default pose, the objects where the placement puts
    /// them (for scoop_toss: the cube on the ground in front of the scoop).
    #[default]
    Ground,
    /// The cube resting in the scoop of the standing robot
    /// (`SceneConfig::in_scoop_fraction`).
    InScoop,
    /// State `k` of the scripted ground-scoop demonstration
    /// ([`crate::tasks::scripted::ground_scoop_starts`]).
    Demo(u8),
    /// A robot state from an STI buffer (the other expert's rollouts, e.g.
    /// where approach arrived), objects placed anew.
    Sti,
}

impl StartKind {
    /// Short name for logs (`ground`, `in_scoop`, `demo_3`, `sti`).
    pub fn name(&self) -> String {
        match self {
            StartKind::Ground => "ground".into(),
            StartKind::InScoop => "in_scoop".into(),
            StartKind::Demo(k) => format!("demo_{k}"),
            StartKind::Sti => "sti".into(),
        }
    }
}

/// What one policy step produced.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepInfo {
    /// The observation after the step (built by the contract's builder).
    pub observation: Observation,
    /// The proprioceptive state it was built from.
    pub state: RobotState,
    /// Index of the target object (nearest uncollected), if any.
    pub target: Option<usize>,
    /// Target object centre in the base frame, m (zero without objects).
    pub target_in_base: [f32; 3],
    /// Distance scoop centre (forward kinematics) to the target object, m.
    pub scoop_distance: f32,
    /// Height of the target object's centre above the ground, m.
    pub object_height: f32,
    /// Distance of the target object's centre from the tray floor centre, m
    /// (the toss reward's d_obj).
    pub object_tray_distance: f32,
    /// Largest scoop-floor/object contact force over the substeps, N.
    pub scoop_force: f32,
    /// Approach criterion holds now.
    pub approach: bool,
    /// Scoop criterion held in a substep of this step.
    pub scoop: bool,
    /// Toss criterion holds now.
    pub toss: bool,
    /// The target object is inside the tray now.
    pub loaded: bool,
    /// The robot has fallen (criterion holds now).
    pub fallen: bool,
    /// Set when the episode ended with this step.
    pub done: Option<DoneReason>,
    /// Accumulated episode metrics.
    pub metrics: EpisodeMetrics,
    /// Joint torques applied in the last substep, N*m.
    pub torques: [f32; NUM_JOINTS],
    /// The action was refused (non-finite): the previous targets were held.
    pub action_rejected: bool,
}

/// Per-episode bookkeeping that is not physics.
#[derive(Clone, Debug, PartialEq)]
struct Episode {
    steps: u32,
    /// The latest commanded joint targets.
    targets: [f32; NUM_JOINTS],
    /// The targets the PD loop tracks: `targets` once the dynamics'
    /// latency has passed.
    applied: [f32; NUM_JOINTS],
    /// This episode's changes from the nominal world.
    dynamics: crate::physics::dynamics::Dynamics,
    /// Seed of the sensor noise and pushes (drawn per step from it, so an
    /// observation depends only on the seed and the step).
    noise_seed: u64,
    /// PD gains per joint: the contract's for policy steps, the controller's
    /// for [`World::step_targets`] (stand-up, damping).
    kp: [f32; NUM_JOINTS],
    kd: [f32; NUM_JOINTS],
    action: [f32; NUM_JOINTS],
    base_vel_prev: Vec3,
    accel: [f32; 3],
    torques: [f32; NUM_JOINTS],
    metrics: EpisodeMetrics,
    collected: Vec<bool>,
    /// Per object: the step before which it is not the target (0: never
    /// deferred). See [`World::defer_target`].
    deferred_until: Vec<u32>,
    loaded_since: Option<f32>,
    /// Steps in a row the trunk has been tilted over `DOWN_TILT`.
    tilted_steps: u32,
    done: Option<DoneReason>,
    start: StartKind,
}

/// Everything that defines a world's future: cloning it is a snapshot.
#[derive(Clone)]
struct Core {
    physics: Physics,
    handles: Handles,
    episode: Episode,
}

/// A full snapshot of a world's dynamic state: body poses and velocities,
/// joint state, object state, contact warm-start data and the episode's
/// bookkeeping. Restoring it and stepping is bit-identical to stepping the
/// world it was taken from.
#[derive(Clone)]
pub struct Snapshot(Core);

impl std::fmt::Debug for Snapshot {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Snapshot")
    }
}

/// Pose and velocity of one body.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BodyState {
    /// World pose.
    pub pose: Pose,
    /// Linear velocity of the centre of mass, m/s.
    pub linvel: Vec3,
    /// Angular velocity, rad/s.
    pub angvel: Vec3,
}

impl BodyState {
    /// At rest at `pose`.
    fn at_rest(pose: Pose) -> Self {
        Self { pose, linvel: Vec3::ZERO, angvel: Vec3::ZERO }
    }

    /// The state of body `b`.
    fn of(b: &RigidBody) -> Self {
        Self { pose: *b.position(), linvel: b.linvel(), angvel: b.angvel() }
    }

    /// Puts body `b` into this state.
    fn apply(&self, b: &mut RigidBody) {
        b.set_position(self.pose, true);
        b.set_linvel(self.linvel, true);
        b.set_angvel(self.angvel, true);
    }
}

/// The robot's state alone, compact (~1 KB), for STI buffers: trunk and
/// link poses and velocities. Restored into a freshly reset world, whose
/// objects are sampled anew (paper, appendix D: only the robot state is
/// stored).
#[derive(Clone, Debug, PartialEq)]
pub struct RobotSnapshot {
    /// Trunk, then the 12 links in joint order.
    pub bodies: Vec<BodyState>,
    /// The joint targets and previous action at the time.
    pub targets: [f32; NUM_JOINTS],
    /// The previous action at the time.
    pub action: [f32; NUM_JOINTS],
}

/// One simulated world.
pub struct World {
    config: SceneConfig,
    starts: StartStates,
    params: IntegrationParameters,
    pipeline: PhysicsPipeline,
    core: Core,
}

fn v3(a: [f32; 3]) -> Vec3 {
    Vec3::from(a)
}

fn arr(v: Vec3) -> [f32; 3] {
    v.to_array()
}

/// The heading of `rotation`: the yaw of its x axis, rad.
pub fn heading(rotation: Rotation) -> f32 {
    let f = rotation * Vec3::X;
    f.y.atan2(f.x)
}

/// Wraps an angle into (-pi, pi].
fn wrap_pi(a: f32) -> f32 {
    let t = core::f32::consts::TAU;
    let mut a = a % t;
    if a > core::f32::consts::PI {
        a -= t;
    } else if a <= -core::f32::consts::PI {
        a += t;
    }
    a
}

impl World {
    /// A world for `config`, reset with `seed`, given no start states.
    pub fn new(config: SceneConfig, seed: u64) -> Self {
        Self::with_starts(config, StartStates::default(), seed)
    }

    /// A world for `config` whose episodes may start from `starts` (as the
    /// configuration's start options say), reset with `seed`.
    pub fn with_starts(config: SceneConfig, starts: StartStates, seed: u64) -> Self {
        let (core, params) = Self::fresh(&config, seed);
        let mut w = Self { config, starts, params, pipeline: PhysicsPipeline::new(), core };
        w.apply_starts(seed);
        w
    }

    /// Replaces the start states (takes effect at the next reset).
    pub fn set_starts(&mut self, starts: StartStates) {
        self.starts = starts;
    }

    /// The start states the world draws from.
    pub fn starts(&self) -> &StartStates {
        &self.starts
    }

    /// Makes the current state the start of a fresh episode: full time, no
    /// metrics yet, nothing collected (after a [`World::restore`]).
    pub fn start_fresh_episode(&mut self) {
        let e = &mut self.core.episode;
        e.steps = 0;
        e.loaded_since = None;
        e.tilted_steps = 0;
        e.done = None;
        e.collected.iter_mut().for_each(|c| *c = false);
        e.deferred_until.iter_mut().for_each(|d| *d = 0);
        e.start = StartKind::Ground;
        self.core.start_metrics();
    }

    /// The scene configuration.
    pub fn config(&self) -> &SceneConfig {
        &self.config
    }

    /// Replaces the configuration (takes effect at the next reset), e.g. a
    /// curriculum update of the placement radius or the load time limit.
    pub fn set_config(&mut self, config: SceneConfig) {
        self.config = config;
    }

    /// Starts a new episode: rebuilds the world from scratch (so an episode
    /// depends on nothing but the configuration and `seed`), robot at the
    /// default pose (or a state of its start states' STI buffer), objects
    /// placed by the configuration's placement.
    pub fn reset(&mut self, seed: u64) -> StepInfo {
        let (core, params) = Self::fresh(&self.config, seed);
        self.core = core;
        self.params = params;
        self.pipeline = PhysicsPipeline::new();
        self.apply_starts(seed);
        self.info(false)
    }

    fn fresh(config: &SceneConfig, seed: u64) -> (Core, IntegrationParameters) {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
        let trunk = Pose::from_translation(Vec3::new(0.0, 0.0, config.start_height));
        let mut objects = place_objects(config, &trunk, &mut rng);
        let mut start = StartKind::Ground;
        if config.in_scoop_fraction > 0.0
            && rng.random_range(0.0..1.0f32) < config.in_scoop_fraction
            && let Some((kind, pose)) = objects.first_mut()
        {
            *pose = Pose::from_translation(trunk.transform_point(v3(default_in_scoop_position(*kind))));
            start = StartKind::InScoop;
        }
        let dynamics = config.dynamics_for(seed);
        let spec = BuildSpec { trunk, q: DEFAULT_POSE, objects, armature: config.armature, dynamics };
        let (physics, handles) = build::build(&spec);
        let n = handles.objects.len();
        let episode = Episode {
            steps: 0,
            targets: DEFAULT_POSE,
            applied: DEFAULT_POSE,
            dynamics,
            noise_seed: seed ^ 0x6e6f_6973_655f_7365,
            kp: [KP; NUM_JOINTS],
            kd: [KD; NUM_JOINTS],
            action: [0.0; NUM_JOINTS],
            base_vel_prev: Vec3::ZERO,
            accel: [0.0, 0.0, GRAVITY],
            torques: [0.0; NUM_JOINTS],
            metrics: EpisodeMetrics::default(),
            collected: vec![false; n],
            deferred_until: vec![0; n],
            loaded_since: None,
            tilted_steps: 0,
            done: None,
            start,
        };
        let mut core = Core { physics, handles, episode };
        core.start_metrics();
        (
            core,
            IntegrationParameters {
                warmstart_joints: config.warmstart_joints,
                ..build::integration_parameters(config.solver_iterations)
            },
        )
    }

    /// One policy step: `action` -> joint targets (contract mapping), then
    /// [`DECIMATION`] physics substeps with PD torques, then sensors and
    /// metrics. A non-finite action is refused and the previous targets are
    /// held (what the onboard safety layer does).
    pub fn step(&mut self, action: &[f32; NUM_JOINTS]) -> StepInfo {
        let rejected = robot::action_to_targets(action, &mut self.core.episode.targets).is_err();
        if !rejected {
            self.core.episode.action = *action;
        }
        self.core.episode.kp = [KP; NUM_JOINTS];
        self.core.episode.kd = [KD; NUM_JOINTS];
        self.advance(rejected)
    }

    /// One policy step driven by a joint command (what the controller sends
    /// over iceoryx2): position targets and PD gains per joint. Targets are
    /// clamped into the joint limits and gains to [0, 4x the contract's];
    /// a non-finite value holds the previous target (or zero gain).
    pub fn step_targets(
        &mut self,
        q_target: &[f32; NUM_JOINTS],
        kp: &[f32; NUM_JOINTS],
        kd: &[f32; NUM_JOINTS],
    ) -> StepInfo {
        let e = &mut self.core.episode;
        let mut rejected = false;
        for j in 0..NUM_JOINTS {
            if q_target[j].is_finite() {
                e.targets[j] = robot::clamp_to_limits(j, q_target[j]);
            } else {
                rejected = true;
            }
            e.kp[j] = if kp[j].is_finite() { kp[j].clamp(0.0, 4.0 * KP) } else { 0.0 };
            e.kd[j] = if kd[j].is_finite() { kd[j].clamp(0.0, 4.0 * KD.max(1.0)) } else { 0.0 };
        }
        self.advance(rejected)
    }

    /// The physics substeps, sensors and metrics of one policy step.
    fn advance(&mut self, rejected: bool) -> StepInfo {
        let mut scoop_force = 0.0f32;
        let mut trunk_contact = false;
        self.core.push();
        let latency = self.core.episode.dynamics.latency_substeps as usize;
        for s in 0..DECIMATION {
            if s == latency {
                self.core.episode.applied = self.core.episode.targets;
            }
            self.substep();
            let c = &mut self.core;
            if let Some(t) = c.target() {
                scoop_force = scoop_force.max(c.scoop_force(t));
                let z = c.object_pos(t)[2];
                c.episode.metrics.toss_height = c.episode.metrics.toss_height.max(z);
            }
            trunk_contact |= c.trunk_ground_contact();
        }
        // A latency of a whole period: the targets apply from the next step.
        if latency >= DECIMATION {
            self.core.episode.applied = self.core.episode.targets;
        }
        // Accelerometer: finite difference of the base (trunk origin)
        // velocity over the policy period, minus gravity, in the base frame.
        // Differencing over the 20 ms period rather than one 5 ms substep is
        // the low-pass an IMU driver applies; single-substep differences ring
        // with contact impulses.
        let c = &mut self.core;
        let v = c.base_velocity();
        let a = (v - c.episode.base_vel_prev) / CONTROL_DT + Vec3::new(0.0, 0.0, GRAVITY);
        c.episode.accel = arr(c.trunk().rotation.inverse() * a);
        c.episode.base_vel_prev = v;
        c.episode.steps += 1;
        let mut info = self.info(rejected);
        self.update_metrics(&mut info, scoop_force, trunk_contact);
        info
    }

    fn substep(&mut self) {
        let c = &mut self.core;
        let (q, dq) = c.joint_state();
        let bodies = &mut c.physics.bodies;
        // rapier keeps user torques until they are reset: clear them every
        // substep before applying this substep's PD torques.
        bodies[c.handles.trunk].reset_torques(true);
        for j in 0..NUM_JOINTS {
            bodies[c.handles.child[j]].reset_torques(true);
        }
        let d = c.episode.dynamics;
        for j in 0..NUM_JOINTS {
            let (kp, kd) = (c.episode.kp[j] * d.kp_scale, c.episode.kd[j] * d.kd_scale);
            // Motor strength scales the torque, the motor's limit still holds.
            let lim = scoop_toss::robot::TORQUE_LIMIT[j];
            let tau =
                (d.motor_strength * robot::pd_torque(j, c.episode.applied[j], q[j], dq[j], kp, kd)).clamp(-lim, lim);
            c.episode.torques[j] = tau;
            let axis = bodies[c.handles.parent[j]].rotation() * joint_axis(j);
            bodies[c.handles.child[j]].add_torque(axis * tau, true);
            bodies[c.handles.parent[j]].add_torque(-axis * tau, true);
        }
        build::step(&mut self.pipeline, &self.params, &mut c.physics);
    }

    fn update_metrics(&mut self, info: &mut StepInfo, scoop_force: f32, trunk_contact: bool) {
        let cfg = self.config.episode;
        let c = &mut self.core;
        let t = c.episode.steps as f32 * CONTROL_DT;
        let m = &mut c.episode.metrics;
        info.scoop_force = scoop_force;
        info.scoop = metrics::scoop_contact(scoop_force);
        let g = info.state.projected_gravity();
        c.episode.tilted_steps = if metrics::tilted(g) { c.episode.tilted_steps + 1 } else { 0 };
        let down = c.episode.tilted_steps as f32 * CONTROL_DT >= cfg.down_limit - 1e-4;
        info.fallen = down || metrics::fallen(c.physics.bodies[c.handles.trunk].translation().z, g, trunk_contact);
        let first = |slot: &mut Option<f32>, now: bool| {
            if now && slot.is_none() {
                *slot = Some(t);
            }
        };
        first(&mut m.approach, info.approach);
        first(&mut m.scoop, info.scoop);
        first(&mut m.toss, info.toss);
        first(&mut m.load, info.loaded);
        m.fell |= info.fallen;
        if let Some(i) = info.target {
            if info.loaded {
                let since = *c.episode.loaded_since.get_or_insert(t);
                if t - since + 1e-4 >= cfg.retain {
                    // Retained: collected. In a multi-object scene the next
                    // nearest object becomes the target.
                    c.episode.collected[i] = true;
                    m.loaded_objects += 1;
                    c.episode.loaded_since = None;
                }
            } else {
                c.episode.loaded_since = None;
            }
        }
        let all_collected = !c.episode.collected.is_empty() && c.episode.collected.iter().all(|&x| x);
        let done = if all_collected {
            Some(DoneReason::Loaded)
        } else if cfg.terminate_on_fall && info.fallen {
            Some(DoneReason::Fell)
        } else if m.load.is_none() && info.target.is_some() && t + 1e-4 >= cfg.load_time_limit {
            Some(DoneReason::LoadTimeLimit)
        } else if t + 1e-4 >= cfg.timeout {
            Some(DoneReason::Timeout)
        } else {
            None
        };
        c.episode.done = done;
        info.done = done;
        info.metrics = *m;
    }

    fn info(&self, rejected: bool) -> StepInfo {
        let c = &self.core;
        let state = c.robot_state();
        let trunk = *c.trunk();
        let target = c.target();
        let (target_in_base, object_height, object_tray_distance, toss, loaded) = match target {
            Some(i) => {
                let p = v3(c.object_pos(i));
                let b = trunk.inverse_transform_point(p);
                let tray_c = trunk.transform_point(v3(tray::FLOOR_CENTER));
                (arr(b), p.z, (p - tray_c).length(), metrics::toss_reached(p.z, tray_c.z), metrics::in_tray(arr(b)))
            }
            None => ([0.0; 3], 0.0, 0.0, false, false),
        };
        let d = &c.episode.dynamics;
        let clean = build_observation(&state, &c.episode.action, &target_in_base);
        // The metrics (approach success) read the true distance; the policy
        // reads what noisy sensors report, built by the contract's builder.
        let scoop_distance = clean.0[scoop_toss::observation::SCOOP_DISTANCE];
        let observation = if d.obs_noise > 0.0 {
            let mut rng = Xoshiro256PlusPlus::seed_from_u64(c.episode.noise_seed ^ u64::from(c.episode.steps));
            let seen = d.noisy_target(target_in_base, &mut rng);
            let sensed = d.noisy_state(&state, &mut rng);
            let mut o = build_observation(&sensed, &c.episode.action, &seen);
            d.add_gravity_noise(&mut o, &mut rng);
            o
        } else {
            clean
        };
        StepInfo {
            observation,
            state,
            target,
            target_in_base,
            scoop_distance,
            object_height,
            object_tray_distance,
            scoop_force: 0.0,
            approach: target.is_some() && scoop_distance < metrics::APPROACH_RADIUS,
            scoop: false,
            toss,
            loaded,
            fallen: false,
            done: c.episode.done,
            metrics: c.episode.metrics,
            torques: c.episode.torques,
            action_rejected: rejected,
        }
    }

    /// Whether each foot touches the ground, leg order (gait metrics).
    pub fn feet_on_ground(&self) -> [bool; 4] {
        self.core.feet_on_ground()
    }

    /// This episode's changes from the nominal world.
    pub fn dynamics(&self) -> crate::physics::dynamics::Dynamics {
        self.core.episode.dynamics
    }

    /// The proprioceptive state as the robot's sensors report it.
    pub fn robot_state(&self) -> RobotState {
        self.core.robot_state()
    }

    /// Joint positions and velocities, contract order.
    pub fn joint_state(&self) -> ([f32; NUM_JOINTS], [f32; NUM_JOINTS]) {
        self.core.joint_state()
    }

    /// Number of objects in the scene.
    pub fn num_objects(&self) -> usize {
        self.core.handles.objects.len()
    }

    /// Whether object `i` counts as collected (loaded and retained).
    pub fn object_collected(&self, i: usize) -> bool {
        self.core.episode.collected.get(i).copied().unwrap_or(false)
    }

    /// Object `i`'s centre in the base frame, m (what perception reports).
    pub fn object_in_base(&self, i: usize) -> [f32; 3] {
        let t = self.core.trunk();
        let p = Vec3::from(self.object_position(i));
        arr(t.rotation.inverse() * (p - t.translation))
    }

    /// World pose of the trunk.
    pub fn trunk_pose(&self) -> Pose {
        *self.core.trunk()
    }

    /// Scoop centre in the world from the contract's forward kinematics of
    /// the measured joint angles and the trunk pose (what the controller
    /// computes; used by the metrics and the observation).
    pub fn scoop_center_fk(&self) -> [f32; 3] {
        let (q, _) = self.core.joint_state();
        let p = scoop_center_from_joints(&q);
        arr(self.core.trunk().transform_point(Vec3::new(p.x, p.y, p.z)))
    }

    /// Scoop centre in the world from the scoop (FR calf) body's pose. It
    /// differs from [`Self::scoop_center_fk`] only by the impulse joints'
    /// anchor drift (~1 mm).
    pub fn scoop_center_body(&self) -> [f32; 3] {
        let b = &self.core.physics.bodies[self.core.handles.scoop_body()];
        arr(b.position().transform_point(v3(scoop::CENTER)))
    }

    /// World position of object `i`'s centre.
    pub fn object_position(&self, i: usize) -> [f32; 3] {
        self.core.object_pos(i)
    }

    /// Object `i`'s pose and velocity.
    pub fn object_state(&self, i: usize) -> BodyState {
        BodyState::of(&self.core.physics.bodies[self.core.handles.objects[i].body])
    }

    /// Sets object `i`'s pose and velocity (scripted cases, tests).
    pub fn set_object(&mut self, i: usize, position: [f32; 3], linvel: [f32; 3]) {
        let h = self.core.handles.objects[i].body;
        let b = &mut self.core.physics.bodies[h];
        b.set_position(Pose::from_translation(v3(position)), true);
        b.set_linvel(v3(linvel), true);
        b.set_angvel(Vec3::ZERO, true);
    }

    /// Turns object `i` to `yaw` rad about the vertical (world frame), in
    /// place.
    pub fn set_object_yaw(&mut self, i: usize, yaw: f32) {
        let h = self.core.handles.objects[i].body;
        let b = &mut self.core.physics.bodies[h];
        let p = b.translation();
        b.set_position(Pose::from_parts(p, Rotation::from_rotation_z(yaw)), true);
    }

    /// Index of the target object: the nearest uncollected one to the base.
    pub fn target(&self) -> Option<usize> {
        self.core.target()
    }

    /// Makes object `i` not the target for the next `steps` policy steps
    /// (the nearest other uncollected object is, while one is left): a
    /// target the robot keeps circling without reaching its hand-over point
    /// is tried again later, from wherever the robot then comes.
    pub fn defer_target(&mut self, i: usize, steps: u32) {
        if let Some(d) = self.core.episode.deferred_until.get_mut(i) {
            *d = self.core.episode.steps.saturating_add(steps);
        }
    }

    /// Episode metrics so far.
    pub fn metrics(&self) -> EpisodeMetrics {
        self.core.episode.metrics
    }

    /// Policy steps taken in this episode.
    pub fn steps(&self) -> u32 {
        self.core.episode.steps
    }

    /// Moves this episode's clock on to `steps` policy steps, so that worlds
    /// started together end their first episodes at different times
    /// (legged_gym's random initial episode lengths).
    pub fn set_steps(&mut self, steps: u32) {
        self.core.episode.steps = steps;
    }

    /// The physics state (read-only; renderers, tests).
    pub fn physics(&self) -> &Physics {
        &self.core.physics
    }

    /// The handles of the world's parts.
    pub fn handles(&self) -> &Handles {
        &self.core.handles
    }

    /// The integration parameters in use.
    pub fn integration_parameters(&self) -> &IntegrationParameters {
        &self.params
    }

    /// What the robot senses now, without stepping (the observation a
    /// policy acts on after a start was set up by hand).
    pub fn current_info(&self) -> StepInfo {
        self.info(false)
    }

    /// Where this episode started.
    pub fn start_kind(&self) -> StartKind {
        self.core.episode.start
    }

    /// Full snapshot (see [`Snapshot`]).
    pub fn snapshot(&self) -> Snapshot {
        Snapshot(self.core.clone())
    }

    /// Restores a full snapshot taken from a world of the same configuration.
    pub fn restore(&mut self, snapshot: &Snapshot) {
        self.core = snapshot.0.clone();
        // The pipeline holds only workspace data; a fresh one keeps the
        // restored world independent of what this world did before.
        self.pipeline = PhysicsPipeline::new();
    }

    /// Compact robot-only snapshot (see [`RobotSnapshot`]).
    pub fn robot_snapshot(&self) -> RobotSnapshot {
        let c = &self.core;
        let mut bodies = Vec::with_capacity(NUM_JOINTS + 1);
        for h in core::iter::once(c.handles.trunk).chain(c.handles.child) {
            let b = &c.physics.bodies[h];
            bodies.push(BodyState::of(b));
        }
        RobotSnapshot { bodies, targets: c.episode.targets, action: c.episode.action }
    }

    /// Resets with `seed` (objects placed anew, relative to the restored
    /// robot for scoop-relative placements) and puts the robot into the
    /// snapshot's state.
    pub fn reset_to(&mut self, robot: &RobotSnapshot, seed: u64) -> StepInfo {
        self.reset(seed);
        self.place_robot(robot);
        let mut info = self.info(false);
        info.done = None;
        info
    }
}

impl Core {
    /// Fresh episode metrics; the toss height starts at the target's height.
    fn start_metrics(&mut self) {
        self.episode.metrics = EpisodeMetrics::default();
        self.episode.metrics.toss_height = self.target().map(|i| self.object_pos(i)[2]).unwrap_or(0.0);
    }

    fn trunk(&self) -> &Pose {
        self.physics.bodies[self.handles.trunk].position()
    }

    fn object_pos(&self, i: usize) -> [f32; 3] {
        arr(self.physics.bodies[self.handles.objects[i].body].translation())
    }

    fn target(&self) -> Option<usize> {
        let base = self.trunk().translation;
        let nearest = |deferred_too: bool| {
            (0..self.handles.objects.len())
                .filter(|&i| !self.episode.collected[i])
                .filter(|&i| deferred_too || self.episode.deferred_until[i] <= self.episode.steps)
                .min_by(|&a, &b| {
                    let da = (v3(self.object_pos(a)) - base).length_squared();
                    let db = (v3(self.object_pos(b)) - base).length_squared();
                    da.total_cmp(&db)
                })
        };
        // Deferred objects are targets again when nothing else is left.
        nearest(false).or_else(|| nearest(true))
    }

    /// Velocity of the trunk origin (where the IMU is taken to sit).
    fn base_velocity(&self) -> Vec3 {
        let b = &self.physics.bodies[self.handles.trunk];
        b.velocity_at_point(b.translation())
    }

    fn joint_state(&self) -> ([f32; NUM_JOINTS], [f32; NUM_JOINTS]) {
        let mut q = [0.0; NUM_JOINTS];
        let mut dq = [0.0; NUM_JOINTS];
        for j in 0..NUM_JOINTS {
            let p = &self.physics.bodies[self.handles.parent[j]];
            let c = &self.physics.bodies[self.handles.child[j]];
            let axis = joint_axis(j);
            let rel = p.rotation().inverse() * *c.rotation();
            let raw = 2.0 * Vec3::new(rel.x, rel.y, rel.z).dot(axis).atan2(rel.w);
            // Unwrap around the middle of the joint range: the thigh range
            // (-0.69..4.5 rad) is wider than pi on one side.
            let mid = 0.5 * (Q_MIN[j] + Q_MAX[j]);
            q[j] = mid + wrap_pi(raw - mid);
            dq[j] = (c.angvel() - p.angvel()).dot(p.rotation() * axis);
        }
        (q, dq)
    }

    fn robot_state(&self) -> RobotState {
        let t = *self.trunk();
        let r = t.rotation;
        let (q, dq) = self.joint_state();
        let w = self.physics.bodies[self.handles.trunk].angvel();
        RobotState { orientation: [r.w, r.x, r.y, r.z], gyro: arr(r.inverse() * w), accel: self.episode.accel, q, dq }
    }

    /// Contact force between the scoop floor and object `i`, N.
    fn scoop_force(&self, i: usize) -> f32 {
        self.physics
            .narrow_phase
            .contact_pair(self.handles.scoop_floor(), self.handles.objects[i].collider)
            .map(|p| p.total_impulse_magnitude() / PHYSICS_DT)
            .unwrap_or(0.0)
    }

    /// A kick to the trunk body at every push interval (the dynamics'
    /// pushes; the whole robot's velocity changes by less).
    fn push(&mut self) {
        let Some(p) = self.episode.dynamics.push else { return };
        let every = ((p.interval_s / CONTROL_DT).round() as u32).max(1);
        let k = self.episode.steps;
        if k == 0 || !k.is_multiple_of(every) {
            return;
        }
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(self.episode.noise_seed ^ u64::from(k) ^ 0x7075_7368);
        let kick = Vec3::new(rng.random_range(-1.0..1.0f32), rng.random_range(-1.0..1.0f32), 0.0) * p.max_speed;
        let b = &mut self.physics.bodies[self.handles.trunk];
        b.set_linvel(b.linvel() + kick, true);
    }

    /// Whether `collider` touches the ground: a contact with a non-zero
    /// impulse in the last substep (predicted contacts up to 2 cm away
    /// carry none).
    fn on_ground(&self, collider: ColliderHandle) -> bool {
        self.physics
            .narrow_phase
            .contact_pair(self.handles.ground, collider)
            .is_some_and(|p| p.total_impulse_magnitude() > 0.0)
    }

    /// Whether each foot (leg order) touches the ground.
    fn feet_on_ground(&self) -> [bool; 4] {
        core::array::from_fn(|l| self.on_ground(self.handles.feet[l]))
    }

    /// The trunk box touches the ground.
    fn trunk_ground_contact(&self) -> bool {
        self.on_ground(self.handles.trunk_collider)
    }
}

/// Scoop tip (far end of the floor) in the base frame at the default pose
/// ([`scoop_toss::kinematics::default_scoop_tip`]).
pub fn default_scoop_tip_in_base() -> [f32; 3] {
    scoop_toss::kinematics::default_scoop_tip()
}

/// Where an object's centre rests on the scoop floor (2 mm above it, at
/// the scoop centre) in the base frame at the default pose.
pub fn default_in_scoop_position(kind: crate::physics::objects::ObjectKind) -> [f32; 3] {
    let j = Leg::FrontRight.first_joint();
    let calf = leg_poses(Leg::FrontRight, [DEFAULT_POSE[j], DEFAULT_POSE[j + 1], DEFAULT_POSE[j + 2]]).calf;
    let up = -kind.shape().compute_local_aabb().mins.z + 0.002;
    let (c, n) = (scoop::CENTER, scoop::FLOOR_NORMAL);
    let p = calf * nalgebra::Point3::new(c[0] + n[0] * up, c[1] + n[1] * up, c[2] + n[2] * up);
    [p.x, p.y, p.z]
}

fn place_objects(
    config: &SceneConfig,
    trunk: &Pose,
    rng: &mut Xoshiro256PlusPlus,
) -> Vec<(crate::physics::objects::ObjectKind, Pose)> {
    let mut out: Vec<(crate::physics::objects::ObjectKind, Pose)> = Vec::with_capacity(config.objects.len());
    for (i, &kind) in config.objects.iter().enumerate() {
        let z = kind.rest_height() + 0.001;
        let pos = match &config.placement {
            Placement::Fixed(p) => v3(p[i]),
            Placement::ScoopFront { radius } => {
                let tip = trunk.transform_point(v3(default_scoop_tip_in_base()));
                let centre = tip + trunk.rotation * Vec3::new(0.05, 0.0, 0.0);
                sample_disc(rng, centre, *radius, 0.0, trunk, &out, z)
            }
            // The extra draw only when the option is on: the paper's scene
            // keeps its random stream (and every seeded evaluation its targets).
            Placement::AroundBase { radius, min }
                if config.rear_fraction > 0.0 && rng.random_range(0.0..1.0f32) < config.rear_fraction =>
            {
                let back = heading(trunk.rotation) + core::f32::consts::PI;
                let sector = (back - core::f32::consts::FRAC_PI_6, back + core::f32::consts::FRAC_PI_6);
                sample_disc_in(rng, trunk.translation, *radius, *min, sector, trunk, &out, z)
            }
            Placement::AroundBase { radius, min } => sample_disc(rng, trunk.translation, *radius, *min, trunk, &out, z),
        };
        out.push((kind, Pose::from_translation(pos)));
    }
    out
}

/// Uniform sample in a disc, rejecting points under the robot (its footprint
/// box) or within 8 cm of an object already placed; gives up after 64 tries
/// and takes the last sample (never loops forever).
fn sample_disc(
    rng: &mut Xoshiro256PlusPlus,
    centre: Vec3,
    radius: f32,
    min: f32,
    trunk: &Pose,
    placed: &[(crate::physics::objects::ObjectKind, Pose)],
    z: f32,
) -> Vec3 {
    sample_disc_in(rng, centre, radius, min, (0.0, core::f32::consts::TAU), trunk, placed, z)
}

/// [`sample_disc`] restricted to the angles `sector` (world frame, rad).
#[allow(clippy::too_many_arguments)]
fn sample_disc_in(
    rng: &mut Xoshiro256PlusPlus,
    centre: Vec3,
    radius: f32,
    min: f32,
    sector: (f32, f32),
    trunk: &Pose,
    placed: &[(crate::physics::objects::ObjectKind, Pose)],
    z: f32,
) -> Vec3 {
    let mut p = Vec3::new(centre.x, centre.y, z);
    for _ in 0..64 {
        let u: f32 = rng.random_range(0.0..1.0);
        let a: f32 = rng.random_range(sector.0..sector.1);
        let r = (min * min + (radius * radius - min * min).max(0.0) * u).sqrt();
        p = Vec3::new(centre.x + r * a.cos(), centre.y + r * a.sin(), z);
        let b = trunk.inverse_transform_point(p);
        let under_robot = b.x.abs() < 0.3 && b.y.abs() < 0.2;
        let crowded = placed.iter().any(|(_, q)| (q.translation - p).length() < 0.08);
        if !under_robot && !crowded {
            break;
        }
        if radius == 0.0 {
            break;
        }
    }
    p
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Bearing of object 0 from the trunk's heading, rad in (-pi, pi].
    fn bearing(w: &World) -> f32 {
        let t = w.trunk_pose();
        let o = t.inverse_transform_point(Vec3::from(w.object_position(0)));
        o.y.atan2(o.x)
    }

    #[test]
    fn rear_fraction_puts_targets_behind_and_off_keeps_the_paper_scene() {
        let scene = |rear_fraction| SceneConfig {
            placement: Placement::AroundBase { radius: 5.0, min: 0.0 },
            rear_fraction,
            ..SceneConfig::default()
        };
        let mut behind = World::new(scene(1.0), 3);
        let mut uniform = World::new(scene(0.0), 3);
        let mut front = 0;
        for seed in 0..40 {
            behind.reset(seed);
            assert!(bearing(&behind).abs() > 150f32.to_radians() - 0.05, "seed {seed}: {}", bearing(&behind));
            uniform.reset(seed);
            front += (bearing(&uniform).abs() < 90f32.to_radians()) as usize;
        }
        assert!(front > 5, "uniform targets also lie in front ({front}/40)");
        // Off draws nothing extra: the target is the plain disc sample of
        // the seed's stream, as before the option existed.
        let w = World::new(scene(0.0), 11);
        let trunk = Pose::from_translation(Vec3::new(0.0, 0.0, w.config().start_height));
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(11);
        let z = crate::physics::objects::ObjectKind::Cube.rest_height() + 0.001;
        let want = sample_disc(&mut rng, trunk.translation, 5.0, 0.0, &trunk, &[], z);
        assert_eq!(w.object_position(0), want.to_array());
    }
}
