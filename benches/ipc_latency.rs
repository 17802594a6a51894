//! Round-trip latency robot -> controller -> robot: a state published, the
//! command answering it received. Through the real `scoop-controller`
//! process (int8 and f32 models) over iceoryx2, busy-poll and event-wake,
//! and beside it the same controller tick behind a UDP loopback socket
//! (blocking and spinning), plus bare echoes without inference.
//!
//! ```text
//! cargo bench --bench ipc_latency
//! ```
//!
//! This bench process is the robot side. Models are untrained (random
//! weights of the real shapes): latency does not depend on the values.

use std::net::UdpSocket;
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use scoop_toss::controller::recorder::bytes_of;
use scoop_toss::controller::{Controller, ControllerConfig, TickInput};
use scoop_toss::ipc::{RobotPorts, publish, receive_newest, wait_event};
use scoop_toss::messages::{JointCmdMsg, ObjectEntry, ObjectsMsg, RobotStateMsg, ServiceNames, TeleopMsg};
use scoop_toss::mlp::DenseMlp;
use scoop_toss::mlp::int8::QuantizedMlp;
use scoop_toss::model::{Model, ModelMeta, Role, Weights};
use scoop_toss::observation::RobotState;
use scoop_toss::policy::{HierarchicalPolicy, Precision};

const TICKS: u64 = 20_000;
const WARMUP: u64 = 300; // the stand-up (100 ticks) and then some

fn model(role: Role, int8: bool) -> Model {
    let net = DenseMlp::random(&role.dims(), role as u64 + 1);
    let weights = if int8 { Weights::Int8(QuantizedMlp::quantize(&net)) } else { Weights::F32(net) };
    Model { meta: ModelMeta::contract(role, "bench: random init"), weights }
}

fn write_models(dir: &Path) {
    for int8 in [false, true] {
        let p = if int8 { Precision::Int8 } else { Precision::F32 };
        for role in [Role::Meta, Role::Approach, Role::ScoopToss] {
            model(role, int8).save(dir.join(p.file_name(role))).unwrap();
        }
    }
}

fn objects() -> ObjectsMsg {
    let mut o = ObjectsMsg::EMPTY;
    o.count = 1;
    o.objects[0] = ObjectEntry { position: [1.0, 0.3, -0.28], collected: 0 };
    o
}

fn percentiles(mut ns: Vec<u64>) -> [f64; 4] {
    ns.sort_unstable();
    let at = |q: f64| ns[((ns.len() - 1) as f64 * q) as usize] as f64 / 1e3;
    [at(0.5), at(0.99), at(0.999), *ns.last().unwrap() as f64 / 1e3]
}

/// Prints one table row and keeps the samples in `kept` (for the
/// histogram plot at the end).
fn row(kept: &mut Vec<(String, Vec<u64>)>, case: &str, ns: Vec<u64>, note: &str) {
    kept.push((case.to_string(), ns.clone()));
    let p = percentiles(ns);
    println!("| {case} | {:.1} | {:.1} | {:.1} | {:.1} | {note} |", p[0], p[1], p[2], p[3]);
}

/// How the robot side waits for the command.
#[derive(Clone, Copy, PartialEq, Eq)]
enum RobotWait {
    /// Spin on the subscriber.
    Spin,
    /// Sleep on the cmd_ready event.
    Event,
    /// Spin up to 50 us (the controller usually answers by then), then sleep
    /// on the event: one process wake-up per round trip instead of two.
    SpinThenEvent,
}

/// The robot side of one iceoryx2 run against whatever answers `prefix`.
/// `busy`: the peer spins too, so no event is notified.
fn iceoryx_round_trips(prefix: &str, busy: bool, wait: RobotWait) -> Vec<u64> {
    let ports = RobotPorts::open("bench-robot", &ServiceNames::new(prefix)).unwrap();
    let objects = objects();
    let mut cmd = JointCmdMsg::ZERO;
    let mut out = Vec::with_capacity(TICKS as usize);
    let state = RobotState::standing();
    let deadline = Instant::now() + Duration::from_secs(120);
    for seq in 1..=TICKS + WARMUP {
        publish(&ports.objects, objects).unwrap();
        let msg = RobotStateMsg::from_state(seq, 0, &state, 0);
        let t0 = Instant::now();
        if busy {
            publish(&ports.state, msg).unwrap();
        } else {
            ports.publish_state(msg).unwrap();
        }
        loop {
            let sleep = match wait {
                RobotWait::Spin => false,
                RobotWait::Event => true,
                RobotWait::SpinThenEvent => t0.elapsed() > Duration::from_micros(50),
            };
            if sleep {
                wait_event(&ports.cmd_ready, Duration::from_millis(100)).unwrap();
            }
            if receive_newest(&ports.joint_cmd, &mut cmd).unwrap() && cmd.state_sequence == seq {
                break;
            }
            assert!(Instant::now() < deadline, "no answer to state {seq}");
        }
        if seq > WARMUP {
            out.push(t0.elapsed().as_nanos() as u64);
        }
    }
    out
}

