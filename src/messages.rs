//! The messages between the robot side (simulator or hardware bridge) and
//! the controller, as iceoryx2 publish-subscribe payloads.
//!
//! Every payload is `#[repr(C)]`, fixed size, plain old data: little-endian
//! `u64`/`u32`/`f32` fields in declaration order with no implicit padding
//! (explicit `_pad` fields keep 8-byte alignment). A Python or C++ client
//! (iceoryx2 has bindings for both) declares the same struct (`ctypes` /
//! a plain `struct`) and opens the same service with the same type name.
//!
//! Services are named `{prefix}/robot/state` and so on (see [`ServiceNames`]),
//! the prefix configurable so two robots or two test runs on one machine
//! never meet. Each payload's iceoryx2 type name carries [`LAYOUT_VERSION`]
//! (e.g. `scoop_toss::RobotStateMsg/v1`): iceoryx2 compares type name, size
//! and alignment when a port opens a service, so a peer built with another
//! layout is refused at open with an error naming both, never reading
//! garbage. Bump the version with any field change.
//!
//! Joint arrays are in [`crate::robot::JOINT_NAMES`] order.

use iceoryx2::prelude::ZeroCopySend;

use crate::observation::RobotState;
use crate::robot::NUM_JOINTS;

/// Version of every payload layout below; part of each type name.
pub const LAYOUT_VERSION: u32 = 1;

/// Maximum number of objects in one [`ObjectsMsg`].
pub const MAX_OBJECTS: usize = 16;

/// `robot/state`: proprioception, published by the robot side every
/// control tick (lockstep) or as fast as the robot produces it (free-run).
///
/// Layout (208 bytes): `sequence u64 @0, timestamp_ns u64 @8, orientation
/// [f32;4] @16 (w,x,y,z base->world), gyro [f32;3] @32 (rad/s, base frame),
/// accel [f32;3] @44 (specific force, m/s^2, base frame), q [f32;12] @56,
/// dq [f32;12] @104, tau_est [f32;12] @152, status u32 @200, _pad u32 @204`.
#[derive(Clone, Copy, Debug, PartialEq, ZeroCopySend, bytemuck::Pod, bytemuck::Zeroable)]
#[type_name("scoop_toss::RobotStateMsg/v1")]
#[repr(C)]
pub struct RobotStateMsg {
    /// Increases by one per published sample.
    pub sequence: u64,
    /// Sender's monotonic clock, ns.
    pub timestamp_ns: u64,
    /// Base orientation quaternion `[w, x, y, z]`, base to world.
    pub orientation: [f32; 4],
    /// Base angular velocity, base frame, rad/s.
    pub gyro: [f32; 3],
    /// Accelerometer specific force, base frame, m/s^2.
    pub accel: [f32; 3],
    /// Joint positions, rad.
    pub q: [f32; NUM_JOINTS],
    /// Joint velocities, rad/s.
    pub dq: [f32; NUM_JOINTS],
    /// Estimated joint torques, N*m.
    pub tau_est: [f32; NUM_JOINTS],
    /// [`status`] bit flags.
    pub status: u32,
    /// Zero.
    pub _pad: u32,
}

/// Bits of [`RobotStateMsg::status`].
pub mod status {
    /// The motors accept commands.
    pub const MOTORS_ENABLED: u32 = 1 << 0;
    /// A hardware emergency stop is engaged.
    pub const ESTOP: u32 = 1 << 1;
    /// The sender is the simulator.
    pub const SIMULATED: u32 = 1 << 2;
    /// Simulator only: the first state of a new episode (the robot was put
    /// back, standing, somewhere else). The controller starts over as if
    /// just launched: passive, then stand-up from the measured pose when it
    /// starts by itself, no memory of the last action or target.
    pub const EPISODE_START: u32 = 1 << 3;
    /// Never sent by a peer: the controller's lockstep loop sets it on its
    /// copy of the last state once the link has been silent for
    /// [`crate::controller::STALE_TICKS`] periods, so the tick (and a
    /// recording of it) sees the staleness without a clock.
    pub const STALE_LINK: u32 = 1 << 31;
}

