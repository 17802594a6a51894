//! The approach task (paper, section 3.2 "Approach Policy", appendix C):
//! walk the scoop to a target object placed uniformly within 5 m of the
//! base. THE reward of `pi_approach` is [`reward_terms`]; everything else in
//! this file is its scene, its success rule and its options.
//!
//! ```text
//! r = w3 * min(<v, d_obj>, v_des) + w4 * exp(-w5 * |yaw_obj - yaw|) + r_reg
//! r_reg = w6 |joint acc|^2 + w7 |a_{t-1} - a_t|^2 + w8 |tau|^2
//! ```
//!
//! - `v`: base (trunk centre-of-mass) linear velocity, horizontal plane,
//!   world frame;
//! - `d_obj`: horizontal unit vector from the scoop centre (forward
//!   kinematics of the measured joints, as the controller computes it) to the
//!   object centre; `yaw_obj` its yaw; `yaw` the base heading (yaw of the
//!   trunk's x axis); their difference wrapped to [-pi, pi];
//! - joint acceleration: finite difference of the joint velocities over the
//!   policy period (0.02 s); `tau`: the PD torques of the step's last
//!   physics substep; `a`: the applied (clipped) actions.
//!
//! Weights: w3 3.5, w4 1.0, w5 1.0, v_des 0.3 m/s, w6 -1e-2, w7 -3e-3,
//! w8 -1e-5 ([`ApproachWeights::PAPER`]).
//!
//! Episode: success (terminal) when the scoop centre is within 10 cm of the
//! object ([`crate::physics::metrics::APPROACH_RADIUS`]); 20 s time limit (a time-out:
//! the trainer bootstraps it).
//!
//! Options ([`ApproachOptions`]; all off or at the paper's value by
//! default, every one recorded in the model's provenance and card):
//! termination on falls and a fall penalty, a scale on r_reg, multiplying
//! the reward by the policy period (legged_gym's convention), a curriculum
//! on the target radius, fewer solver iterations, and an arrival rule for
//! the hand-over to scoop_toss ([`Arrival`]: stop with the cube at the
//! point scoop_toss starts from, instead of running through the 10 cm).

use core::f32::consts::PI;

use scoop_toss::robot::{CONTROL_DT, NUM_JOINTS};

use super::{Outcome, StepContext, Task};
use crate::physics::config::{EpisodeConfig, Placement, SceneConfig};
use crate::physics::objects::ObjectKind;

/// The reward weights of `pi_approach`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ApproachWeights {
    /// Velocity-toward-object weight.
    pub w3: f32,
    /// Heading-alignment weight.
    pub w4: f32,
    /// Heading-alignment sharpness, 1/rad.
    pub w5: f32,
    /// Desired speed, m/s.
    pub v_des: f32,
    /// Joint acceleration penalty weight.
    pub w6: f32,
    /// Action rate penalty weight.
    pub w7: f32,
    /// Torque penalty weight.
    pub w8: f32,
}

impl ApproachWeights {
    /// The paper's values (section 3.2, appendix C).
    pub const PAPER: Self = Self { w3: 3.5, w4: 1.0, w5: 1.0, v_des: 0.3, w6: -1e-2, w7: -3e-3, w8: -1e-5 };
}

impl Default for ApproachWeights {
    fn default() -> Self {
        Self::PAPER
    }
}

/// What the reward is computed from (all horizontal quantities in the world
/// frame).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RewardInputs {
    /// Base linear velocity, x and y, m/s.
    pub base_velocity: [f32; 2],
    /// Base heading (yaw), rad.
    pub base_yaw: f32,
    /// Scoop centre, x and y, m.
    pub scoop: [f32; 2],
    /// Target object centre, x and y, m.
    pub object: [f32; 2],
    /// Joint velocities after the step, rad/s.
    pub dq: [f32; NUM_JOINTS],
    /// Joint velocities before the step, rad/s.
    pub prev_dq: [f32; NUM_JOINTS],
    /// Action of this step.
    pub action: [f32; NUM_JOINTS],
    /// Action of the previous step.
    pub prev_action: [f32; NUM_JOINTS],
    /// Joint torques, N*m.
    pub torques: [f32; NUM_JOINTS],
}

/// The reward's terms, each already weighted.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RewardTerms {
    /// `w3 * min(<v, d_obj>, v_des)`.
    pub velocity: f32,
    /// `w4 * exp(-w5 * |yaw_obj - yaw|)`.
    pub heading: f32,
    /// `w6 * |joint acc|^2`.
    pub joint_acc: f32,
    /// `w7 * |a_{t-1} - a_t|^2`.
    pub action_rate: f32,
    /// `w8 * |tau|^2`.
    pub torque: f32,
}

impl RewardTerms {
    /// r_reg.
    pub fn regularization(&self) -> f32 {
        self.joint_acc + self.action_rate + self.torque
    }