fn spawn_controller(dir: &Path, prefix: &str, precision: &str, wake: &str) -> Child {
    spawn_controller_with(dir, prefix, precision, wake, &[])
}

fn spawn_controller_with(dir: &Path, prefix: &str, precision: &str, wake: &str, extra: &[&str]) -> Child {
    Command::new(env!("CARGO_BIN_EXE_scoop-controller"))
        .args(["run", "--print-every", "0", "--precision", precision, "--wake", wake, "--prefix", prefix, "--models"])
        .arg(dir)
        .args(extra)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap()
}

fn stop(mut child: Child) {
    // SAFETY: kill(2) on our own child.
    unsafe { libc::kill(child.id() as i32, libc::SIGTERM) };
    let _ = child.wait();
}

/// Echo over iceoryx2 in a thread: the bare transport, no controller.
fn iceoryx_echo(prefix: String, busy: bool) -> std::thread::JoinHandle<()> {
    std::thread::spawn(move || {
        let p = scoop_toss::ipc::ControllerPorts::open("bench-echo", &ServiceNames::new(&prefix)).unwrap();
        let mut s = RobotStateMsg::ZERO;
        let mut n = 0;
        while n < TICKS + WARMUP {
            if !busy {
                wait_event(&p.state_ready, Duration::from_millis(100)).unwrap();
            }
            if receive_newest(&p.state, &mut s).unwrap() {
                let cmd = JointCmdMsg { state_sequence: s.sequence, ..JointCmdMsg::ZERO };
                publish(&p.joint_cmd, cmd).unwrap();
                if !busy {
                    p.cmd_ready.notify().unwrap();
                }
                n += 1;
            }
        }
    })
}

/// The controller tick behind a UDP socket, in a thread.
fn udp_peer(sock: UdpSocket, spin: bool, int8: bool, with_controller: bool) -> std::thread::JoinHandle<()> {
    std::thread::spawn(move || {
        let policy = HierarchicalPolicy::new(
            &model(Role::Meta, int8),
            &model(Role::Approach, int8),
            &model(Role::ScoopToss, int8),
        )
        .unwrap();
        let mut c = Controller::new(policy, ControllerConfig::default());
        sock.set_nonblocking(spin).unwrap();
        let objects = objects();
        let mut buf = [0u8; 512];
        let mut n = 0;
        while n < TICKS + WARMUP {
            let Ok((len, from)) = sock.recv_from(&mut buf) else { continue };
            assert_eq!(len, size_of::<RobotStateMsg>());
            // SAFETY: RobotStateMsg is plain data; the length was checked.
            let s: RobotStateMsg = unsafe { core::ptr::read_unaligned(buf.as_ptr().cast()) };
            let cmd = if with_controller {
                c.tick(&TickInput { state: &s, objects: &objects, teleop: &TeleopMsg::IDLE })
            } else {
                JointCmdMsg { state_sequence: s.sequence, ..JointCmdMsg::ZERO }
            };
            sock.send_to(bytes_of(&cmd), from).unwrap();
            n += 1;
        }
    })
}

fn udp_round_trips(spin: bool, int8: bool, with_controller: bool) -> Vec<u64> {
    let peer = UdpSocket::bind("127.0.0.1:0").unwrap();
    let addr = peer.local_addr().unwrap();
    let handle = udp_peer(peer, spin, int8, with_controller);
    let sock = UdpSocket::bind("127.0.0.1:0").unwrap();
    sock.connect(addr).unwrap();
    sock.set_nonblocking(spin).unwrap();
    let state = RobotState::standing();
    let mut buf = [0u8; 512];
    let mut out = Vec::with_capacity(TICKS as usize);
    for seq in 1..=TICKS + WARMUP {
        let msg = RobotStateMsg::from_state(seq, 0, &state, 0);
        let t0 = Instant::now();
        sock.send(bytes_of(&msg)).unwrap();
        loop {
            if let Ok(len) = sock.recv(&mut buf) {
                assert_eq!(len, size_of::<JointCmdMsg>());
                break;
            }
        }
        if seq > WARMUP {
            out.push(t0.elapsed().as_nanos() as u64);
        }
    }
    handle.join().unwrap();
    out
}

