//! The peers' bindings are generated from the Rust message types here: the
//! C header for C and C++ peers (`clients/c/scoop_toss_messages.h`) and the
//! Python module (`clients/python/scoop_toss_peer/messages.py`). Every
//! field's offset and every size comes from `offset_of!` / `size_of`; the
//! header asserts them with `_Static_assert` and the module with `assert`
//! at import, so a peer built against stale bindings fails at once. The
//! Python module also carries the contract's numbers (service names and
//! settings, codes, bits, timing, joint order, default pose and limits)
//! from the same constants the controller uses. The committed files must
//! equal the generated text (`SCOOP_BLESS=1 cargo test --test
//! peer_bindings` rewrites them), and, where a C compiler is installed, the
//! header must compile.

use core::mem::{offset_of, size_of};

use scoop_toss::ipc::type_name;
use scoop_toss::messages::{
    JointCmdMsg, LAYOUT_VERSION, MAX_OBJECTS, ObjectEntry, ObjectsMsg, RobotStateMsg, TelemetryMsg, TeleopMsg,
};
use scoop_toss::robot::NUM_JOINTS;

const PATH: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/clients/c/scoop_toss_messages.h");
const PY_PATH: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/clients/python/scoop_toss_peer/messages.py");

/// (C type, field, array length (1: scalar), offset).
type Field = (&'static str, &'static str, usize, usize);

/// One message layout: C name, Python name, iceoryx2 type name, size, fields.
struct Layout {
    c_name: &'static str,
    py_name: &'static str,
    iceoryx: &'static str,
    size: usize,
    fields: Vec<Field>,
}

fn strukt(out: &mut String, l: &Layout) {
    let Layout { c_name, iceoryx, size, fields, .. } = l;
    out.push_str(&format!("/* iceoryx2 type name: \"{iceoryx}\" */\n"));
    out.push_str("typedef struct {\n");
    for (ty, name, n, _) in fields {
        let arr = if *n > 1 { format!("[{n}]") } else { String::new() };
        out.push_str(&format!("    {ty} {name}{arr};\n"));
    }
    out.push_str(&format!("}} {c_name};\n"));
    out.push_str(&format!("SCOOP_STATIC_ASSERT(sizeof({c_name}) == {size}, \"{c_name} size\");\n"));
    for (_, name, _, off) in fields {
        out.push_str(&format!(
            "SCOOP_STATIC_ASSERT(offsetof({c_name}, {name}) == {off}, \"{c_name}.{name} offset\");\n"
        ));
    }
    out.push('\n');
}

fn header() -> String {
    let j = NUM_JOINTS;
    let mut h = String::from(
        "/* scoop-toss message layouts for C and C++ peers (little-endian, packed by\n \
         * their explicit padding fields). Generated from src/messages.rs by\n \
         * tests/peer_bindings.rs: do not edit; `SCOOP_BLESS=1 cargo test --test\n \
         * peer_bindings` rewrites it. The field meanings, services and codes are\n \
         * in the README, \"Pairing a robot side\". */\n\
         #ifndef SCOOP_TOSS_MESSAGES_H\n#define SCOOP_TOSS_MESSAGES_H\n\n#include <stddef.h>\n#include <stdint.h>\n\n\
         #if defined(__cplusplus)\n#define SCOOP_STATIC_ASSERT static_assert\n#else\n#define SCOOP_STATIC_ASSERT _Static_assert\n#endif\n\n",
    );
    h.push_str(&format!("#define SCOOP_TOSS_LAYOUT_VERSION {LAYOUT_VERSION}\n"));
    h.push_str(&format!("#define SCOOP_TOSS_NUM_JOINTS {j}\n#define SCOOP_TOSS_MAX_OBJECTS {MAX_OBJECTS}\n\n"));
    for l in layouts() {
        strukt(&mut h, &l);
    }
    h.push_str("#endif /* SCOOP_TOSS_MESSAGES_H */\n");
    h
}

