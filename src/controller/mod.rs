//! The controller core: one deterministic, allocation-free tick from the
//! newest robot state, objects and teleop input to a joint command.
//!
//! The same [`Controller::tick`] runs in the real-time process
//! (`scoop-controller`), in replay of a flight recording, and in the
//! simulator's in-process evaluation, so all three agree bit for bit. It
//! reads no clock: time is the tick count.
//!
//! Safety, every tick: the state is checked (staleness, NaN/Inf, ranges,
//! e-stop); a fault damps the motors at once ([`state_machine`]). Every
//! target is clamped to the joint limits and to a maximum change per tick;
//! a non-finite network output is a fault, never a command.

pub mod realtime;
pub mod recorder;
pub mod side;
pub mod state_machine;
pub mod telemetry;

use crate::messages::{JointCmdMsg, ObjectsMsg, RobotStateMsg, TeleopMsg, status};
use crate::observation::build_observation;
use crate::policy::{Expert, HierarchicalPolicy, Selection};
use crate::robot::{
    DEFAULT_POSE, KD, KP, NUM_JOINTS, Q_MAX, Q_MIN, VELOCITY_LIMIT, action_to_targets, clamp_to_limits,
};
use state_machine::{Entered, Events, TRANSITION_TICKS};
pub use state_machine::{Mode, ModeRequest, RunMode, StateMachine};

/// Kinds of fault, as bit indices of [`JointCmdMsg::fault_flags`] and
/// indices of [`crate::messages::TelemetryMsg::faults`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
pub enum Fault {
    /// No new state for more than [`STALE_TICKS`] ticks.
    Stale = 0,
    /// A NaN or infinity in the state.
    NonFiniteState = 1,
    /// A state field outside its physical range.
    OutOfRangeState = 2,
    /// A network produced a NaN or infinity.
    NonFiniteOutput = 3,
    /// The robot reports its emergency stop.
    Estop = 4,
    /// The objects message was unusable (non-finite target).
    BadObjects = 5,
}

impl Fault {
    /// All kinds, in bit order.
    pub const ALL: [Fault; 6] = [
        Fault::Stale,
        Fault::NonFiniteState,
        Fault::OutOfRangeState,
        Fault::NonFiniteOutput,
        Fault::Estop,
        Fault::BadObjects,
    ];

    /// The bit of this fault.
    pub const fn bit(self) -> u32 {
        1 << self as u32
    }

    /// Name for logs.
    pub fn name(self) -> &'static str {
        match self {
            Fault::Stale => "stale state",
            Fault::NonFiniteState => "non-finite state",
            Fault::OutOfRangeState => "out-of-range state",
            Fault::NonFiniteOutput => "non-finite network output",
            Fault::Estop => "e-stop",
            Fault::BadObjects => "bad objects",
        }
    }
}

bitflags::bitflags! {
    /// The faults one tick found: the bits of [`JointCmdMsg::fault_flags`],
    /// bit `k` being [`Fault::ALL`]`[k]`.
    #[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
    pub struct Faults: u32 {
        /// [`Fault::Stale`].
        const STALE = Fault::Stale.bit();
        /// [`Fault::NonFiniteState`].
        const NON_FINITE_STATE = Fault::NonFiniteState.bit();
        /// [`Fault::OutOfRangeState`].
        const OUT_OF_RANGE_STATE = Fault::OutOfRangeState.bit();
        /// [`Fault::NonFiniteOutput`].
        const NON_FINITE_OUTPUT = Fault::NonFiniteOutput.bit();
        /// [`Fault::Estop`].
        const ESTOP = Fault::Estop.bit();
        /// [`Fault::BadObjects`].
        const BAD_OBJECTS = Fault::BadObjects.bit();
    }
}

impl From<Fault> for Faults {
    fn from(f: Fault) -> Self {
        Faults::from_bits_retain(f.bit())
    }
}

/// A state is stale when no new sample came for more than this many ticks.
pub const STALE_TICKS: u32 = 3;