    /// The paper's reward: all terms summed.
    pub fn total(&self) -> f32 {
        self.velocity + self.heading + self.regularization()
    }
}

/// Wraps an angle to [-pi, pi].
pub fn wrap_angle(a: f32) -> f32 {
    let w = (a + PI).rem_euclid(2.0 * PI) - PI;
    if w < -PI { w + 2.0 * PI } else { w }
}

/// The approach reward's terms (the paper's formula, nothing added).
pub fn reward_terms(w: &ApproachWeights, x: &RewardInputs) -> RewardTerms {
    let d = [x.object[0] - x.scoop[0], x.object[1] - x.scoop[1]];
    let len = (d[0] * d[0] + d[1] * d[1]).sqrt();
    // On top of the object the direction is undefined: no velocity credit,
    // heading counted as aligned (the episode ends there anyway).
    let (dir, yaw_obj) =
        if len > 1e-6 { ([d[0] / len, d[1] / len], d[1].atan2(d[0])) } else { ([0.0, 0.0], x.base_yaw) };
    let v_toward = x.base_velocity[0] * dir[0] + x.base_velocity[1] * dir[1];
    let dyaw = wrap_angle(yaw_obj - x.base_yaw).abs();
    let [joint_acc, action_rate, torque] =
        super::regularization([w.w6, w.w7, w.w8], &x.dq, &x.prev_dq, &x.action, &x.prev_action, &x.torques);
    RewardTerms {
        velocity: w.w3 * v_toward.min(w.v_des),
        heading: w.w4 * (-w.w5 * dyaw).exp(),
        joint_acc,
        action_rate,
        torque,
    }
}

/// Curriculum on the target radius: start close, widen when the agent
/// succeeds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RadiusCurriculum {
    /// Initial radius, m.
    pub start: f32,
    /// Increment, m.
    pub step: f32,
    /// Success rate at or above which the radius grows.
    pub threshold: f32,
    /// Episodes pooled (over iterations) before each decision.
    pub min_episodes: u64,
}

/// The task's options. `Default` is the paper's task exactly.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ApproachOptions {
    /// Reward weights.
    pub weights: ApproachWeights,
    /// Targets uniformly (by area) within this radius of the base, m
    /// (paper: 5).
    pub radius: f32,
    /// End the episode when the robot falls (paper: no; the sim's fall
    /// criterion, [`crate::physics::metrics::fallen`]).
    pub terminate_on_fall: bool,
    /// Seconds a trunk tilted over 30 degrees may last before it counts as
    /// a fall ([`crate::physics::config::EpisodeConfig::down_limit`]; paper: not
    /// said; default `INFINITY`, never).
    pub down_limit: f32,
    /// Added to the reward of the step the robot falls in (paper: 0).
    pub fall_penalty: f32,
    /// Added to the reward of the successful step (paper: 0). Without it the
    /// success termination forfeits the positive per-step rewards that
    /// staying near the object earns, so a return-maximizing agent learns
    /// stay short of the 10 cm (the first run: the success rate fell while
    /// the reward rose and time-outs grew).
    pub success_bonus: f32,
    /// Factor on r_reg (paper: 1).
    pub reg_scale: f32,
    /// Multiply the whole reward by the policy period 0.02 s, as legged_gym
    /// (the paper's code base) does with its reward scales (paper: not said;
    /// off here means per-step rewards as printed).
    pub dt_scale: bool,
    /// Target-radius curriculum (paper: none).
    pub curriculum: Option<RadiusCurriculum>,
    /// Solver iterations (paper: n/a; default the sim's).
    pub solver_iterations: usize,
    /// Fraction of training targets drawn behind the robot
    /// ([`SceneConfig::rear_fraction`]; paper: 0, targets uniform).
    pub rear_fraction: f32,
    /// The arrival rule for the hand-over (paper: none; see [`Arrival`]).
    pub arrival: Option<Arrival>,
    /// Gait penalties against the hop (paper: none; see [`GaitPenalty`]).
    pub gait: GaitPenalty,
}

/// Penalties on an unsound gait, an option beside the paper's reward: a
/// step with all four feet off the ground, and the trunk above a height
/// (the hop that turns the robot towards a target behind it).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct GaitPenalty {
    /// Reward subtracted per step with all four feet off the ground
    /// (before the dt scale, like every shaping term).
    pub airborne: f32,
    /// Trunk height above which the penalty grows, m (`None`: off).
    pub max_height: Option<f32>,
    /// Reward subtracted per step per cm above `max_height` (before the dt
    /// scale).
    pub per_cm: f32,
    /// Reward subtracted per step times sin^2 of the trunk's tilt (the
    /// squared horizontal part of the gravity in the base frame, legged_gym's
    /// orientation term; before the dt scale). The walk network falls most
    /// after a hand-back with the trunk tilted: a level trunk is the dense
    /// signal the sparse fall penalty lacks.
    pub tilt: f32,
}

