"""scoop-toss message layouts and contract numbers for Python peers.

Generated from the Rust types (src/messages.rs, src/robot.rs, src/ipc.rs,
src/controller) by tests/peer_bindings.rs: do not edit;
`SCOOP_BLESS=1 cargo test --test peer_bindings` rewrites it. The field
meanings are in the README, "Pairing a robot side". Little-endian; the
structures carry their padding as fields, so ctypes' natural alignment
gives the Rust layout (asserted below at import).
"""

import ctypes

LAYOUT_VERSION = 1
NUM_JOINTS = 12
MAX_OBJECTS = 16
CONTROL_DT = 0.02
"""The control period, s."""
STALE_TICKS = 3
"""A link silent this many periods is damped."""
FAULT_CLEAR_TICKS = 5
"""Good ticks after a fault before the stand-up."""

JOINT_NAMES = ("FL_hip", "FL_thigh", "FL_calf", "FR_hip", "FR_thigh", "FR_calf", "RL_hip", "RL_thigh", "RL_calf", "RR_hip", "RR_thigh", "RR_calf",)
DEFAULT_POSE = (0.1, 0.8, -1.5, -0.1, 0.8, -1.5, 0.1, 1.0, -1.5, -0.1, 1.0, -1.5,)
"""rad, in JOINT_NAMES order."""
Q_MIN = (-0.863, -0.686, -2.818, -0.863, -0.686, -2.818, -0.863, -0.686, -2.818, -0.863, -0.686, -2.818,)
Q_MAX = (0.863, 4.501, -0.888, 0.863, 4.501, -0.888, 0.863, 4.501, -0.888, 0.863, 4.501, -0.888,)
TORQUE_LIMIT = (23.7, 23.7, 35.55, 23.7, 23.7, 35.55, 23.7, 23.7, 35.55, 23.7, 23.7, 35.55,)
"""N m, in JOINT_NAMES order."""
KP = 20.0
KD = 0.5
"""The PD gains of the joint targets."""
ACTION_SCALE = 0.25
"""A policy's joint target: DEFAULT_POSE + ACTION_SCALE * action, clamped into Q_MIN..Q_MAX."""

SERVICES = {
    "state": "robot/state",
    "objects": "robot/objects",
    "teleop": "robot/teleop",
    "joint_cmd": "robot/joint_cmd",
    "telemetry": "robot/telemetry",
    "state_ready": "robot/state_ready",
    "cmd_ready": "robot/cmd_ready",
}
"""Service names under the prefix (`{prefix}/robot/state`, ...)."""

HISTORY_SIZE = 1
SUBSCRIBER_BUFFER = 4
SAFE_OVERFLOW = True
MAX_PUBLISHERS = 4
MAX_SUBSCRIBERS = 8
MAX_NODES = 16
EVENT_ID_MAX = 1
MAX_NOTIFIERS = 4
MAX_LISTENERS = 4

MODES = {
    0: "passive",
    1: "stand-up",
    2: "hold",
    3: "auto",
    4: "teleop",
    5: "forced-approach",
    6: "forced-scoop_toss",
    7: "sit-down",
    8: "damping",
}
"""`mode` codes of robot/joint_cmd and telemetry."""

MODE_REQUESTS = {
    "passive": 1,
    "hold": 2,
    "auto": 3,
    "teleop": 4,
    "forced-approach": 5,
    "forced-scoop_toss": 6,
    "sit-down": 7,
}
"""robot/teleop `mode_request` codes (0: no request)."""

FAULTS = {
    0: "stale state",
    1: "non-finite state",
    2: "out-of-range state",
    3: "non-finite network output",
    4: "e-stop",
    5: "bad objects",
}
"""`fault_flags` bit -> fault (telemetry's `faults` counts by the same index)."""

STATUS_MOTORS_ENABLED = 1
STATUS_ESTOP = 2
STATUS_SIMULATED = 4
STATUS_EPISODE_START = 8

IO_RECORDING_FAILED = 1
IO_RECORDS_DROPPED = 2
IO_LINES_DROPPED = 4
IO_INPUT_FAILED = 8
IO_TELEMETRY_FAILED = 16


class RobotStateMsg(ctypes.Structure):
    """`scoop_toss::RobotStateMsg/v1` (208 bytes)."""

    _fields_ = [
        ("sequence", ctypes.c_uint64),
        ("timestamp_ns", ctypes.c_uint64),
        ("orientation", ctypes.c_float * 4),
        ("gyro", ctypes.c_float * 3),
        ("accel", ctypes.c_float * 3),
        ("q", ctypes.c_float * 12),
        ("dq", ctypes.c_float * 12),
        ("tau_est", ctypes.c_float * 12),
        ("status", ctypes.c_uint32),
        ("_pad", ctypes.c_uint32),
    ]

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name both sides must use."""
        return "scoop_toss::RobotStateMsg/v1"


assert ctypes.sizeof(RobotStateMsg) == 208
assert RobotStateMsg.sequence.offset == 0
assert RobotStateMsg.timestamp_ns.offset == 8
assert RobotStateMsg.orientation.offset == 16
assert RobotStateMsg.gyro.offset == 32
assert RobotStateMsg.accel.offset == 44
assert RobotStateMsg.q.offset == 56
assert RobotStateMsg.dq.offset == 104
assert RobotStateMsg.tau_est.offset == 152
assert RobotStateMsg.status.offset == 200
assert RobotStateMsg._pad.offset == 204

class ObjectEntry(ctypes.Structure):
    """`scoop_toss::ObjectEntry/v1` (16 bytes)."""

    _fields_ = [
        ("position", ctypes.c_float * 3),
        ("collected", ctypes.c_uint32),
    ]

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name both sides must use."""
        return "scoop_toss::ObjectEntry/v1"