/// Damping gain in Passive and Damping, N*m*s/rad (kp is 0).
pub const DAMPING_KD: f32 = 1.0;

/// Distance of the joystick target along the stick direction, m.
pub const TELEOP_TARGET_DISTANCE: f32 = 1.0;

/// Joystick mode: the scoop button collects the nearest object when it lies
/// within this distance of the base, m (approach brings it to the ready
/// point, then scoop_toss runs, as the hand-over selector does in auto
/// mode); with none that near the button runs scoop_toss where the robot
/// stands. A person steers near; the last centimetres the scoop needs are
/// the experts'.
pub const ASSIST_RADIUS: f32 = 1.0;

/// Height of a ground object's centre relative to the standing base, m
/// (used for targets the controller makes up: joystick, scoop button).
pub const GROUND_TARGET_Z: f32 = -0.28;

/// Joint positions for sitting down (legs folded).
pub const SIT_POSE: [f32; NUM_JOINTS] = [0.0, 1.2, -2.6, 0.0, 1.2, -2.6, 0.0, 1.2, -2.6, 0.0, 1.2, -2.6];

/// Largest target change per tick, rad: twice what the motor's velocity
/// limit allows in one tick. Catches jumps, never the policy's fastest motion.
pub fn max_step() -> [f32; NUM_JOINTS] {
    core::array::from_fn(|j| 2.0 * VELOCITY_LIMIT[j] * crate::robot::CONTROL_DT)
}

/// Ticks over which the policy's actions ramp up from 0 when the run
/// starts from standing (after the 2 s stand-up, or a hold), as measured;
/// off by default ([`ControllerConfig::start_ramp`]). Without it the walk
/// network's first steps from the still robot threw it over in 7 of 192
/// main-job episodes within 4 s of the start; with 10 ticks in 2 (through
/// the controller, int8, meta-policy, `sim/examples/handover_episodes.rs
/// --controller --meta --int8 --episodes 96 --seed 900|2000 [--start-ramp
/// 10]`). But loads did not follow: 582 / 580 against 616 / 570, falls 31 /
/// 35 against 30 / 41, and `collect` 3.33 per episode against 6.33 on its 3
/// episodes, 5.00 against 5.70 on `--episodes 10 --seed 100`.
pub const START_RAMP: u32 = 10;

/// Tunables of the controller core.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ControllerConfig {
    /// The run mode after standing up.
    pub mode: RunMode,
    /// Stand up by itself when a good state arrives, and again after a
    /// cleared fault.
    pub auto_start: bool,
    /// Who picks the expert in auto mode.
    pub selector: Selector,
    /// The policy's actions ramp up over this many ticks each time the run
    /// starts from standing ([`HierarchicalPolicy::set_start_ramp`]; off by
    /// default, [`START_RAMP`] has the measurement).
    pub start_ramp: Option<u32>,
}

impl ControllerConfig {
    /// The mode as a flight recording's header names it (`replay` checks
    /// it): the run mode, with `/handover` where the hand-over selector
    /// picks the experts in auto mode (the selector matters nowhere else,
    /// so recordings with the meta-policy keep the plain name).
    pub fn recording_mode_name(&self) -> String {
        match (self.mode, self.selector) {
            (RunMode::Auto, Selector::Handover) => format!("{:?}/handover", self.mode),
            _ => format!("{:?}", self.mode),
        }
    }
}

/// Who picks the expert in auto mode.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum Selector {
    /// The meta-policy network (the paper).
    #[default]
    Meta,
    /// The hand-over selector ([`crate::handover`]; an option).
    Handover,
}

impl Selector {
    /// Name on the command line and in recordings.
    pub fn name(self) -> &'static str {
        match self {
            Selector::Meta => "meta",
            Selector::Handover => "handover",
        }
    }
}

impl Default for ControllerConfig {
    fn default() -> Self {
        Self { mode: RunMode::Auto, auto_start: true, selector: Selector::Meta, start_ramp: None }
    }
}