impl GaitPenalty {
    /// The penalty of one step (positive; 0 when off).
    pub fn of(&self, world: &crate::physics::world::World) -> f32 {
        let mut p = 0.0;
        if self.airborne > 0.0 && !world.feet_on_ground().iter().any(|&c| c) {
            p += self.airborne;
        }
        if let Some(h) = self.max_height {
            p += self.per_cm * (100.0 * (world.trunk_pose().translation.z - h)).max(0.0);
        }
        if self.tilt > 0.0 {
            p += self.tilt * tilt_sin2(world.trunk_pose().rotation);
        }
        p
    }
}

/// sin^2 of a trunk's tilt from the vertical: the squared horizontal part
/// of the world's up axis seen from the trunk.
pub fn tilt_sin2(rotation: rapier3d::math::Rotation) -> f32 {
    let up = rotation.inverse() * rapier3d::math::Vec3::Z;
    up.x * up.x + up.y * up.y
}

impl Default for ApproachOptions {
    fn default() -> Self {
        Self {
            weights: ApproachWeights::PAPER,
            radius: 5.0,
            terminate_on_fall: false,
            down_limit: f32::INFINITY,
            fall_penalty: 0.0,
            success_bonus: 0.0,
            reg_scale: 1.0,
            dt_scale: false,
            curriculum: None,
            solver_iterations: crate::physics::model::SOLVER_ITERATIONS,
            rear_fraction: 0.0,
            arrival: None,
            gait: GaitPenalty::default(),
        }
    }
}

/// Time limit, s.
pub const TIME_LIMIT: f32 = 20.0;

/// The arrival rule (option; paper: none). The paper's approach succeeds
/// the moment the scoop centre comes within 10 cm, at whatever speed: the
/// shipped expert arrives at about 1.1 m/s, and scoop_toss's demonstrated
/// motion starts from a standing robot with the cube 5 cm in front of the
/// scoop tip. With this rule an episode succeeds only when the cube lies
/// within `radius` of [`ready_point`], the trunk moves slower than `speed`
/// and the joints are within `pose` (mean absolute, rad) of the default
/// pose, the stance the demonstrated motion starts from (the shipped
/// expert's gait is 0.49 rad off it, and holding the default pose from
/// there moves the robot about 10 cm); the limits tighten from the
/// `start_*` ones over `levels`
/// curriculum levels, one level each time the pooled success rate reaches
/// `threshold` over at least `min_episodes` episodes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Arrival {
    /// Final distance limit, m.
    pub radius: f32,
    /// Final horizontal trunk speed limit, m/s.
    pub speed: f32,
    /// Distance limit at level 0, m.
    pub start_radius: f32,
    /// Speed limit at level 0, m/s.
    pub start_speed: f32,
    /// Final limit on the mean |q - default pose|, rad (infinite: none).
    pub pose: f32,
    /// Pose limit at level 0, rad.
    pub start_pose: f32,
    /// Levels from the start limits to the final ones (0: final at once).
    pub levels: u32,
    /// Success rate that tightens the limits.
    pub threshold: f32,
    /// Episodes pooled before each decision.
    pub min_episodes: u64,
    /// Weight of a penalty near the object (0: none, the success bonus
    /// alone): `-shaping * (pose error + trunk speed) * exp(-(d / 0.15 m)^2)`
    /// per step, `d` the object's distance from the ready point, so the
    /// last steps toward the object pay for stopping in the default stance.
    pub shaping: f32,
    /// Where the cube is to lie, from the ready point (ahead, left; m;
    /// zero: the ready point). The reward's reference point moves with it.
    pub offset: [f32; 2],
}

/// Length scale of [`Arrival::shaping`], m.
pub const SHAPING_RANGE: f32 = 0.15;

impl Arrival {
    /// (distance, speed, pose) limits at `level`, linear from the start
    /// limits to the final ones.
    pub fn limits(&self, level: u32) -> (f32, f32, f32) {
        if self.levels == 0 || level >= self.levels {
            return (self.radius, self.speed, self.pose);
        }
        let t = level as f32 / self.levels as f32;
        let lerp = |a: f32, b: f32| if a == b { a } else { a + t * (b - a) };
        (lerp(self.start_radius, self.radius), lerp(self.start_speed, self.speed), lerp(self.start_pose, self.pose))
    }

    /// Whether a hand-over at `level` is reached with the cube `error` (m)
    /// from the rule's place (the ready point moved by `offset`), the trunk at `speed` (m/s) and the joints
    /// `pose_error` (rad, mean absolute) off the default pose.
    pub fn reached(&self, level: u32, error: [f32; 2], speed: f32, pose_error: f32) -> bool {
        let (r, v, p) = self.limits(level);
        error[0].hypot(error[1]) < r && speed < v && pose_error < p
    }