impl RobotStateMsg {
    /// All zeros (an invalid state: zero quaternion).
    pub const ZERO: Self = Self {
        sequence: 0,
        timestamp_ns: 0,
        orientation: [0.0; 4],
        gyro: [0.0; 3],
        accel: [0.0; 3],
        q: [0.0; NUM_JOINTS],
        dq: [0.0; NUM_JOINTS],
        tau_est: [0.0; NUM_JOINTS],
        status: 0,
        _pad: 0,
    };

    /// The proprioceptive part the observation is built from.
    pub fn robot_state(&self) -> RobotState {
        RobotState { orientation: self.orientation, gyro: self.gyro, accel: self.accel, q: self.q, dq: self.dq }
    }

    /// A message carrying `state`.
    pub fn from_state(sequence: u64, timestamp_ns: u64, state: &RobotState, status: u32) -> Self {
        Self {
            sequence,
            timestamp_ns,
            orientation: state.orientation,
            gyro: state.gyro,
            accel: state.accel,
            q: state.q,
            dq: state.dq,
            tau_est: [0.0; NUM_JOINTS],
            status,
            _pad: 0,
        }
    }
}

/// One perceived object.
///
/// Layout (16 bytes): `position [f32;3] @0 (m, base frame), collected u32 @12`.
#[derive(Clone, Copy, Debug, PartialEq, ZeroCopySend, bytemuck::Pod, bytemuck::Zeroable)]
#[type_name("scoop_toss::ObjectEntry/v1")]
#[repr(C)]
pub struct ObjectEntry {
    /// Object centre relative to the base, base frame, m.
    pub position: [f32; 3],
    /// Nonzero once the object is in the tray (or otherwise done).
    pub collected: u32,
}

/// `robot/objects`: what perception sees.
///
/// Layout (280 bytes): `sequence u64 @0, timestamp_ns u64 @8, count u32 @16,
/// _pad u32 @20, objects [ObjectEntry; 16] @24`; entries past `count` are
/// ignored.
#[derive(Clone, Copy, Debug, PartialEq, ZeroCopySend, bytemuck::Pod, bytemuck::Zeroable)]
#[type_name("scoop_toss::ObjectsMsg/v1")]
#[repr(C)]
pub struct ObjectsMsg {
    /// Increases by one per published sample.
    pub sequence: u64,
    /// Sender's monotonic clock, ns.
    pub timestamp_ns: u64,
    /// Valid entries in `objects`.
    pub count: u32,
    /// Zero.
    pub _pad: u32,
    /// The objects.
    pub objects: [ObjectEntry; MAX_OBJECTS],
}

impl ObjectsMsg {
    /// No objects.
    pub const EMPTY: Self = Self {
        sequence: 0,
        timestamp_ns: 0,
        count: 0,
        _pad: 0,
        objects: [ObjectEntry { position: [0.0; 3], collected: 0 }; MAX_OBJECTS],
    };

    /// The valid entries.
    pub fn entries(&self) -> &[ObjectEntry] {
        &self.objects[..(self.count as usize).min(MAX_OBJECTS)]
    }

    /// The nearest uncollected object with a finite position (the paper's
    /// target rule), by distance in the horizontal plane.
    pub fn nearest_uncollected(&self) -> Option<[f32; 3]> {
        self.entries()
            .iter()
            .filter(|o| o.collected == 0 && o.position.iter().all(|v| v.is_finite()))
            .map(|o| (o.position[0] * o.position[0] + o.position[1] * o.position[1], o.position))
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .map(|(_, p)| p)
    }
}

/// `robot/joint_cmd`: what the controller asks of the motors.
///
/// Layout (176 bytes): `sequence u64 @0, state_sequence u64 @8, q_target
/// [f32;12] @16, kp [f32;12] @64, kd [f32;12] @112, expert u8 @160 (0
/// approach, 1 scoop_toss, 255 none), mode u8 @161 ([`crate::controller::Mode`]
/// code), _pad [u8;6] @162, fault_flags u32 @168, _pad2 u32 @172`.
#[derive(Clone, Copy, Debug, PartialEq, ZeroCopySend, bytemuck::Pod, bytemuck::Zeroable)]
#[type_name("scoop_toss::JointCmdMsg/v1")]
#[repr(C)]
pub struct JointCmdMsg {
    /// Increases by one per command.
    pub sequence: u64,
    /// The `RobotStateMsg::sequence` this command answers.
    pub state_sequence: u64,
    /// Joint position targets, rad (always within the joint limits).
    pub q_target: [f32; NUM_JOINTS],
    /// PD stiffness per joint, N*m/rad.
    pub kp: [f32; NUM_JOINTS],
    /// PD damping per joint, N*m*s/rad.
    pub kd: [f32; NUM_JOINTS],
    /// Expert that produced the action (255: none, e.g. stand-up).
    pub expert: u8,
    /// Controller mode code.
    pub mode: u8,
    /// Zero.
    pub _pad: [u8; 6],
    /// Faults seen this tick (bits of [`crate::controller::Fault`]).
    pub fault_flags: u32,
    /// Zero.
    pub _pad2: u32,
}