/// Every message layout, in dependency order (the object entry before the
/// objects message).
fn layouts() -> Vec<Layout> {
    let j = NUM_JOINTS;
    let mut all = Vec::new();
    let mut add = |c_name, py_name, iceoryx, size, fields: &[Field]| {
        all.push(Layout { c_name, py_name, iceoryx, size, fields: fields.to_vec() })
    };
    add(
        "scoop_robot_state_msg",
        "RobotStateMsg",
        type_name::<RobotStateMsg>(),
        size_of::<RobotStateMsg>(),
        &[
            ("uint64_t", "sequence", 1, offset_of!(RobotStateMsg, sequence)),
            ("uint64_t", "timestamp_ns", 1, offset_of!(RobotStateMsg, timestamp_ns)),
            ("float", "orientation", 4, offset_of!(RobotStateMsg, orientation)),
            ("float", "gyro", 3, offset_of!(RobotStateMsg, gyro)),
            ("float", "accel", 3, offset_of!(RobotStateMsg, accel)),
            ("float", "q", j, offset_of!(RobotStateMsg, q)),
            ("float", "dq", j, offset_of!(RobotStateMsg, dq)),
            ("float", "tau_est", j, offset_of!(RobotStateMsg, tau_est)),
            ("uint32_t", "status", 1, offset_of!(RobotStateMsg, status)),
            ("uint32_t", "_pad", 1, offset_of!(RobotStateMsg, _pad)),
        ],
    );
    add(
        "scoop_object_entry",
        "ObjectEntry",
        type_name::<ObjectEntry>(),
        size_of::<ObjectEntry>(),
        &[
            ("float", "position", 3, offset_of!(ObjectEntry, position)),
            ("uint32_t", "collected", 1, offset_of!(ObjectEntry, collected)),
        ],
    );
    add(
        "scoop_objects_msg",
        "ObjectsMsg",
        type_name::<ObjectsMsg>(),
        size_of::<ObjectsMsg>(),
        &[
            ("uint64_t", "sequence", 1, offset_of!(ObjectsMsg, sequence)),
            ("uint64_t", "timestamp_ns", 1, offset_of!(ObjectsMsg, timestamp_ns)),
            ("uint32_t", "count", 1, offset_of!(ObjectsMsg, count)),
            ("uint32_t", "_pad", 1, offset_of!(ObjectsMsg, _pad)),
            ("scoop_object_entry", "objects", MAX_OBJECTS, offset_of!(ObjectsMsg, objects)),
        ],
    );
    add(
        "scoop_joint_cmd_msg",
        "JointCmdMsg",
        type_name::<JointCmdMsg>(),
        size_of::<JointCmdMsg>(),
        &[
            ("uint64_t", "sequence", 1, offset_of!(JointCmdMsg, sequence)),
            ("uint64_t", "state_sequence", 1, offset_of!(JointCmdMsg, state_sequence)),
            ("float", "q_target", j, offset_of!(JointCmdMsg, q_target)),
            ("float", "kp", j, offset_of!(JointCmdMsg, kp)),
            ("float", "kd", j, offset_of!(JointCmdMsg, kd)),
            ("uint8_t", "expert", 1, offset_of!(JointCmdMsg, expert)),
            ("uint8_t", "mode", 1, offset_of!(JointCmdMsg, mode)),
            ("uint8_t", "_pad", 6, offset_of!(JointCmdMsg, _pad)),
            ("uint32_t", "fault_flags", 1, offset_of!(JointCmdMsg, fault_flags)),
            ("uint32_t", "_pad2", 1, offset_of!(JointCmdMsg, _pad2)),
        ],
    );
    add(
        "scoop_teleop_msg",
        "TeleopMsg",
        type_name::<TeleopMsg>(),
        size_of::<TeleopMsg>(),
        &[
            ("uint64_t", "sequence", 1, offset_of!(TeleopMsg, sequence)),
            ("uint32_t", "mode_request", 1, offset_of!(TeleopMsg, mode_request)),
            ("uint32_t", "scoop_button", 1, offset_of!(TeleopMsg, scoop_button)),
            ("float", "stick", 2, offset_of!(TeleopMsg, stick)),
            ("uint32_t", "_pad", 2, offset_of!(TeleopMsg, _pad)),
        ],
    );
    add(
        "scoop_telemetry_msg",
        "TelemetryMsg",
        type_name::<TelemetryMsg>(),
        size_of::<TelemetryMsg>(),
        &[
            ("uint64_t", "sequence", 1, offset_of!(TelemetryMsg, sequence)),
            ("uint64_t", "ticks", 1, offset_of!(TelemetryMsg, ticks)),
            ("uint64_t", "latency_p50_ns", 1, offset_of!(TelemetryMsg, latency_p50_ns)),
            ("uint64_t", "latency_p99_ns", 1, offset_of!(TelemetryMsg, latency_p99_ns)),
            ("uint64_t", "latency_max_ns", 1, offset_of!(TelemetryMsg, latency_max_ns)),
            ("uint64_t", "deadline_misses", 1, offset_of!(TelemetryMsg, deadline_misses)),
            ("uint64_t", "expert_switches", 1, offset_of!(TelemetryMsg, expert_switches)),
            ("uint64_t", "faults", 6, offset_of!(TelemetryMsg, faults)),
            ("uint8_t", "mode", 1, offset_of!(TelemetryMsg, mode)),
            ("uint8_t", "expert", 1, offset_of!(TelemetryMsg, expert)),
            ("uint8_t", "io_status", 1, offset_of!(TelemetryMsg, io_status)),
            ("uint8_t", "_pad", 1, offset_of!(TelemetryMsg, _pad)),
            ("uint32_t", "records_dropped", 1, offset_of!(TelemetryMsg, records_dropped)),
        ],
    );
    all
}