    /// The rule at fixed limits (no levels, no shaping): where the
    /// simulator's tools hand over.
    pub fn fixed(radius: f32, speed: f32, pose: f32) -> Self {
        Self {
            radius,
            speed,
            start_radius: radius,
            start_speed: speed,
            pose,
            start_pose: pose,
            levels: 0,
            threshold: 1.0,
            min_episodes: 0,
            shaping: 0.0,
            offset: [0.0; 2],
        }
    }

    /// World `w`'s object `i` relative to the rule's place (the ready point
    /// moved by `offset`, trunk heading frame, m), and the trunk's
    /// horizontal speed (m/s).
    pub fn place_error(&self, w: &crate::physics::world::World, i: usize) -> ([f32; 2], f32) {
        let (e, speed) = arrival_error(w, i);
        ([e[0] - self.offset[0], e[1] - self.offset[1]], speed)
    }

    /// [`Arrival::reached`] for world `w`'s object `i`, its joints at `q`.
    pub fn reached_in(&self, level: u32, w: &crate::physics::world::World, i: usize, q: &[f32; NUM_JOINTS]) -> bool {
        let (e, speed) = self.place_error(w, i);
        self.reached(level, e, speed, pose_error(q))
    }
}

/// Where scoop_toss wants the cube, in the trunk's heading frame (x ahead,
/// y left, from the trunk origin), m: 5 cm ahead of the scoop tip at the
/// default pose, the centre of its training placements
/// ([`Placement::ScoopFront`]); the controller's hand-over uses the same
/// point ([`scoop_toss::kinematics::ready_point`]).
pub fn ready_point() -> [f32; 2] {
    scoop_toss::kinematics::ready_point()
}

/// The trunk's heading: the yaw of its x axis, rad.
fn trunk_yaw(w: &crate::physics::world::World) -> f32 {
    crate::physics::world::heading(w.trunk_pose().rotation)
}

/// Object `i` relative to [`ready_point`] in the trunk's heading frame (m),
/// and the trunk's horizontal speed (m/s).
pub fn arrival_error(w: &crate::physics::world::World, i: usize) -> ([f32; 2], f32) {
    let trunk = w.trunk_pose();
    let (s, c) = trunk_yaw(w).sin_cos();
    let o = w.object_position(i);
    let (dx, dy) = (o[0] - trunk.translation.x, o[1] - trunk.translation.y);
    let r = ready_point();
    let v = w.physics().bodies[w.handles().trunk].linvel();
    ([c * dx + s * dy - r[0], -s * dx + c * dy - r[1]], v.x.hypot(v.y))
}

/// Mean |q - default pose| of the measured joints, rad.
pub fn pose_error(q: &[f32; NUM_JOINTS]) -> f32 {
    let d = scoop_toss::robot::DEFAULT_POSE;
    (0..NUM_JOINTS).map(|j| (q[j] - d[j]).abs()).sum::<f32>() / NUM_JOINTS as f32
}

/// The ready point moved by `offset` (ahead, left), in world coordinates
/// (horizontal), m.
fn ready_point_world(w: &crate::physics::world::World, offset: [f32; 2]) -> [f32; 2] {
    let trunk = w.trunk_pose();
    let (s, c) = trunk_yaw(w).sin_cos();
    let r = ready_point();
    let r = [r[0] + offset[0], r[1] + offset[1]];
    [trunk.translation.x + c * r[0] - s * r[1], trunk.translation.y + s * r[0] + c * r[1]]
}

/// The approach task.
#[derive(Clone, Debug, PartialEq)]
pub struct Approach {
    /// Options.
    pub options: ApproachOptions,
    /// Current target radius (the curriculum's state), m.
    pub current_radius: f32,
    /// Episodes and successes pooled toward the next curriculum decision.
    pub pooled: (u64, u64),
    /// The arrival rule's level (the curriculum's state with [`Arrival`]).
    pub arrival_level: u32,
}

impl Approach {
    /// The task with `options`.
    pub fn new(options: ApproachOptions) -> Self {
        let current_radius = options.curriculum.map_or(options.radius, |c| c.start.min(options.radius));
        Self { options, current_radius, pooled: (0, 0), arrival_level: 0 }
    }

    /// The scene with targets within `radius` (evaluation uses the full 5 m).
    pub fn scene_with_radius(&self, radius: f32) -> SceneConfig {
        SceneConfig {
            objects: vec![ObjectKind::Cube],
            placement: Placement::AroundBase { radius, min: 0.0 },
            episode: EpisodeConfig {
                load_time_limit: f32::INFINITY,
                retain: 5.0,
                timeout: TIME_LIMIT,
                terminate_on_fall: self.options.terminate_on_fall,
                down_limit: self.options.down_limit,
            },
            solver_iterations: self.options.solver_iterations,
            ..SceneConfig::default()
        }
    }

