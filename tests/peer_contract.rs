//! The README's peer contract ("Pairing a robot side") and the code agree:
//! service names, type names and sizes, service settings, codes and bits,
//! timing numbers. A change on either side without the other fails here.

use scoop_toss::controller::side::io_status;
use scoop_toss::controller::state_machine::{FAULT_CLEAR_TICKS, ModeRequest};
use scoop_toss::controller::{Fault, Mode, STALE_TICKS};
use scoop_toss::ipc::settings;
use scoop_toss::ipc::type_name;
use scoop_toss::messages::{JointCmdMsg, ObjectsMsg, RobotStateMsg, ServiceNames, TelemetryMsg, TeleopMsg, status};

fn contract() -> String {
    let readme = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/README.md")).unwrap();
    let start = readme.find("### Pairing a robot side").expect("the section");
    let rest = &readme[start..];
    let end = rest.find("The state machine (").expect("the section's end");
    // One line per sentence is not guaranteed: compare on single spaces.
    rest[..end].split_whitespace().collect::<Vec<_>>().join(" ")
}

fn has(doc: &str, text: &str) {
    let text = text.split_whitespace().collect::<Vec<_>>().join(" ");
    assert!(doc.contains(&text), "README's peer contract lacks {text:?}");
}

#[test]
fn services_type_names_and_sizes() {
    let doc = contract();
    let n = ServiceNames::new("p");
    let short = |s: &str| s.strip_prefix("p/").unwrap().to_string();
    for (service, name, size) in [
        (short(&n.state), type_name::<RobotStateMsg>(), size_of::<RobotStateMsg>()),
        (short(&n.objects), type_name::<ObjectsMsg>(), size_of::<ObjectsMsg>()),
        (short(&n.teleop), type_name::<TeleopMsg>(), size_of::<TeleopMsg>()),
        (short(&n.joint_cmd), type_name::<JointCmdMsg>(), size_of::<JointCmdMsg>()),
        (short(&n.telemetry), type_name::<TelemetryMsg>(), size_of::<TelemetryMsg>()),
    ] {
        has(&doc, &format!("| `{service}` | `{name}` | {size} |"));
    }
    has(&doc, &format!("| `{}` | event |", short(&n.state_event)));
    has(&doc, &format!("| `{}` | event |", short(&n.cmd_event)));
}

#[test]
fn service_settings() {
    use settings::*;
    has(
        &contract(),
        &format!(
            "publish-subscribe history {HISTORY_SIZE}, subscriber buffer {SUBSCRIBER_BUFFER}, safe overflow on, at most \
             {MAX_PUBLISHERS} publishers, {MAX_SUBSCRIBERS} subscribers, {MAX_NODES} nodes; events: event id max \
             {EVENT_ID_MAX}, {MAX_NOTIFIERS} notifiers, {MAX_LISTENERS} listeners, {MAX_NODES} nodes."
        ),
    );
}

#[test]
fn mode_request_fault_and_status_codes() {
    let doc = contract();
    for m in Mode::KINDS {
        has(&doc, &format!("| {} | {} |", m.code(), m.name()));
    }
    for code in 1..=7u32 {
        let name = ModeRequest::from_code(code).expect("documented codes decode").name();
        has(&doc, &format!("| {code} | {name} |"));
    }
    assert_eq!(ModeRequest::from_code(8), None, "no undocumented request code");
    for f in Fault::ALL {
        assert_eq!(f.bit(), 1 << f as u32);
        has(&doc, &format!("| {} | {} |", f as u32, f.name()));
    }
    for (bit, what) in [
        (status::MOTORS_ENABLED, "motors enabled"),
        (status::ESTOP, "e-stop engaged"),
        (status::SIMULATED, "sent by the simulator"),
        (status::EPISODE_START, "first state of a new episode"),
    ] {
        has(&doc, &format!("{} {what}", bit.trailing_zeros()));
    }
    for (bit, what) in [
        (io_status::RECORDING_FAILED, "recording failed"),
        (io_status::RECORDS_DROPPED, "records dropped"),
        (io_status::LINES_DROPPED, "status lines dropped"),
        (io_status::INPUT_FAILED, "an objects/teleop receive failed"),
        (io_status::TELEMETRY_FAILED, "a telemetry publish failed"),
    ] {
        has(&doc, &format!("{} {what}", bit.trailing_zeros()));
    }
}

#[test]
fn timing_numbers() {
    let doc = contract();
    let period_ms = (scoop_toss::robot::CONTROL_DT * 1000.0).round() as u32;
    has(&doc, &format!("A link silent for {STALE_TICKS} periods ({} ms) is damped", STALE_TICKS * period_ms));
    has(&doc, &format!("damping commands every {period_ms} ms"));
    has(&doc, &format!("waits {FAULT_CLEAR_TICKS} good ticks"));
}