/// The Python module: ctypes structures (with the `type_name()` the
/// iceoryx2 bindings read) and the contract's numbers.
fn python_module() -> String {
    use scoop_toss::controller::side::io_status;
    use scoop_toss::controller::state_machine::{FAULT_CLEAR_TICKS, ModeRequest};
    use scoop_toss::controller::{Fault, Mode, STALE_TICKS};
    use scoop_toss::ipc::settings;
    use scoop_toss::messages::{ServiceNames, status};
    use scoop_toss::robot::{ACTION_SCALE, CONTROL_DT, DEFAULT_POSE, JOINT_NAMES, KD, KP, Q_MAX, Q_MIN, TORQUE_LIMIT};

    let floats = |v: &[f32]| v.iter().map(|x| format!("{x:?}")).collect::<Vec<_>>().join(", ");
    let mut py = String::from(
        "\"\"\"scoop-toss message layouts and contract numbers for Python peers.\n\n\
         Generated from the Rust types (src/messages.rs, src/robot.rs, src/ipc.rs,\n\
         src/controller) by tests/peer_bindings.rs: do not edit;\n\
         `SCOOP_BLESS=1 cargo test --test peer_bindings` rewrites it. The field\n\
         meanings are in the README, \"Pairing a robot side\". Little-endian; the\n\
         structures carry their padding as fields, so ctypes' natural alignment\n\
         gives the Rust layout (asserted below at import).\n\"\"\"\n\n\
         import ctypes\n\n",
    );
    py.push_str(&format!(
        "LAYOUT_VERSION = {LAYOUT_VERSION}\nNUM_JOINTS = {NUM_JOINTS}\nMAX_OBJECTS = {MAX_OBJECTS}\n"
    ));
    py.push_str(&format!("CONTROL_DT = {CONTROL_DT:?}\n\"\"\"The control period, s.\"\"\"\n"));
    py.push_str(&format!(
        "STALE_TICKS = {STALE_TICKS}\n\"\"\"A link silent this many periods is damped.\"\"\"\n\
         FAULT_CLEAR_TICKS = {FAULT_CLEAR_TICKS}\n\"\"\"Good ticks after a fault before the stand-up.\"\"\"\n\n"
    ));
    let names: Vec<String> = JOINT_NAMES.iter().map(|n| format!("\"{n}\"")).collect();
    py.push_str(&format!("JOINT_NAMES = ({},)\n", names.join(", ")));
    py.push_str(&format!("DEFAULT_POSE = ({},)\n\"\"\"rad, in JOINT_NAMES order.\"\"\"\n", floats(&DEFAULT_POSE)));
    py.push_str(&format!("Q_MIN = ({},)\nQ_MAX = ({},)\n", floats(&Q_MIN), floats(&Q_MAX)));
    py.push_str(&format!(
        "TORQUE_LIMIT = ({},)\n\"\"\"N m, in JOINT_NAMES order.\"\"\"\nKP = {KP:?}\nKD = {KD:?}\n\"\"\"The PD gains of the joint targets.\"\"\"\nACTION_SCALE = {ACTION_SCALE:?}\n\"\"\"A policy's joint target: DEFAULT_POSE + ACTION_SCALE * action, clamped into Q_MIN..Q_MAX.\"\"\"\n\n",
        floats(&TORQUE_LIMIT)
    ));

    let n = ServiceNames::new("");
    let svc = |s: &str| s.trim_start_matches('/').to_string();
    py.push_str("SERVICES = {\n");
    for (key, name) in [
        ("state", &n.state),
        ("objects", &n.objects),
        ("teleop", &n.teleop),
        ("joint_cmd", &n.joint_cmd),
        ("telemetry", &n.telemetry),
        ("state_ready", &n.state_event),
        ("cmd_ready", &n.cmd_event),
    ] {
        py.push_str(&format!("    \"{key}\": \"{}\",\n", svc(name)));
    }
    py.push_str("}\n\"\"\"Service names under the prefix (`{prefix}/robot/state`, ...).\"\"\"\n\n");
    {
        use settings::*;
        py.push_str(&format!(
            "HISTORY_SIZE = {HISTORY_SIZE}\nSUBSCRIBER_BUFFER = {SUBSCRIBER_BUFFER}\nSAFE_OVERFLOW = True\n\
             MAX_PUBLISHERS = {MAX_PUBLISHERS}\nMAX_SUBSCRIBERS = {MAX_SUBSCRIBERS}\nMAX_NODES = {MAX_NODES}\n\
             EVENT_ID_MAX = {EVENT_ID_MAX}\nMAX_NOTIFIERS = {MAX_NOTIFIERS}\nMAX_LISTENERS = {MAX_LISTENERS}\n\n"
        ));
    }
    py.push_str("MODES = {\n");
    for m in Mode::KINDS {
        py.push_str(&format!("    {}: \"{}\",\n", m.code(), m.name()));
    }
    py.push_str("}\n\"\"\"`mode` codes of robot/joint_cmd and telemetry.\"\"\"\n\nMODE_REQUESTS = {\n");
    for code in 1..=7u32 {
        let name = ModeRequest::from_code(code).expect("request codes 1-7").name();
        py.push_str(&format!("    \"{name}\": {code},\n"));
    }
    py.push_str("}\n\"\"\"robot/teleop `mode_request` codes (0: no request).\"\"\"\n\nFAULTS = {\n");
    for f in Fault::ALL {
        py.push_str(&format!("    {}: \"{}\",\n", f as u32, f.name()));
    }
    py.push_str("}\n\"\"\"`fault_flags` bit -> fault (telemetry's `faults` counts by the same index).\"\"\"\n\n");
    py.push_str(&format!(
        "STATUS_MOTORS_ENABLED = {}\nSTATUS_ESTOP = {}\nSTATUS_SIMULATED = {}\nSTATUS_EPISODE_START = {}\n\n",
        status::MOTORS_ENABLED,
        status::ESTOP,
        status::SIMULATED,
        status::EPISODE_START
    ));
    py.push_str(&format!(
        "IO_RECORDING_FAILED = {}\nIO_RECORDS_DROPPED = {}\nIO_LINES_DROPPED = {}\nIO_INPUT_FAILED = {}\nIO_TELEMETRY_FAILED = {}\n\n",
        io_status::RECORDING_FAILED,
        io_status::RECORDS_DROPPED,
        io_status::LINES_DROPPED,
        io_status::INPUT_FAILED,
        io_status::TELEMETRY_FAILED
    ));
    let all = layouts();
    let py_type = |c: &str| -> String {
        match c {
            "uint64_t" => "ctypes.c_uint64".into(),
            "uint32_t" => "ctypes.c_uint32".into(),
            "uint8_t" => "ctypes.c_uint8".into(),
            "float" => "ctypes.c_float".into(),
            other => all.iter().find(|l| l.c_name == other).map(|l| l.py_name.to_string()).expect("a known layout"),
        }
    };
    for l in &all {
        py.push_str(&format!("\nclass {}(ctypes.Structure):\n", l.py_name));
        py.push_str(&format!("    \"\"\"`{}` ({} bytes).\"\"\"\n\n    _fields_ = [\n", l.iceoryx, l.size));
        for (ty, name, n, _) in &l.fields {
            let t = py_type(ty);
            let t = if *n > 1 { format!("{t} * {n}") } else { t };
            py.push_str(&format!("        (\"{name}\", {t}),\n"));
        }
        py.push_str(&format!(
            "    ]\n\n    @staticmethod\n    def type_name() -> str:\n        \"\"\"The iceoryx2 type name both sides must use.\"\"\"\n        return \"{}\"\n\n",
            l.iceoryx
        ));
        py.push_str(&format!("\nassert ctypes.sizeof({}) == {}\n", l.py_name, l.size));
        for (_, name, _, off) in &l.fields {
            py.push_str(&format!("assert {}.{name}.offset == {off}\n", l.py_name));
        }
    }
    py
}