assert ctypes.sizeof(ObjectEntry) == 16
assert ObjectEntry.position.offset == 0
assert ObjectEntry.collected.offset == 12

class ObjectsMsg(ctypes.Structure):
    """`scoop_toss::ObjectsMsg/v1` (280 bytes)."""

    _fields_ = [
        ("sequence", ctypes.c_uint64),
        ("timestamp_ns", ctypes.c_uint64),
        ("count", ctypes.c_uint32),
        ("_pad", ctypes.c_uint32),
        ("objects", ObjectEntry * 16),
    ]

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name both sides must use."""
        return "scoop_toss::ObjectsMsg/v1"


assert ctypes.sizeof(ObjectsMsg) == 280
assert ObjectsMsg.sequence.offset == 0
assert ObjectsMsg.timestamp_ns.offset == 8
assert ObjectsMsg.count.offset == 16
assert ObjectsMsg._pad.offset == 20
assert ObjectsMsg.objects.offset == 24

class JointCmdMsg(ctypes.Structure):
    """`scoop_toss::JointCmdMsg/v1` (176 bytes)."""

    _fields_ = [
        ("sequence", ctypes.c_uint64),
        ("state_sequence", ctypes.c_uint64),
        ("q_target", ctypes.c_float * 12),
        ("kp", ctypes.c_float * 12),
        ("kd", ctypes.c_float * 12),
        ("expert", ctypes.c_uint8),
        ("mode", ctypes.c_uint8),
        ("_pad", ctypes.c_uint8 * 6),
        ("fault_flags", ctypes.c_uint32),
        ("_pad2", ctypes.c_uint32),
    ]

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name both sides must use."""
        return "scoop_toss::JointCmdMsg/v1"


assert ctypes.sizeof(JointCmdMsg) == 176
assert JointCmdMsg.sequence.offset == 0
assert JointCmdMsg.state_sequence.offset == 8
assert JointCmdMsg.q_target.offset == 16
assert JointCmdMsg.kp.offset == 64
assert JointCmdMsg.kd.offset == 112
assert JointCmdMsg.expert.offset == 160
assert JointCmdMsg.mode.offset == 161
assert JointCmdMsg._pad.offset == 162
assert JointCmdMsg.fault_flags.offset == 168
assert JointCmdMsg._pad2.offset == 172

class TeleopMsg(ctypes.Structure):
    """`scoop_toss::TeleopMsg/v1` (32 bytes)."""

    _fields_ = [
        ("sequence", ctypes.c_uint64),
        ("mode_request", ctypes.c_uint32),
        ("scoop_button", ctypes.c_uint32),
        ("stick", ctypes.c_float * 2),
        ("_pad", ctypes.c_uint32 * 2),
    ]

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name both sides must use."""
        return "scoop_toss::TeleopMsg/v1"


assert ctypes.sizeof(TeleopMsg) == 32
assert TeleopMsg.sequence.offset == 0
assert TeleopMsg.mode_request.offset == 8
assert TeleopMsg.scoop_button.offset == 12
assert TeleopMsg.stick.offset == 16
assert TeleopMsg._pad.offset == 24

class TelemetryMsg(ctypes.Structure):
    """`scoop_toss::TelemetryMsg/v1` (112 bytes)."""

    _fields_ = [
        ("sequence", ctypes.c_uint64),
        ("ticks", ctypes.c_uint64),
        ("latency_p50_ns", ctypes.c_uint64),
        ("latency_p99_ns", ctypes.c_uint64),
        ("latency_max_ns", ctypes.c_uint64),
        ("deadline_misses", ctypes.c_uint64),
        ("expert_switches", ctypes.c_uint64),
        ("faults", ctypes.c_uint64 * 6),
        ("mode", ctypes.c_uint8),
        ("expert", ctypes.c_uint8),
        ("io_status", ctypes.c_uint8),
        ("_pad", ctypes.c_uint8),
        ("records_dropped", ctypes.c_uint32),
    ]

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name both sides must use."""
        return "scoop_toss::TelemetryMsg/v1"


assert ctypes.sizeof(TelemetryMsg) == 112
assert TelemetryMsg.sequence.offset == 0
assert TelemetryMsg.ticks.offset == 8
assert TelemetryMsg.latency_p50_ns.offset == 16
assert TelemetryMsg.latency_p99_ns.offset == 24
assert TelemetryMsg.latency_max_ns.offset == 32
assert TelemetryMsg.deadline_misses.offset == 40
assert TelemetryMsg.expert_switches.offset == 48
assert TelemetryMsg.faults.offset == 56
assert TelemetryMsg.mode.offset == 104
assert TelemetryMsg.expert.offset == 105
assert TelemetryMsg.io_status.offset == 106
assert TelemetryMsg._pad.offset == 107
assert TelemetryMsg.records_dropped.offset == 108
