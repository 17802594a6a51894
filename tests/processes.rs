//! The controller binary against real peer processes over iceoryx2.

mod common;

use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::Duration;

use scoop_toss::controller::Fault;
use scoop_toss::controller::recorder;
use scoop_toss::robot::{NUM_JOINTS, Q_MAX, Q_MIN};

use common::models;

const CONTROLLER: &str = env!("CARGO_BIN_EXE_scoop-controller");
const STANDIN: &str = env!("CARGO_BIN_EXE_scoop-standin");

fn prefix(name: &str) -> String {
    format!("scooptest/{}-{name}", std::process::id())
}

fn controller(dir: &Path, prefix: &str, extra: &[&str]) -> Child {
    Command::new(CONTROLLER)
        .args(["run", "--precision", "f32", "--print-every", "0", "--prefix", prefix, "--models"])
        .arg(dir)
        .args(extra)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// A stand-in robot whose trace goes to a file (a pipe nobody reads would
/// fill up and block it).
fn standin(prefix: &str, ticks: u64, extra: &[&str]) -> (Child, tempfile::NamedTempFile) {
    let trace = tempfile::NamedTempFile::new().unwrap();
    let child = Command::new(STANDIN)
        .args(["--prefix", prefix, "--ticks", &ticks.to_string(), "--trace"])
        .args(extra)
        .stdout(Stdio::from(trace.reopen().unwrap()))
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    (child, trace)
}

fn read_trace(trace: &tempfile::NamedTempFile) -> String {
    std::fs::read_to_string(trace.path()).unwrap()
}

struct Cmd {
    state_seq: u64,
    mode: u8,
    faults: u32,
    q: [f32; NUM_JOINTS],
}

fn parse_trace(out: &str) -> (Vec<Cmd>, String) {
    let mut cmds = Vec::new();
    let mut summary = String::new();
    for line in out.lines() {
        if let Some(rest) = line.strip_prefix("cmd ") {
            let v: Vec<&str> = rest.split_whitespace().collect();
            let q: Vec<f32> = v[4..].iter().map(|s| s.parse().unwrap()).collect();
            cmds.push(Cmd {
                state_seq: v[0].parse().unwrap(),
                mode: v[1].parse().unwrap(),
                faults: v[3].parse().unwrap(),
                q: q.try_into().unwrap(),
            });
        } else if line.starts_with("standin:") {
            summary = line.to_string();
        }
    }
    (cmds, summary)
}

fn field(summary: &str, name: &str) -> u64 {
    let i = summary.find(name).unwrap_or_else(|| panic!("{name} in {summary}")) + name.len() + 1;
    summary[i..].split(|c: char| !c.is_ascii_digit()).next().unwrap().parse().unwrap()
}

/// SIGTERM (a clean stop: the controller flushes its recording), then wait.
fn terminate(child: Child) -> std::process::Output {
    // SAFETY: plain kill(2) on our own child's pid.
    unsafe { libc::kill(child.id() as i32, libc::SIGTERM) };
    wait_with_timeout(child, 30)
}

fn wait_with_timeout(mut child: Child, secs: u64) -> std::process::Output {
    for _ in 0..secs * 20 {
        if child.try_wait().unwrap().is_some() {
            return child.wait_with_output().unwrap();
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    let _ = child.kill();
    panic!("process did not finish in {secs} s: {:?}", child.wait_with_output().unwrap());
}

#[test]
fn controller_answers_every_state_within_limits_and_stands_up_into_auto() {
    let dir = tempfile::tempdir().unwrap();
    models(dir.path());
    let p = prefix("pair");
    let ctl = controller(dir.path(), &p, &[]);
    std::thread::sleep(Duration::from_millis(300));
    let (robot, trace) = standin(&p, 300, &["--timeout-ms", "200"]);
    wait_with_timeout(robot, 60);
    let (cmds, summary) = parse_trace(&read_trace(&trace));
    let ctl = terminate(ctl);
    assert!(ctl.status.success(), "{}", String::from_utf8_lossy(&ctl.stderr));
    assert_eq!(field(&summary, "answered"), 300, "{summary}");
    for (i, c) in cmds.iter().enumerate() {
        assert!(i == 0 || c.state_seq > cmds[i - 1].state_seq, "commands answer increasing states");
        assert!((0..NUM_JOINTS).all(|j| c.q[j] >= Q_MIN[j] - 1e-5 && c.q[j] <= Q_MAX[j] + 1e-5));
    }
    let modes: Vec<u8> = cmds.iter().map(|c| c.mode).collect();
    let first_auto = modes.iter().position(|&m| m == 3).expect("reached auto");
    assert!(modes[..first_auto].iter().all(|&m| m == 1), "only stand-up before auto: {:?}", &modes[..first_auto]);
    assert!(first_auto >= 99, "the stand-up took its 2 s: {first_auto}");
}

#[test]
fn killed_robot_side_damps_within_three_ticks_and_re_pairs() {
    let dir = tempfile::tempdir().unwrap();
    models(dir.path());
    let p = prefix("kill-robot");
    let rec = dir.path().join("run.rec");
    let ctl = controller(dir.path(), &p, &["--record", rec.to_str().unwrap()]);
    std::thread::sleep(Duration::from_millis(300));
    // The first robot side runs until it is killed mid-stream.
    let (mut first, _first_trace) = standin(&p, 0, &["--period-ms", "5"]);
    std::thread::sleep(Duration::from_millis(1500));
    first.kill().unwrap();
    let _ = first.wait();
    std::thread::sleep(Duration::from_millis(600));
    // A new robot side: re-pairs through stand-up.
    let (second, _second_trace) = standin(&p, 400, &["--timeout-ms", "200"]);
    assert!(wait_with_timeout(second, 60).status.success());
    let ctl = terminate(ctl);
    assert!(ctl.status.success(), "{}", String::from_utf8_lossy(&ctl.stderr));
    let (_, records) = recorder::read(&rec).unwrap();
    // Find the first tick whose state did not advance.
    let gap = records.windows(2).position(|w| w[1].state.sequence == w[0].state.sequence).expect("a gap") + 1;
    let damped = records[gap..].iter().position(|r| r.cmd.mode == 8).expect("went to damping");
    assert!(damped <= 3, "damping {damped} ticks into the gap (stale after 3)");
    assert_ne!(records[gap + damped].cmd.fault_flags & Fault::Stale.bit(), 0);
    assert!(records[gap + damped..].iter().take(10).all(|r| r.cmd.kp == [0.0; NUM_JOINTS]));
    // Re-paired: stand-up after the damping stretch, then auto again.
    let after = &records[gap + damped..];
    let stand = after.iter().position(|r| r.cmd.mode == 1).expect("stood up again");
    assert!(after[stand..].iter().any(|r| r.cmd.mode == 3), "running auto again after the stand-up");
}

#[test]
fn killed_controller_leaves_the_robot_side_running_and_a_new_one_pairs() {
    let dir = tempfile::tempdir().unwrap();
    models(dir.path());
    let p = prefix("kill-ctl");
    let (mut robot, trace) = standin(&p, 0, &["--period-ms", "1", "--timeout-ms", "20"]);
    let mut first = controller(dir.path(), &p, &[]);
    std::thread::sleep(Duration::from_millis(1500));
    first.kill().unwrap(); // SIGKILL: no clean-up
    let _ = first.wait();
    std::thread::sleep(Duration::from_millis(500));
    let second = wait_with_timeout(controller(dir.path(), &p, &["--max-ticks", "200"]), 60);
    assert!(second.status.success(), "{}", String::from_utf8_lossy(&second.stderr));
    robot.kill().unwrap();
    let _ = robot.wait();
    let (cmds, _) = parse_trace(&read_trace(&trace));
    // The robot side saw answers before the kill and from the new controller
    // (its states restart the stand-up: mode 1 appears twice).
    let standups = cmds.windows(2).filter(|w| w[1].mode == 1 && w[0].mode != 1).count() + (cmds[0].mode == 1) as usize;
    assert!(standups >= 2, "two controllers paired in turn ({} commands)", cmds.len());
}

#[test]
fn nan_state_from_the_robot_damps_the_motors() {
    let dir = tempfile::tempdir().unwrap();
    models(dir.path());
    let p = prefix("nan");
    let ctl = controller(dir.path(), &p, &[]);
    std::thread::sleep(Duration::from_millis(300));
    let (robot, trace) = standin(&p, 200, &["--timeout-ms", "200", "--nan-from", "150"]);
    wait_with_timeout(robot, 60);
    terminate(ctl);
    let (cmds, _) = parse_trace(&read_trace(&trace));
    let c = cmds.iter().find(|c| c.state_seq == 150).expect("answered state 150");
    assert_eq!(c.mode, 8);
    assert_ne!(c.faults & Fault::NonFiniteState.bit(), 0);
    assert!(c.q.iter().all(|q| q.is_finite()));
}

#[test]
fn a_peer_with_another_layout_is_refused_clearly() {
    use iceoryx2::prelude::*;
    #[derive(Debug, Clone, Copy, ZeroCopySend)]
    #[type_name("scoop_toss::RobotStateMsg/v1")]
    #[repr(C)]
    struct OtherLayout {
        sequence: u64,
        q: [f32; 12],
    }
    let p = prefix("layout");
    let node = scoop_toss::ipc::node("layout-test").unwrap();
    let names = scoop_toss::messages::ServiceNames::new(&p);
    let _svc = scoop_toss::ipc::open_pubsub::<OtherLayout>(&node, &names.state).unwrap();
    let dir = tempfile::tempdir().unwrap();
    models(dir.path());
    let out = wait_with_timeout(controller(dir.path(), &p, &["--max-ticks", "5"]), 30);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("robot/state") && err.contains("RobotStateMsg") && err.contains("layout"), "{err}");
}

#[test]
fn bad_arguments_and_models_are_clear_errors() {
    let out = Command::new(CONTROLLER).args(["run", "--rt-priority", "500"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let dir = tempfile::tempdir().unwrap();
    let out = Command::new(CONTROLLER).args(["run", "--models"]).arg(dir.path()).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1));
    assert!(err.contains("meta.int8.safetensors"), "{err}");
}

#[test]
fn free_run_ticks_on_fifty_hertz_deadlines_with_the_newest_state() {
    let dir = tempfile::tempdir().unwrap();
    models(dir.path());
    let p = prefix("free-run");
    // The robot side publishes every 2 ms, much faster than the controller ticks.
    let (robot, _trace) = standin(&p, 0, &["--period-ms", "2", "--timeout-ms", "1"]);
    std::thread::sleep(Duration::from_millis(200));
    let t0 = std::time::Instant::now();
    let out = Command::new(CONTROLLER)
        .args([
            "run",
            "--precision",
            "f32",
            "--print-every",
            "0",
            "--sync",
            "free-run",
            "--max-ticks",
            "50",
            "--prefix",
            &p,
        ])
        .arg("--models")
        .arg(dir.path())
        .output()
        .unwrap();
    let wall = t0.elapsed();
    let mut robot = robot;
    robot.kill().unwrap();
    let _ = robot.wait();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    // Absolute deadlines cannot run early: 50 ticks take at least 49 periods.
    assert!(wall >= Duration::from_millis(980), "{wall:?}");
    let summary = String::from_utf8_lossy(&out.stdout);
    assert!(summary.contains("ticks 50") && summary.contains("deadline misses"), "{summary}");
}

#[test]
fn joystick_steers_the_approach_expert_then_the_button_runs_scoop_toss() {
    // The paper's interactive mode over real processes: a scripted joystick
    // asks for the teleop mode, pushes the stick left, and holds the scoop
    // button from 4.5 s on; the stand-in robot ticks at 50 Hz.
    let dir = tempfile::tempdir().unwrap();
    models(dir.path());
    let p = prefix("joystick");
    let ctl = controller(dir.path(), &p, &[]);
    std::thread::sleep(Duration::from_millis(300));
    let (robot, trace) = standin(&p, 350, &["--period-ms", "20", "--timeout-ms", "200"]);
    let stick = Command::new(CONTROLLER)
        .args(["joystick", "--prefix", &p, "--stick", "0,1", "--seconds", "6.5", "--scoop-after", "4.5"])
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let js = wait_with_timeout(stick, 30);
    assert!(js.status.success(), "{}", String::from_utf8_lossy(&js.stderr));
    wait_with_timeout(robot, 60);
    let ctl = terminate(ctl);
    assert!(ctl.status.success(), "{}", String::from_utf8_lossy(&ctl.stderr));
    let out = read_trace(&trace);
    // `cmd <state_seq> <mode> <expert> ...`: mode 4 is teleop, expert 0
    // approach, 1 scoop_toss.
    let teleop: Vec<u8> = out
        .lines()
        .filter_map(|l| l.strip_prefix("cmd "))
        .map(|l| l.split_whitespace().collect::<Vec<_>>())
        .filter(|v| v[1] == "4")
        .map(|v| v[2].parse().unwrap())
        .collect();
    assert!(teleop.len() > 100, "{} teleop ticks", teleop.len());
    let first_scoop = teleop.iter().position(|&e| e == 1).expect("the button ran scoop_toss");
    assert!(first_scoop > 50, "approach first: {:?}", &teleop[..first_scoop.min(20)]);
    assert!(teleop[..first_scoop].iter().filter(|&&e| e == 0).count() > 50, "the stick ran approach");
}

/// The controller started through `sh -c` (for `ulimit`, `trap`,
/// redirections), stdout captured, stderr as `stderr`.
fn controller_via_shell(dir: &Path, prefix: &str, pre: &str, extra: &str, stderr: Stdio) -> Child {
    let cmd = format!(
        "{pre} exec '{CONTROLLER}' run --precision f32 --prefix '{prefix}' --models '{}' {extra}",
        dir.display()
    );
    Command::new("sh").args(["-c", &cmd]).stdout(Stdio::piped()).stderr(stderr).spawn().unwrap()
}

#[test]
fn a_full_disk_stops_the_recording_not_the_controller() {
    if std::fs::metadata("/dev/full").is_err() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    models(dir.path());
    let p = prefix("devfull");
    let ctl = controller_via_shell(dir.path(), &p, "", "--print-every 0 --record /dev/full", Stdio::piped());
    std::thread::sleep(Duration::from_millis(300));
    let (robot, trace) = standin(&p, 400, &["--timeout-ms", "200"]);
    wait_with_timeout(robot, 60);
    let (_, summary) = parse_trace(&read_trace(&trace));
    let ctl = terminate(ctl);
    let (out, err) = (String::from_utf8_lossy(&ctl.stdout), String::from_utf8_lossy(&ctl.stderr));
    assert!(ctl.status.success(), "{out}\n{err}");
    assert_eq!(field(&summary, "answered"), 400, "{summary}");
    assert!(err.contains("No space left on device"), "the failure is reported: {err}");
    assert_eq!(err.matches("recording stopped").count(), 1, "reported once: {err}");
    let line = out.lines().find(|l| l.starts_with("recording:")).expect("a recording summary");
    assert!(line.contains("0 records written"), "{line}");
}

#[test]
fn a_recording_cut_by_a_file_size_limit_replays_up_to_its_last_whole_record() {
    let dir = tempfile::tempdir().unwrap();
    models(dir.path());
    let p = prefix("fsize");
    let rec = dir.path().join("cut.rec");
    // 64 blocks: a few dozen records; SIGXFSZ ignored, so the write fails
    // with EFBIG instead of killing the process.
    let extra = format!("--print-every 0 --record '{}'", rec.display());
    let ctl = controller_via_shell(dir.path(), &p, "ulimit -f 64; trap '' XFSZ;", &extra, Stdio::piped());
    std::thread::sleep(Duration::from_millis(300));
    let (robot, trace) = standin(&p, 400, &["--timeout-ms", "200"]);
    wait_with_timeout(robot, 60);
    let (_, summary) = parse_trace(&read_trace(&trace));
    let ctl = terminate(ctl);
    let err = String::from_utf8_lossy(&ctl.stderr);
    assert!(ctl.status.success(), "{err}");
    assert_eq!(field(&summary, "answered"), 400, "{summary}");
    assert!(err.contains("recording stopped"), "{err}");
    let (_, records) = recorder::read(&rec).unwrap();
    assert!(!records.is_empty() && records.len() < 400, "{} whole records", records.len());
    assert!(records.iter().enumerate().all(|(i, r)| r.tick == i as u64 + 1), "contiguous from tick 1");
    let replay = Command::new(CONTROLLER)
        .args(["replay", "--precision", "f32", "--models"])
        .arg(dir.path())
        .arg(&rec)
        .output()
        .unwrap();
    let said = String::from_utf8_lossy(&replay.stdout);
    assert!(replay.status.success(), "{said}{}", String::from_utf8_lossy(&replay.stderr));
    assert!(said.contains(&format!("replayed {} ticks: every command bit-identical", records.len())), "{said}");
}

#[test]
fn a_closed_or_full_stderr_does_not_stop_the_loop() {
    let dir = tempfile::tempdir().unwrap();
    models(dir.path());
    for (name, pre, stderr) in [("closed", "exec 2>&-;", Stdio::null()), ("full", "", Stdio::piped())] {
        let p = prefix(&format!("stderr-{name}"));
        // A status line every tick: the full pipe (never read until the
        // end) fills after a few hundred of them.
        let ctl = controller_via_shell(dir.path(), &p, pre, "--print-every 1", stderr);
        std::thread::sleep(Duration::from_millis(300));
        let (robot, trace) = standin(&p, 1500, &["--timeout-ms", "200"]);
        wait_with_timeout(robot, 120);
        let (_, summary) = parse_trace(&read_trace(&trace));
        let ctl = terminate(ctl);
        assert!(ctl.status.success(), "stderr {name}: {}", String::from_utf8_lossy(&ctl.stdout));
        assert_eq!(field(&summary, "answered"), 1500, "stderr {name}: {summary}");
    }
}

/// The robot side in this process: states every 20 ms until it stops
/// publishing; returns the time from its last state to the first damping
/// command (stale link) the controller sends, or what went wrong.
fn time_to_damping(prefix: &str) -> Result<Duration, String> {
    use scoop_toss::ipc::{RobotPorts, publish, receive_newest};
    use scoop_toss::messages::{JointCmdMsg, ObjectEntry, ObjectsMsg, RobotStateMsg, ServiceNames};
    use scoop_toss::observation::RobotState;
    let ports = RobotPorts::open("stale-test-robot", &ServiceNames::new(prefix)).unwrap();
    let mut objects = ObjectsMsg::EMPTY;
    objects.count = 1;
    objects.objects[0] = ObjectEntry { position: [1.0, 0.3, -0.28], collected: 0 };
    let mut cmd = JointCmdMsg::ZERO;
    let mut last = std::time::Instant::now();
    // States every 20 ms until the controller runs auto: the stand-up (2 s,
    // 100 answered states) and some auto ticks. A controller starved of CPU
    // by the tests beside it answers fewer of them, so the count is not
    // fixed (at most 20 s).
    for seq in 1..=1000u64 {
        publish(&ports.objects, objects).unwrap();
        ports.publish_state(RobotStateMsg::from_state(seq, 0, &RobotState::standing(), 0)).unwrap();
        last = std::time::Instant::now();
        std::thread::sleep(Duration::from_millis(20));
        while receive_newest(&ports.joint_cmd, &mut cmd).unwrap() {}
        if seq >= 150 && cmd.mode == 3 {
            break;
        }
    }
    if cmd.mode != 3 {
        return Err(format!("mode {} before the link went silent, not auto", cmd.mode));
    }
    loop {
        if receive_newest(&ports.joint_cmd, &mut cmd).unwrap() && cmd.fault_flags & Fault::Stale.bit() != 0 {
            return Ok(last.elapsed());
        }
        if last.elapsed() > Duration::from_secs(2) {
            return Err("no damping command after the link went silent".into());
        }
        std::thread::sleep(Duration::from_micros(200));
    }
}

#[test]
fn a_silent_link_is_damped_within_three_periods_in_both_wake_modes() {
    let dir = tempfile::tempdir().unwrap();
    models(dir.path());
    for wake in ["event", "busy-poll"] {
        let p = prefix(&format!("stale-{wake}"));
        let ctl = controller(dir.path(), &p, &["--wake", wake]);
        std::thread::sleep(Duration::from_millis(300));
        let t = time_to_damping(&p);
        let ctl = terminate(ctl);
        assert!(ctl.status.success(), "{}", String::from_utf8_lossy(&ctl.stderr));
        let t = t.unwrap_or_else(|e| panic!("{wake}: {e}"));
        eprintln!("{wake}: damping {t:?} after the last state");
        // The rule: stale 3 periods (60 ms) after the last state; the slack
        // is the robot side's own polling and scheduling.
        assert!(t >= Duration::from_millis(55), "{wake}: damped after {t:?}, before the link was stale");
        assert!(t <= Duration::from_millis(75), "{wake}: damped {t:?} after the last state (rule: 60 ms)");
    }
}

#[test]
fn a_peer_that_created_the_services_with_iceoryx2_defaults_gets_the_settings_in_the_error() {
    use iceoryx2::prelude::*;
    let p = prefix("defaults");
    let node = scoop_toss::ipc::node("defaults-test").unwrap();
    let names = scoop_toss::messages::ServiceNames::new(&p);
    let name = ServiceName::new(&names.state).unwrap();
    let _svc = node.service_builder(&name).publish_subscribe::<scoop_toss::messages::RobotStateMsg>().create().unwrap();
    let dir = tempfile::tempdir().unwrap();
    models(dir.path());
    let out = wait_with_timeout(controller(dir.path(), &p, &["--max-ticks", "5"]), 30);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("scoop_toss::RobotStateMsg/v1"), "the versioned type name: {err}");
    assert!(err.contains("other settings") && err.contains("history 1"), "the settings to use: {err}");
    assert!(!err.contains("another type name or layout"), "not a layout problem: {err}");
}

#[test]
fn the_controller_says_it_is_ready_with_a_telemetry_sample_of_sequence_zero() {
    use scoop_toss::ipc::{node, open_pubsub, receive_newest};
    use scoop_toss::messages::{ServiceNames, TelemetryMsg};
    let dir = tempfile::tempdir().unwrap();
    models(dir.path());
    let p = prefix("ready");
    let ctl = controller(dir.path(), &p, &[]);
    // A robot side that subscribes after the controller started still gets
    // the ready sample (history 1).
    std::thread::sleep(Duration::from_millis(500));
    let n = node("ready-test").unwrap();
    let sub = open_pubsub::<TelemetryMsg>(&n, &ServiceNames::new(&p).telemetry)
        .unwrap()
        .subscriber_builder()
        .create()
        .unwrap();
    let mut t = TelemetryMsg { sequence: u64::MAX, ..TelemetryMsg::ZERO };
    let t0 = std::time::Instant::now();
    let mut got = false;
    // No assert before the controller is stopped: a panic would leave it running.
    while !got && t0.elapsed() < Duration::from_secs(10) {
        got = receive_newest(&sub, &mut t).unwrap_or(false);
        std::thread::sleep(Duration::from_millis(10));
    }
    let ctl = terminate(ctl);
    assert!(got, "no ready sample");
    assert!(ctl.status.success(), "{}", String::from_utf8_lossy(&ctl.stderr));
    assert_eq!((t.sequence, t.ticks), (0, 0), "the ready sample");
}