/// A controller built from model files, with what was loaded.
pub type Loaded = (Controller, std::collections::BTreeMap<String, String>, Vec<String>);

/// Loads `meta`, `approach` and `scoop_toss` model files of one precision
/// from `dir` and builds a controller. Returns the content hashes by role
/// (for recordings) and one line per model saying what was loaded.
pub fn load(
    dir: &std::path::Path,
    precision: crate::policy::Precision,
    config: ControllerConfig,
) -> Result<Loaded, crate::model::ModelError> {
    use crate::model::{Model, ModelError, Role};
    let mut hashes = std::collections::BTreeMap::new();
    let mut lines = Vec::new();
    let mut loaded = Vec::new();
    for role in [Role::Meta, Role::Approach, Role::ScoopToss] {
        let path = dir.join(precision.file_name(role));
        let m = Model::load(&path).map_err(|e| match e {
            ModelError::Io { path, source } => ModelError::Io {
                source: std::io::Error::new(
                    source.kind(),
                    format!("{source} (train and export the models first: see models/README.md)"),
                ),
                path,
            },
            other => ModelError::Incompatible(format!("{}: {other}", path.display())),
        })?;
        let hash = m.content_hash()?;
        lines.push(format!("loaded {} ({hash}) as {}: {}", path.display(), precision.name(), m.meta.provenance));
        hashes.insert(role.name().to_string(), hash);
        loaded.push(m);
    }
    let mut policy = HierarchicalPolicy::with_precision(&loaded[0], &loaded[1], &loaded[2], precision)?;
    // The optional walk network beside approach (hand-over selector and meta-policy).
    let walk = dir.join(precision.walk_file_name());
    let found = precision.load_walk(dir).map_err(|e| ModelError::Incompatible(format!("{}: {e}", walk.display())))?;
    if let Some(m) = found {
        let hash = m.content_hash()?;
        lines.push(format!(
            "loaded {} ({hash}) as {}: walks while the target is over {} m from the ready point (hand-over selector, meta-policy): {}",
            walk.display(),
            precision.name(),
            crate::handover::WALK_DISTANCE,
            m.meta.provenance
        ));
        hashes.insert("approach_walk".to_string(), hash);
        policy.set_walk_with_hold(Some(crate::policy::PolicyNetwork::with_precision(&m, Role::Approach, precision)?));
        lines.push(format!("hand-over selector, after a hand-back: {:?}", crate::policy::HandbackSettle::MEASURED));
    }
    // Which kernels really run: a CPU without VNNI or AVX512-BF16 falls back
    // to the portable loops, and that should be visible at start-up.
    for role in [Role::Meta, Role::Approach, Role::ScoopToss] {
        let (p, isa) = policy.network(role).describe();
        lines.push(format!("{}: {p} kernels, {isa}", role.name()));
    }
    Ok((Controller::new(policy, config), hashes, lines))
}

/// Counters the controller keeps (no allocation; read by telemetry).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Counters {
    /// Ticks run.
    pub ticks: u64,
    /// Faults by kind.
    pub faults: [u64; 6],
    /// Changes of the running expert.
    pub expert_switches: u64,
}

/// The controller core.
#[derive(Clone, Debug)]
pub struct Controller {
    policy: HierarchicalPolicy,
    sm: StateMachine,
    /// Action fed back as the observation's previous action.
    prev_action: [f32; NUM_JOINTS],
    /// Last targets sent (for the rate limit and the stand-up / sit-down start).
    last_target: [f32; NUM_JOINTS],
    /// Pose captured when a transition started.
    transition_from: [f32; NUM_JOINTS],
    last_state_sequence: Option<u64>,
    ticks_without_state: u32,
    last_teleop_sequence: u64,
    last_expert: Option<Expert>,
    cmd_sequence: u64,
    counters: Counters,
    max_step: [f32; NUM_JOINTS],
    selector: Selector,
    /// The scoop button was held last tick (joystick mode).
    button_held: bool,
}