impl JointCmdMsg {
    /// All zeros (zero gains: motors limp).
    pub const ZERO: Self = Self {
        sequence: 0,
        state_sequence: 0,
        q_target: [0.0; NUM_JOINTS],
        kp: [0.0; NUM_JOINTS],
        kd: [0.0; NUM_JOINTS],
        expert: 255,
        mode: 0,
        _pad: [0; 6],
        fault_flags: 0,
        _pad2: 0,
    };
}

/// `robot/teleop`: the joystick (the paper's interactive mode) and mode
/// requests.
///
/// Layout (32 bytes): `sequence u64 @0, mode_request u32 @8 ([`crate::controller::ModeRequest`]
/// code), scoop_button u32 @12, stick [f32;2] @16 (x forward, y left, each
/// in -1..1, base frame), _pad [u32;2] @24`.
#[derive(Clone, Copy, Debug, PartialEq, ZeroCopySend, bytemuck::Pod, bytemuck::Zeroable)]
#[type_name("scoop_toss::TeleopMsg/v1")]
#[repr(C)]
pub struct TeleopMsg {
    /// Increases by one per sample.
    pub sequence: u64,
    /// Requested mode, 0 for no change.
    pub mode_request: u32,
    /// Nonzero while the scoop button is held: run scoop_toss.
    pub scoop_button: u32,
    /// Stick direction, base frame (x forward, y left).
    pub stick: [f32; 2],
    /// Zero.
    pub _pad: [u32; 2],
}

impl TeleopMsg {
    /// No request, stick centred.
    pub const IDLE: Self = Self { sequence: 0, mode_request: 0, scoop_button: 0, stick: [0.0; 2], _pad: [0; 2] };
}

/// `robot/telemetry`: published at a low rate by the controller.
///
/// Layout (112 bytes): `sequence u64 @0, ticks u64 @8, latency_p50_ns u64
/// @16, latency_p99_ns u64 @24, latency_max_ns u64 @32, deadline_misses u64
/// @40, expert_switches u64 @48, faults [u64; 6] @56 (by [`crate::controller::Fault`]
/// bit index), mode u8 @104, expert u8 @105, io_status u8 @106, _pad u8
/// @107, records_dropped u32 @108`.
#[derive(Clone, Copy, Debug, PartialEq, ZeroCopySend, bytemuck::Pod, bytemuck::Zeroable)]
#[type_name("scoop_toss::TelemetryMsg/v1")]
#[repr(C)]
pub struct TelemetryMsg {
    /// Increases by one per sample.
    pub sequence: u64,
    /// Control ticks run so far.
    pub ticks: u64,
    /// Tick latency (state received -> command published), median, ns.
    pub latency_p50_ns: u64,
    /// 99th percentile, ns.
    pub latency_p99_ns: u64,
    /// Maximum, ns.
    pub latency_max_ns: u64,
    /// Free-run ticks that missed their deadline.
    pub deadline_misses: u64,
    /// Times the active expert changed.
    pub expert_switches: u64,
    /// Fault counts by kind.
    pub faults: [u64; 6],
    /// Current mode code.
    pub mode: u8,
    /// Current expert (255: none).
    pub expert: u8,
    /// The loop's own I/O, bits of [`crate::controller::side::io_status`]
    /// (recording failed, records or status lines dropped, an auxiliary
    /// input or telemetry failed). None of them stops the loop.
    pub io_status: u8,
    /// Zero.
    pub _pad: u8,
    /// Flight-recording records dropped so far (saturates).
    pub records_dropped: u32,
}

impl TelemetryMsg {
    /// All zero, no expert.
    pub const ZERO: Self = Self {
        sequence: 0,
        ticks: 0,
        latency_p50_ns: 0,
        latency_p99_ns: 0,
        latency_max_ns: 0,
        deadline_misses: 0,
        expert_switches: 0,
        faults: [0; 6],
        mode: 0,
        expert: 255,
        io_status: 0,
        _pad: 0,
        records_dropped: 0,
    };
}