    /// Reward inputs of a step. With the arrival rule the reference point
    /// is the ready point instead of the scoop centre, so the velocity term
    /// pays for walking the ready point to the object.
    pub fn inputs(&self, ctx: &StepContext<'_>) -> RewardInputs {
        let w = ctx.world;
        let v = w.physics().bodies[w.handles().trunk].linvel();
        let scoop = w.scoop_center_fk();
        let reference = match self.options.arrival {
            Some(a) => ready_point_world(w, a.offset),
            None => [scoop[0], scoop[1]],
        };
        let object = ctx.info.target.map_or(scoop, |i| w.object_position(i));
        RewardInputs {
            base_velocity: [v.x, v.y],
            base_yaw: trunk_yaw(w),
            scoop: reference,
            object: [object[0], object[1]],
            dq: ctx.info.state.dq,
            prev_dq: *ctx.prev_dq,
            action: *ctx.action,
            prev_action: *ctx.prev_action,
            torques: ctx.info.torques,
        }
    }

    /// The full shaped reward of a step: the paper's terms with the
    /// options applied.
    pub fn shaped_reward(&self, terms: &RewardTerms, fell: bool, success: bool) -> f32 {
        let o = &self.options;
        let mut r = terms.velocity + terms.heading + o.reg_scale * terms.regularization();
        if fell {
            r += o.fall_penalty;
        }
        if success {
            r += o.success_bonus;
        }
        if o.dt_scale {
            r *= CONTROL_DT;
        }
        r
    }
}