/// One tick's input: the newest samples available.
#[derive(Clone, Copy, Debug)]
pub struct TickInput<'a> {
    /// The newest robot state (may be the same sample as last tick).
    pub state: &'a RobotStateMsg,
    /// The newest objects.
    pub objects: &'a ObjectsMsg,
    /// The newest teleop sample.
    pub teleop: &'a TeleopMsg,
}

impl Controller {
    /// A controller around a loaded policy.
    pub fn new(mut policy: HierarchicalPolicy, config: ControllerConfig) -> Self {
        policy.set_start_ramp(config.start_ramp);
        Self {
            policy,
            sm: StateMachine::new(config.mode, config.auto_start),
            prev_action: [0.0; NUM_JOINTS],
            last_target: DEFAULT_POSE,
            transition_from: DEFAULT_POSE,
            last_state_sequence: None,
            ticks_without_state: u32::MAX / 2,
            last_teleop_sequence: 0,
            last_expert: None,
            cmd_sequence: 0,
            counters: Counters::default(),
            max_step: max_step(),
            selector: config.selector,
            button_held: false,
        }
    }

    /// Current mode.
    pub fn mode(&self) -> Mode {
        self.sm.mode
    }

    /// Counters so far.
    pub fn counters(&self) -> &Counters {
        &self.counters
    }

    /// The expert that ran last tick, if any.
    pub fn expert(&self) -> Option<Expert> {
        self.last_expert
    }

    /// One control tick. Never panics, never allocates; the command's
    /// targets are always within the joint limits.
    pub fn tick(&mut self, input: &TickInput<'_>) -> JointCmdMsg {
        self.counters.ticks += 1;
        let state = input.state;

        // Staleness: count ticks since the sequence last advanced.
        let new_state = self.last_state_sequence != Some(state.sequence);
        if new_state && state.status & status::EPISODE_START != 0 {
            // A simulated robot put back standing: what the last episode left
            // (a fall's targets under the rate limit, its last action) must
            // not drive the new one.
            self.sm.mode = Mode::Passive;
            self.prev_action = [0.0; NUM_JOINTS];
            self.last_target = measured_pose(state, &DEFAULT_POSE);
            self.last_expert = None;
        }
        if new_state {
            self.last_state_sequence = Some(state.sequence);
            self.ticks_without_state = 0;
        } else {
            self.ticks_without_state = self.ticks_without_state.saturating_add(1);
        }
        let mut fault = check_state(state);
        if self.ticks_without_state > STALE_TICKS {
            fault |= Faults::STALE;
        }

        let request = if input.teleop.sequence != self.last_teleop_sequence {
            self.last_teleop_sequence = input.teleop.sequence;
            ModeRequest::from_code(input.teleop.mode_request)
        } else {
            None
        };

        // A policy tick is computed before the state machine steps, so a
        // non-finite output faults this very tick.
        let mut expert = None;
        let mut policy_targets = None;
        if fault.is_empty()
            && let Mode::Run(run) = self.sm.mode
        {
            match self.run_policy(run, state, input) {
                Ok(Some((e, t))) => {
                    expert = Some(e);
                    policy_targets = Some(t);
                }
                Ok(None) => {}
                Err(f) => fault |= f,
            }
        }

        for f in Fault::ALL {
            if fault.contains(f.into()) {
                self.counters.faults[f as usize] += 1;
            }
        }
        let entered = self.sm.step(Events { fault, request });
        match entered {
            Entered::StandUp => self.transition_from = measured_pose(state, &self.last_target),
            Entered::SitDown => self.transition_from = self.last_target,
            Entered::Nothing => {}
        }
        if !matches!(self.sm.mode, Mode::Run(_)) {
            expert = None;
            policy_targets = None;
        }
        if expert.is_none() {
            // Holding the default pose is action 0: the next policy tick must
            // not see a stale previous action; the hand-over starts over.
            self.prev_action = [0.0; NUM_JOINTS];
            self.policy.restart();
        }
        if expert.is_some() && self.last_expert.is_some() && expert != self.last_expert {
            self.counters.expert_switches += 1;
        }
        self.last_expert = expert;

        let (mut q_target, kp, kd) = match self.sm.mode {
            Mode::Passive | Mode::Damping { .. } => (measured_pose(state, &self.last_target), 0.0, DAMPING_KD),
            Mode::StandUp { tick } => (interpolate(&self.transition_from, &DEFAULT_POSE, tick), KP, KD),
            Mode::SitDown { tick } => (interpolate(&self.transition_from, &SIT_POSE, tick), KP, KD),
            Mode::Run(_) => (policy_targets.unwrap_or(DEFAULT_POSE), KP, KD),
        };
        // Rate limit while the motors hold a position (kp > 0); in damping
        // the target only follows the measured pose.
        for (j, q) in q_target.iter_mut().enumerate() {
            if kp > 0.0 {
                let d = (*q - self.last_target[j]).clamp(-self.max_step[j], self.max_step[j]);
                *q = self.last_target[j] + d;
            }
            *q = clamp_to_limits(j, *q);
        }
        self.last_target = q_target;
        self.cmd_sequence += 1;
        JointCmdMsg {
            sequence: self.cmd_sequence,
            state_sequence: state.sequence,
            q_target,
            kp: [kp; NUM_JOINTS],
            kd: [kd; NUM_JOINTS],
            expert: expert.map_or(255, |e| e as u8),
            mode: self.sm.mode.code(),
            _pad: [0; 6],
            fault_flags: fault.bits(),
            _pad2: 0,
        }
    }