/// The iceoryx2 service names under one prefix.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ServiceNames {
    /// `{prefix}/robot/state`
    pub state: String,
    /// `{prefix}/robot/objects`
    pub objects: String,
    /// `{prefix}/robot/joint_cmd`
    pub joint_cmd: String,
    /// `{prefix}/robot/teleop`
    pub teleop: String,
    /// `{prefix}/robot/telemetry`
    pub telemetry: String,
    /// `{prefix}/robot/state_ready`: event service the robot side notifies
    /// after publishing a state (the controller's event-wake mode).
    pub state_event: String,
    /// `{prefix}/robot/cmd_ready`: event the controller notifies after
    /// publishing a command (lets a lockstep simulator sleep instead of spin).
    pub cmd_event: String,
}

impl ServiceNames {
    /// The names under `prefix` (e.g. `scoop` or `scoop/test-1234`).
    pub fn new(prefix: &str) -> Self {
        let p = prefix.trim_end_matches('/');
        Self {
            state: format!("{p}/robot/state"),
            objects: format!("{p}/robot/objects"),
            joint_cmd: format!("{p}/robot/joint_cmd"),
            teleop: format!("{p}/robot/teleop"),
            telemetry: format!("{p}/robot/telemetry"),
            state_event: format!("{p}/robot/state_ready"),
            cmd_event: format!("{p}/robot/cmd_ready"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::mem::{align_of, offset_of, size_of};

    #[test]
    fn layouts_are_as_documented() {
        assert_eq!(size_of::<RobotStateMsg>(), 208);
        assert_eq!(offset_of!(RobotStateMsg, q), 56);
        assert_eq!(offset_of!(RobotStateMsg, tau_est), 152);
        assert_eq!(offset_of!(RobotStateMsg, status), 200);
        assert_eq!(size_of::<ObjectEntry>(), 16);
        assert_eq!(size_of::<ObjectsMsg>(), 280);
        assert_eq!(offset_of!(ObjectsMsg, objects), 24);
        assert_eq!(size_of::<JointCmdMsg>(), 176);
        assert_eq!(offset_of!(JointCmdMsg, expert), 160);
        assert_eq!(offset_of!(JointCmdMsg, fault_flags), 168);
        assert_eq!(size_of::<TeleopMsg>(), 32);
        assert_eq!(offset_of!(TeleopMsg, stick), 16);
        assert_eq!(size_of::<TelemetryMsg>(), 112);
        assert_eq!(offset_of!(TelemetryMsg, mode), 104);
        assert_eq!(offset_of!(TelemetryMsg, io_status), 106);
        assert_eq!(offset_of!(TelemetryMsg, records_dropped), 108);
        assert_eq!(align_of::<RobotStateMsg>(), 8);
    }

    #[test]
    fn nearest_uncollected_object_is_the_target() {
        let mut m = ObjectsMsg::EMPTY;
        m.count = 3;
        m.objects[0] = ObjectEntry { position: [0.5, 0.0, -0.3], collected: 1 };
        m.objects[1] = ObjectEntry { position: [2.0, 1.0, -0.3], collected: 0 };
        m.objects[2] = ObjectEntry { position: [-1.0, 0.5, -0.3], collected: 0 };
        m.objects[3] = ObjectEntry { position: [0.1, 0.0, -0.3], collected: 0 }; // past count
        assert_eq!(m.nearest_uncollected(), Some([-1.0, 0.5, -0.3]));
        m.objects[2].position[0] = f32::NAN;
        assert_eq!(m.nearest_uncollected(), Some([2.0, 1.0, -0.3]));
        m.count = 1;
        assert_eq!(m.nearest_uncollected(), None);
        m.count = u32::MAX; // a corrupt count reads at most MAX_OBJECTS entries
        assert_eq!(m.entries().len(), MAX_OBJECTS);
    }

    #[test]
    fn service_names_carry_the_prefix() {
        let n = ServiceNames::new("scoop/test-7/");
        assert_eq!(n.state, "scoop/test-7/robot/state");
        assert_eq!(n.joint_cmd, "scoop/test-7/robot/joint_cmd");
    }
}