fn main() {
    let dir = tempfile::tempdir().unwrap();
    write_models(dir.path());
    let pid = std::process::id();
    println!("# Round trip state -> command, {TICKS} ticks each, microseconds\n");
    println!("| case | p50 | p99 | p99.9 | max | what answers |");
    println!("|---|---:|---:|---:|---:|---|");
    let mut kept = Vec::new();
    for (precision, wake, robot) in [
        ("int8", "busy-poll", RobotWait::Spin),
        ("f32", "busy-poll", RobotWait::Spin),
        ("int8", "event", RobotWait::Event),
        ("f32", "event", RobotWait::Event),
        ("int8", "event", RobotWait::SpinThenEvent),
    ] {
        let prefix = format!("scoopbench/{pid}-{precision}-{wake}-{}", robot as u8);
        let ctl = spawn_controller(dir.path(), &prefix, precision, wake);
        std::thread::sleep(Duration::from_millis(300));
        let ns = iceoryx_round_trips(&prefix, wake == "busy-poll", robot);
        stop(ctl);
        let how = if robot == RobotWait::SpinThenEvent { "robot spins 50 us, then sleeps" } else { "" };
        row(
            &mut kept,
            &format!(
                "iceoryx2 {}, controller {precision}",
                if robot == RobotWait::SpinThenEvent { "spin-then-event" } else { wake }
            ),
            ns,
            &format!("scoop-controller process (full tick) {how}"),
        );
    }
    // The event wake-up on an idle machine, against a busy core beside it
    // (deep CPU idle states), with the CPUs held awake, and with the
    // recording on: to a file, and to a writer that never drains (a FIFO
    // nobody reads: the recorder thread blocks, the loop must not).
    let fifo = dir.path().join("stalled.fifo");
    let fifo_ok = std::ffi::CString::new(fifo.to_str().unwrap())
        // SAFETY: a valid NUL-terminated path.
        .map(|c| unsafe { libc::mkfifo(c.as_ptr(), 0o600) } == 0)
        .unwrap_or(false);
    // The read end, opened non-blocking and never read (so the controller's
    // open for writing does not wait for a reader).
    let _reader = fifo_ok.then(|| {
        use std::os::unix::fs::OpenOptionsExt;
        std::fs::OpenOptions::new().read(true).custom_flags(libc::O_NONBLOCK).open(&fifo).unwrap()
    });
    let rec = dir.path().join("bench.rec");
    let rec_arg = rec.to_str().unwrap().to_string();
    let fifo_arg = fifo.to_str().unwrap().to_string();
    let mut cases: Vec<(&str, Vec<&str>, bool)> = vec![
        ("a busy core beside it", vec![], true),
        ("--cpu-dma-latency 0", vec!["--cpu-dma-latency", "0"], false),
        ("recording to a file", vec!["--record", rec_arg.as_str()], false),
    ];
    if fifo_ok {
        cases.push(("recording to a stalled writer", vec!["--record", fifo_arg.as_str()], false));
    }
    for (what, extra, spin_beside) in cases {
        let prefix = format!("scoopbench/{pid}-side-{}", kept.len());
        let ctl = spawn_controller_with(dir.path(), &prefix, "int8", "event", &extra);
        std::thread::sleep(Duration::from_millis(300));
        let stop_spin = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
        let spinner = spin_beside.then(|| {
            let s = std::sync::Arc::clone(&stop_spin);
            std::thread::spawn(move || {
                while !s.load(std::sync::atomic::Ordering::Relaxed) {
                    core::hint::spin_loop();
                }
            })
        });
        let ns = iceoryx_round_trips(&prefix, false, RobotWait::Event);
        stop_spin.store(true, std::sync::atomic::Ordering::Relaxed);
        if let Some(h) = spinner {
            h.join().unwrap();
        }
        stop(ctl);
        row(&mut kept, &format!("iceoryx2 event, controller int8, {what}"), ns, "scoop-controller process (full tick)");
    }
    for busy in [true, false] {
        let prefix = format!("scoopbench/{pid}-echo-{busy}");
        let h = iceoryx_echo(prefix.clone(), busy);
        std::thread::sleep(Duration::from_millis(100));
        let ns = iceoryx_round_trips(&prefix, busy, if busy { RobotWait::Spin } else { RobotWait::Event });
        h.join().unwrap();
        row(
            &mut kept,
            &format!("iceoryx2 {}, bare echo", if busy { "busy-poll" } else { "event" }),
            ns,
            "echo thread, no inference",
        );
    }
    for (spin, int8) in [(true, true), (false, true), (false, false)] {
        let ns = udp_round_trips(spin, int8, true);
        let kind = if spin { "spin" } else { "blocking" };
        row(
            &mut kept,
            &format!("UDP loopback {kind}, controller {}", if int8 { "int8" } else { "f32" }),
            ns,
            "controller tick in a thread",
        );
    }
    for spin in [true, false] {
        let ns = udp_round_trips(spin, true, false);
        row(
            &mut kept,
            &format!("UDP loopback {}, bare echo", if spin { "spin" } else { "blocking" }),
            ns,
            "echo thread",
        );
    }
    let plot = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("ipc_latency.svg");
    // The controller cases; the bare echoes stay in the table.
    let series: Vec<(String, Vec<(f64, f64)>)> = kept
        .iter()
        .filter(|(c, _)| c.contains("controller"))
        .map(|(c, ns)| (c.clone(), scoop_toss::plot::log_bins(ns)))
        .collect();
    let named: Vec<(&str, Vec<(f64, f64)>)> = series.iter().map(|(c, p)| (c.as_str(), p.clone())).collect();
    let svg = scoop_toss::plot::latency_histogram("round trip state -> command", &named);
    match std::fs::write(&plot, svg) {
        Ok(()) => println!("\nhistograms: {}", plot.display()),
        Err(e) => eprintln!("{}: {e}", plot.display()),
    }
}