    /// Runs the hierarchy for a run mode. `Ok(None)`: hold the default pose
    /// (no target, or stick centred).
    #[allow(clippy::type_complexity)]
    fn run_policy(
        &mut self,
        run: RunMode,
        state: &RobotStateMsg,
        input: &TickInput<'_>,
    ) -> Result<Option<(Expert, [f32; NUM_JOINTS])>, Faults> {
        let nearest = input.objects.nearest_uncollected();
        let (selection, target) = match run {
            RunMode::Hold => return Ok(None),
            RunMode::Auto => match nearest {
                Some(t) => (
                    match self.selector {
                        Selector::Meta => Selection::Meta,
                        Selector::Handover => Selection::Handover,
                    },
                    t,
                ),
                None => return Ok(None),
            },
            RunMode::Forced(e) => match nearest {
                Some(t) => (Selection::Forced(e), t),
                None => return Ok(None),
            },
            RunMode::Teleop => {
                let t = input.teleop;
                let pressed = t.scoop_button != 0 && !self.button_held;
                self.button_held = t.scoop_button != 0;
                if t.scoop_button != 0 {
                    match nearest.filter(|p| p[0].hypot(p[1]) < ASSIST_RADIUS) {
                        Some(p) => {
                            if pressed {
                                self.policy.reset_handover();
                            }
                            (Selection::Handover, p)
                        }
                        None => {
                            (Selection::Forced(Expert::ScoopToss), nearest.unwrap_or([0.45, -0.13, GROUND_TARGET_Z]))
                        }
                    }
                } else {
                    let [x, y] = t.stick;
                    let norm = (x * x + y * y).sqrt();
                    if !norm.is_finite() || norm < 0.1 {
                        return Ok(None);
                    }
                    let d = TELEOP_TARGET_DISTANCE / norm;
                    (Selection::Forced(Expert::Approach), [x * d, y * d, GROUND_TARGET_Z])
                }
            }
        };
        if target.iter().any(|v| !v.is_finite()) {
            return Err(Faults::BAD_OBJECTS);
        }
        let obs = build_observation(&state.robot_state(), &self.prev_action, &target);
        let out = self.policy.step(&obs, selection);
        if !out.is_finite() {
            return Err(Faults::NON_FINITE_OUTPUT);
        }
        let mut targets = [0.0; NUM_JOINTS];
        action_to_targets(&out.action, &mut targets).map_err(|_| Faults::NON_FINITE_OUTPUT)?;
        self.prev_action = out.action;
        Ok(Some((out.expert, targets)))
    }
}