/// Compares a committed file with its generated text (`SCOOP_BLESS=1`
/// rewrites it first).
fn check_committed(path: &str, want: &str) {
    if std::env::var_os("SCOOP_BLESS").is_some() {
        std::fs::create_dir_all(std::path::Path::new(path).parent().unwrap()).unwrap();
        std::fs::write(path, want).unwrap();
    }
    let have = std::fs::read_to_string(path).unwrap_or_default();
    assert!(have == want, "{path} is stale: run `SCOOP_BLESS=1 cargo test --test peer_bindings` and commit it");
}

#[test]
fn the_committed_header_is_the_generated_one() {
    check_committed(PATH, &header());
}

#[test]
fn the_committed_python_module_is_the_generated_one() {
    check_committed(PY_PATH, &python_module());
}

#[test]
fn the_header_compiles_and_its_asserts_hold() {
    let Ok(cc) = std::process::Command::new("cc").arg("--version").output() else { return };
    if !cc.status.success() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let c = dir.path().join("check.c");
    std::fs::write(&c, format!("#include \"{PATH}\"\nint main(void) {{ return 0; }}\n")).unwrap();
    for (compiler, std, ext) in [("cc", "-std=c11", "c"), ("c++", "-std=c++11", "cpp")] {
        let src = c.with_extension(ext);
        std::fs::copy(&c, &src).unwrap();
        let Ok(out) =
            std::process::Command::new(compiler).args([std, "-Wall", "-Werror", "-fsyntax-only"]).arg(&src).output()
        else {
            continue;
        };
        assert!(out.status.success(), "{compiler}: {}", String::from_utf8_lossy(&out.stderr));
    }
}