impl Task for Approach {
    fn name(&self) -> &'static str {
        "approach"
    }

    /// The training scene: the current radius, and the rear-target option
    /// (evaluation scenes come from [`Approach::scene_with_radius`]: uniform).
    fn scene(&self) -> SceneConfig {
        SceneConfig { rear_fraction: self.options.rear_fraction, ..self.scene_with_radius(self.current_radius) }
    }

    fn evaluate(&self, ctx: &StepContext<'_>) -> Outcome {
        let terms = reward_terms(&self.options.weights, &self.inputs(ctx));
        // A fall is penalized on the step it ends the episode (or on every
        // fallen step when falls do not terminate).
        // Success: the paper's 10 cm, or the arrival rule at its level.
        let (success, shaping) = match (self.options.arrival, ctx.info.target) {
            (None, _) => (ctx.info.approach, 0.0),
            (Some(_), None) => (false, 0.0),
            (Some(a), Some(i)) => {
                let (e, speed) = a.place_error(ctx.world, i);
                let pose = pose_error(&ctx.info.state.q);
                let near = (-(e[0].hypot(e[1]) / SHAPING_RANGE).powi(2)).exp();
                (a.reached(self.arrival_level, e, speed, pose), -a.shaping * (pose + speed) * near)
            }
        };
        let mut reward = self.shaped_reward(&terms, ctx.info.fallen, success);
        let shaping = shaping - self.options.gait.of(ctx.world);
        if shaping != 0.0 {
            reward += if self.options.dt_scale { shaping * CONTROL_DT } else { shaping };
        }
        Outcome { reward, success }
    }

    fn update_curriculum(&mut self, episodes: u64, successes: u64) -> bool {
        if let Some(a) = self.options.arrival {
            let Some(rate) = super::pooled_rate(&mut self.pooled, episodes, successes, a.min_episodes) else {
                return false;
            };
            let tighten = rate >= a.threshold && self.arrival_level < a.levels;
            self.arrival_level += tighten as u32;
            return tighten;
        }
        let Some(c) = self.options.curriculum else { return false };
        let Some(rate) = super::pooled_rate(&mut self.pooled, episodes, successes, c.min_episodes) else {
            return false;
        };
        if rate >= c.threshold && self.current_radius < self.options.radius {
            self.current_radius = (self.current_radius + c.step).min(self.options.radius);
            true
        } else {
            false
        }
    }

    fn curriculum_level(&self) -> f32 {
        self.current_radius
    }

    fn progress_fields(&self) -> super::ProgressFields {
        super::ProgressFields { level: self.arrival_level, radius: self.current_radius, ..Default::default() }
    }

    fn curriculum_state(&self) -> Vec<f32> {
        // Counts stay exact in f32 up to 2^24 episodes per decision.
        let mut s = vec![self.current_radius, self.pooled.0 as f32, self.pooled.1 as f32];
        if self.options.arrival.is_some() {
            s.push(self.arrival_level as f32);
        }
        s
    }

    fn set_curriculum_state(&mut self, state: &[f32]) -> crate::Result<()> {
        let (head, level) = match state {
            [h @ .., l] if state.len() == 4 && l.is_finite() && *l >= 0.0 => (h, *l as u32),
            _ => (state, 0),
        };
        match head {
            [r, e, s] if r.is_finite() && *r >= 0.0 && *e >= 0.0 && *s >= 0.0 => {
                self.current_radius = *r;
                self.pooled = (*e as u64, *s as u64);
                self.arrival_level = level;
                Ok(())
            }
            _ => Err(crate::Error::State(format!(
                "approach curriculum state {state:?}: expected radius, episodes, successes (and the arrival level)"
            ))),
        }
    }

    fn describe(&self) -> String {
        let o = &self.options;
        let cur = match o.curriculum {
            Some(c) => format!(
                "radius curriculum start {} m step {} m at success >= {} over >= {} episodes",
                c.start, c.step, c.threshold, c.min_episodes
            ),
            None => "no curriculum".into(),
        };
        let arrival = match o.arrival {
            Some(a) => {
                format!(
                    ", arrival: cube within {} m of the ready point, trunk below {} m/s, joints within {} rad of the default pose (from {} m, {} m/s, {} rad over {} levels at success >= {} over >= {} episodes), shaping {}",
                    a.radius,
                    a.speed,
                    a.pose,
                    a.start_radius,
                    a.start_speed,
                    a.start_pose,
                    a.levels,
                    a.threshold,
                    a.min_episodes,
                    a.shaping
                ) + &if a.offset == [0.0; 2] {
                    String::new()
                } else {
                    format!(", the cube's place {:?} m (ahead, left) from the ready point", a.offset)
                }
            }
            None => String::new(),
        };
        let g = o.gait;
        let gait = if g == GaitPenalty::default() {
            String::new()
        } else {
            format!(
                ", gait penalty: {} per airborne step, {} per cm of trunk above {}, {} x sin^2(tilt) per step",
                g.airborne,
                g.per_cm,
                g.max_height.map_or("-".into(), |h| format!("{h} m")),
                g.tilt
            )
        };
        format!(
            "approach: targets within {} m, weights {:?}, terminate_on_fall {}, fall_penalty {}, success_bonus {}, reg_scale {}, dt_scale {}, {cur}, solver_iterations {}, rear_fraction {}{arrival}{gait}{down}",
            o.radius,
            o.weights,
            o.terminate_on_fall,
            o.fall_penalty,
            o.success_bonus,
            o.reg_scale,
            o.dt_scale,
            o.solver_iterations,
            o.rear_fraction,
            down = if o.down_limit.is_finite() { format!(", down_limit {} s", o.down_limit) } else { String::new() }
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn still() -> RewardInputs {
        RewardInputs {
            base_velocity: [0.0; 2],
            base_yaw: 0.0,
            scoop: [0.0; 2],
            object: [2.0, 0.0],
            dq: [0.0; NUM_JOINTS],
            prev_dq: [0.0; NUM_JOINTS],
            action: [0.0; NUM_JOINTS],
            prev_action: [0.0; NUM_JOINTS],
            torques: [0.0; NUM_JOINTS],
        }
    }

    const W: ApproachWeights = ApproachWeights::PAPER;

    fn close(a: f32, b: f32) -> bool {
        (a - b).abs() < 1e-5 * (1.0 + b.abs())
    }

    #[test]
    fn standing_still_facing_the_object_earns_the_heading_term_only() {
        let t = reward_terms(&W, &still());
        assert_eq!(t.velocity, 0.0);
        assert!(close(t.heading, 1.0));
        assert_eq!(t.regularization(), 0.0);
        assert!(close(t.total(), 1.0));
    }

    #[test]
    fn velocity_term_is_capped_at_v_des() {
        // Toward the object at 0.2 m/s: 3.5 * 0.2.
        let t = reward_terms(&W, &RewardInputs { base_velocity: [0.2, 0.0], ..still() });
        assert!(close(t.velocity, 0.7), "{}", t.velocity);
        // At 1 m/s: capped at 3.5 * 0.3.
        let t = reward_terms(&W, &RewardInputs { base_velocity: [1.0, 0.0], ..still() });
        assert!(close(t.velocity, 1.05));
        // Away at 0.5 m/s: negative, uncapped below.
        let t = reward_terms(&W, &RewardInputs { base_velocity: [-0.5, 0.0], ..still() });
        assert!(close(t.velocity, -1.75));
        // Sideways: no credit.
        let t = reward_terms(&W, &RewardInputs { base_velocity: [0.0, 0.8], ..still() });
        assert!(t.velocity.abs() < 1e-6);
    }

    #[test]
    fn direction_is_from_the_scoop_not_the_base() {
        // Scoop 1 m ahead of the object along x: the object is behind it.
        let x = RewardInputs { scoop: [3.0, 0.0], base_velocity: [0.2, 0.0], ..still() };
        let t = reward_terms(&W, &x);
        assert!(close(t.velocity, -0.7));
        assert!(close(t.heading, (-PI).exp()));
    }

    #[test]
    fn heading_term_wraps_the_angle() {
        // Object at yaw +170 deg, base at -170 deg: 20 deg apart, not 340.
        let a = 170f32.to_radians();
        let x = RewardInputs { object: [a.cos(), a.sin()], base_yaw: -a, ..still() };
        let t = reward_terms(&W, &x);
        assert!(close(t.heading, (-(20f32.to_radians())).exp()), "{}", t.heading);
        // 90 deg off.
        let x = RewardInputs { object: [0.0, 1.0], ..still() };
        assert!(close(reward_terms(&W, &x).heading, (-PI / 2.0).exp()));
        assert!(close(wrap_angle(3.0 * PI), PI) || close(wrap_angle(3.0 * PI), -PI));
        assert!(close(wrap_angle(-0.5), -0.5));
        assert!(close(wrap_angle(2.0 * PI + 0.25), 0.25));
    }

    #[test]
    fn regularization_terms() {
        let mut x = still();
        // One joint accelerates by 1 rad/s in 0.02 s: 50 rad/s^2.
        x.dq[4] = 1.0;
        x.action[0] = 0.5;
        x.prev_action[0] = -0.5;
        x.torques[2] = 10.0;
        x.torques[3] = -10.0;
        let t = reward_terms(&W, &x);
        assert!(close(t.joint_acc, -1e-2 * 2500.0), "{}", t.joint_acc);
        assert!(close(t.action_rate, -3e-3 * 1.0));
        assert!(close(t.torque, -1e-5 * 200.0));
        assert!(close(t.regularization(), -25.0 - 3e-3 - 2e-3));
    }

    #[test]
    fn options_shape_the_reward() {
        let t = RewardTerms { velocity: 1.0, heading: 0.5, joint_acc: -2.0, action_rate: -0.5, torque: 0.0 };
        let paper = Approach::new(ApproachOptions::default());
        assert!(close(paper.shaped_reward(&t, false, false), t.total()));
        assert!(close(paper.shaped_reward(&t, true, true), t.total()), "the paper has no fall penalty or bonus");
        let o = ApproachOptions {
            reg_scale: 0.1,
            fall_penalty: -10.0,
            success_bonus: 100.0,
            dt_scale: true,
            ..Default::default()
        };
        let shaped = Approach::new(o);
        assert!(close(shaped.shaped_reward(&t, false, false), (1.5 - 0.25) * 0.02));
        assert!(close(shaped.shaped_reward(&t, true, false), (1.5 - 0.25 - 10.0) * 0.02));
        assert!(close(shaped.shaped_reward(&t, false, true), (1.5 - 0.25 + 100.0) * 0.02));
    }

    #[test]
    fn curriculum_widens_on_success_and_saves() {
        let o = ApproachOptions {
            curriculum: Some(RadiusCurriculum { start: 1.0, step: 0.5, threshold: 0.8, min_episodes: 10 }),
            ..Default::default()
        };
        let mut a = Approach::new(o);
        assert_eq!(a.current_radius, 1.0);
        assert!(!a.update_curriculum(10, 5), "50% < 80%");
        assert!(!a.update_curriculum(0, 0));
        assert!(!a.update_curriculum(5, 5), "too few episodes pooled yet");
        assert!(a.update_curriculum(5, 4), "9 of 10");
        assert_eq!(a.current_radius, 1.5);
        a.update_curriculum(3, 3);
        assert_eq!(a.pooled, (3, 3));
        let mut b = Approach::new(o);
        b.set_curriculum_state(&a.curriculum_state()).unwrap();
        assert_eq!(a, b);
        for _ in 0..20 {
            a.update_curriculum(10, 10);
        }
        assert_eq!(a.current_radius, 5.0);
        let mut b = Approach::new(o);
        b.set_curriculum_state(&a.curriculum_state()).unwrap();
        assert_eq!(a, b);
        assert!(b.set_curriculum_state(&[]).is_err());
        assert!(matches!(a.scene().placement, Placement::AroundBase { radius, .. } if radius == 5.0));
    }

    #[test]
    fn paper_scene() {
        let s = Approach::new(ApproachOptions::default()).scene();
        assert_eq!(s.placement, Placement::AroundBase { radius: 5.0, min: 0.0 });
        assert_eq!(s.episode.timeout, 20.0);
        assert!(!s.episode.terminate_on_fall);
        assert_eq!(s.objects, vec![ObjectKind::Cube]);
    }
}

#[cfg(test)]
mod arrival_tests {
    use super::*;

    #[test]
    fn the_ready_point_is_where_the_demonstration_starts() {
        let mut w = crate::physics::world::World::new(SceneConfig::default(), 0);
        w.restore(&crate::tasks::scripted::ground_scoop_starts()[0]);
        let (e, v) = arrival_error(&w, 0);
        let (ahead, left) = crate::tasks::scripted::object_from_scoop_tip(&w, 0);
        // The placement's tip is the default pose's on a level trunk; the
        // settled robot's sits 4 cm further ahead (measured 0.040, 0.004).
        assert!(e[0].hypot(e[1]) < 0.05, "{e:?}");
        assert!((ahead - 0.05).abs() < 0.005 && left.abs() < 0.005);
        assert!(v < 0.2 && pose_error(&w.current_info().state.q) < 0.1);
    }

    /// With an offset the rule's place moves: a cube at the ready point is
    /// out, one at the offset place is in.
    #[test]
    fn an_arrival_offset_moves_the_place_the_cube_must_lie() {
        let mut w = crate::physics::world::World::new(SceneConfig::default(), 0);
        let trunk = w.trunk_pose().translation;
        let r = ready_point();
        let q = w.current_info().state.q;
        let rule = Arrival { offset: [0.015, -0.036], ..Arrival::fixed(0.02, 1.0, 1.0) };
        let z = w.object_position(0)[2];
        w.set_object(0, [trunk.x + r[0], trunk.y + r[1], z], [0.0; 3]);
        assert!(Arrival::fixed(0.02, 1.0, 1.0).reached_in(0, &w, 0, &q) && !rule.reached_in(0, &w, 0, &q));
        w.set_object(0, [trunk.x + r[0] + 0.015, trunk.y + r[1] - 0.036, z], [0.0; 3]);
        assert!(rule.reached_in(0, &w, 0, &q));
    }

    #[test]
    fn arrival_limits_tighten_linearly_to_the_final_ones() {
        let a = Arrival {
            radius: 0.03,
            speed: 0.1,
            start_radius: 0.15,
            start_speed: 1.5,
            pose: f32::INFINITY,
            start_pose: f32::INFINITY,
            levels: 4,
            threshold: 0.7,
            min_episodes: 10,
            shaping: 0.0,
            offset: [0.0; 2],
        };
        assert_eq!(a.limits(0), (0.15, 1.5, f32::INFINITY));
        let (r, v, p) = a.limits(2);
        assert!((r - 0.09).abs() < 1e-6 && (v - 0.8).abs() < 1e-6 && p.is_infinite());
        assert_eq!(a.limits(4), (0.03, 0.1, f32::INFINITY));
        assert_eq!(a.limits(9), (0.03, 0.1, f32::INFINITY));
        assert!(a.reached(4, [0.02, 0.02], 0.05, 3.0));
        assert!(!a.reached(4, [0.03, 0.0], 0.05, 0.0), "on the radius is out");
        assert!(!a.reached(4, [0.0, 0.0], 0.1, 0.0), "at the speed limit is out");
        let posed = Arrival { pose: 0.1, start_pose: 0.5, ..a };
        assert!(posed.reached(0, [0.0; 2], 0.0, 0.3) && !posed.reached(4, [0.0; 2], 0.0, 0.3));
    }

    #[test]
    fn gait_penalty_charges_a_trunk_in_the_air() {
        let g = GaitPenalty { airborne: 2.0, max_height: Some(0.36), per_cm: 0.5, tilt: 0.0 };
        // Spawned 0.6 m up: no foot touches the ground yet.
        let high = crate::physics::world::World::new(SceneConfig { start_height: 0.6, ..SceneConfig::default() }, 1);
        let want = 2.0 + 0.5 * 100.0 * (0.6 - 0.36);
        assert!((g.of(&high) - want).abs() < 1e-3, "{} vs {want}", g.of(&high));
        let mut standing = crate::physics::world::World::new(SceneConfig::default(), 1);
        crate::tasks::scripted::settle(&mut standing, 25);
        assert_eq!(g.of(&standing), 0.0, "standing on four feet below the limit");
        assert_eq!(GaitPenalty::default().of(&high), 0.0, "off by default");
        let level = GaitPenalty { tilt: 10.0, ..GaitPenalty::default() };
        assert!(level.of(&standing) < 0.05, "a standing trunk is about level: {}", level.of(&standing));
    }

    #[test]
    fn tilt_term_is_sin_squared_of_the_tilt_whatever_the_heading() {
        use rapier3d::math::Rotation;
        let rolled = Rotation::from_rotation_z(1.2) * Rotation::from_rotation_x(30f32.to_radians());
        assert!((tilt_sin2(rolled) - 0.25).abs() < 1e-5, "{}", tilt_sin2(rolled));
        assert!(tilt_sin2(Rotation::from_rotation_z(2.0)).abs() < 1e-6, "yaw alone is no tilt");
        let pitched = Rotation::from_rotation_y(-45f32.to_radians());
        assert!((tilt_sin2(pitched) - 0.5).abs() < 1e-5);
    }
}