/// The measured joint positions if they are usable, else the last target.
fn measured_pose(state: &RobotStateMsg, fallback: &[f32; NUM_JOINTS]) -> [f32; NUM_JOINTS] {
    if state.q.iter().all(|q| q.is_finite()) { state.q } else { *fallback }
}

/// Smoothstep interpolation from `a` to `b` at `tick` of [`TRANSITION_TICKS`].
fn interpolate(a: &[f32; NUM_JOINTS], b: &[f32; NUM_JOINTS], tick: u32) -> [f32; NUM_JOINTS] {
    let s = ((tick + 1) as f32 / TRANSITION_TICKS as f32).clamp(0.0, 1.0);
    let s = s * s * (3.0 - 2.0 * s);
    core::array::from_fn(|j| a[j] + (b[j] - a[j]) * s)
}

/// Margin beyond the joint limits a measured position may read, rad; past
/// it the state is out of range ([`Fault::OutOfRangeState`]).
pub const Q_MARGIN: f32 = 0.3;

/// Fault bits of a robot state's content (not its age).
pub fn check_state(s: &RobotStateMsg) -> Faults {
    let finite = s.orientation.iter().chain(&s.gyro).chain(&s.accel).chain(&s.q).chain(&s.dq).all(|v| v.is_finite());
    if !finite {
        return Faults::NON_FINITE_STATE;
    }
    let mut f = Faults::empty();
    let norm2: f32 = s.orientation.iter().map(|v| v * v).sum();
    let q_ok = (0..NUM_JOINTS).all(|j| s.q[j] >= Q_MIN[j] - Q_MARGIN && s.q[j] <= Q_MAX[j] + Q_MARGIN);
    let dq_ok = (0..NUM_JOINTS).all(|j| s.dq[j].abs() <= 3.0 * VELOCITY_LIMIT[j]);
    let imu_ok = s.gyro.iter().all(|w| w.abs() <= 60.0) && s.accel.iter().all(|a| a.abs() <= 300.0);
    if !(0.81..=1.21).contains(&norm2) || !q_ok || !dq_ok || !imu_ok {
        f |= Faults::OUT_OF_RANGE_STATE;
    }
    if s.status & status::ESTOP != 0 {
        f |= Faults::ESTOP;
    }
    if s.status & status::STALE_LINK != 0 {
        f |= Faults::STALE;
    }
    f
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_fault_set_has_one_bit_per_fault_in_order() {
        for (k, f) in Fault::ALL.iter().enumerate() {
            assert_eq!(Faults::from(*f).bits(), 1 << k, "{}", f.name());
        }
        assert_eq!(Faults::all().bits().count_ones() as usize, Fault::ALL.len());
        let mut s = RobotStateMsg { orientation: [1.0, 0.0, 0.0, 0.0], q: DEFAULT_POSE, ..RobotStateMsg::ZERO };
        assert_eq!(check_state(&s), Faults::empty());
        s.status = status::ESTOP | status::STALE_LINK;
        assert_eq!(check_state(&s), Faults::ESTOP | Faults::STALE);
        s.q[0] = f32::NAN;
        assert_eq!(check_state(&s), Faults::NON_FINITE_STATE);
    }

    #[test]
    fn recordings_name_the_selector_only_in_auto_mode() {
        let handover = ControllerConfig { selector: Selector::Handover, ..ControllerConfig::default() };
        assert_eq!(ControllerConfig::default().recording_mode_name(), "Auto");
        assert_eq!(handover.recording_mode_name(), "Auto/handover");
        assert_eq!(ControllerConfig { mode: RunMode::Hold, ..handover }.recording_mode_name(), "Hold");
    }
}
