//! The C header for C and C++ peers (`clients/c/scoop_toss_messages.h`) is
//! generated from the Rust message types here: every field's offset and
//! every size comes from `offset_of!` / `size_of`, and the header asserts
//! them with `_Static_assert`, so a peer compiled against a stale header
//! fails to build. The committed file must equal the generated text
//! (`SCOOP_BLESS=1 cargo test --test c_header` rewrites it), and, where a C
//! compiler is installed, it must compile.

use core::mem::{offset_of, size_of};

use scoop_toss::ipc::type_name;
use scoop_toss::messages::{
    JointCmdMsg, LAYOUT_VERSION, MAX_OBJECTS, ObjectEntry, ObjectsMsg, RobotStateMsg, TelemetryMsg, TeleopMsg,
};
use scoop_toss::robot::NUM_JOINTS;

const PATH: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/clients/c/scoop_toss_messages.h");

/// (C type, field, array length (1: scalar), offset).
type Field = (&'static str, &'static str, usize, usize);

fn strukt(out: &mut String, c_name: &str, iceoryx: Option<&str>, size: usize, fields: &[Field]) {
    if let Some(n) = iceoryx {
        out.push_str(&format!("/* iceoryx2 type name: \"{n}\" */\n"));
    }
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
         * tests/c_header.rs: do not edit; `SCOOP_BLESS=1 cargo test --test c_header`\n \
         * rewrites it. The field meanings, services and codes are in the README,\n \
         * \"Pairing a robot side\". */\n\
         #ifndef SCOOP_TOSS_MESSAGES_H\n#define SCOOP_TOSS_MESSAGES_H\n\n#include <stddef.h>\n#include <stdint.h>\n\n\
         #if defined(__cplusplus)\n#define SCOOP_STATIC_ASSERT static_assert\n#else\n#define SCOOP_STATIC_ASSERT _Static_assert\n#endif\n\n",
    );
    h.push_str(&format!("#define SCOOP_TOSS_LAYOUT_VERSION {LAYOUT_VERSION}\n"));
    h.push_str(&format!("#define SCOOP_TOSS_NUM_JOINTS {j}\n#define SCOOP_TOSS_MAX_OBJECTS {MAX_OBJECTS}\n\n"));
    strukt(
        &mut h,
        "scoop_robot_state_msg",
        Some(type_name::<RobotStateMsg>()),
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
    strukt(
        &mut h,
        "scoop_object_entry",
        Some(type_name::<ObjectEntry>()),
        size_of::<ObjectEntry>(),
        &[
            ("float", "position", 3, offset_of!(ObjectEntry, position)),
            ("uint32_t", "collected", 1, offset_of!(ObjectEntry, collected)),
        ],
    );
    strukt(
        &mut h,
        "scoop_objects_msg",
        Some(type_name::<ObjectsMsg>()),
        size_of::<ObjectsMsg>(),
        &[
            ("uint64_t", "sequence", 1, offset_of!(ObjectsMsg, sequence)),
            ("uint64_t", "timestamp_ns", 1, offset_of!(ObjectsMsg, timestamp_ns)),
            ("uint32_t", "count", 1, offset_of!(ObjectsMsg, count)),
            ("uint32_t", "_pad", 1, offset_of!(ObjectsMsg, _pad)),
            ("scoop_object_entry", "objects", MAX_OBJECTS, offset_of!(ObjectsMsg, objects)),
        ],
    );
    strukt(
        &mut h,
        "scoop_joint_cmd_msg",
        Some(type_name::<JointCmdMsg>()),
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
    strukt(
        &mut h,
        "scoop_teleop_msg",
        Some(type_name::<TeleopMsg>()),
        size_of::<TeleopMsg>(),
        &[
            ("uint64_t", "sequence", 1, offset_of!(TeleopMsg, sequence)),
            ("uint32_t", "mode_request", 1, offset_of!(TeleopMsg, mode_request)),
            ("uint32_t", "scoop_button", 1, offset_of!(TeleopMsg, scoop_button)),
            ("float", "stick", 2, offset_of!(TeleopMsg, stick)),
            ("uint32_t", "_pad", 2, offset_of!(TeleopMsg, _pad)),
        ],
    );
    strukt(
        &mut h,
        "scoop_telemetry_msg",
        Some(type_name::<TelemetryMsg>()),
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
    h.push_str("#endif /* SCOOP_TOSS_MESSAGES_H */\n");
    h
}

#[test]
fn the_committed_header_is_the_generated_one() {
    let want = header();
    if std::env::var_os("SCOOP_BLESS").is_some() {
        std::fs::create_dir_all(std::path::Path::new(PATH).parent().unwrap()).unwrap();
        std::fs::write(PATH, &want).unwrap();
    }
    let have = std::fs::read_to_string(PATH).unwrap_or_default();
    assert!(have == want, "{PATH} is stale: run `SCOOP_BLESS=1 cargo test --test c_header` and commit it");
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
