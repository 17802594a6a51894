//! `scoop-standin`: a stand-in robot for the controller, over the same
//! iceoryx2 services a simulator or hardware bridge uses.
//!
//! Each tick it publishes a state, waits for the command answering it and
//! moves its joints toward the targets (first-order lag, no physics). It
//! measures the round trip (state published -> command received) and prints
//! the percentiles. If the controller dies it keeps publishing and re-pairs
//! when a controller answers again. Used by the integration tests and the
//! latency benchmark; also a minimal example for a hardware bridge.

use std::process::ExitCode;
use std::time::{Duration, Instant};

use clap::{Parser, ValueEnum};
use scoop_toss::controller::telemetry::LatencyHistogram;
use scoop_toss::ipc::{RobotPorts, publish, receive_newest, wait_event};
use scoop_toss::messages::{JointCmdMsg, ObjectEntry, ObjectsMsg, RobotStateMsg, ServiceNames, status};
use scoop_toss::observation::RobotState;

#[derive(Clone, Copy, ValueEnum, PartialEq, Eq)]
enum WakeArg {
    /// Spin on the command subscriber.
    BusyPoll,
    /// Sleep on the cmd_ready event.
    Event,
}

/// A stand-in robot that answers the controller over iceoryx2.
#[derive(Parser)]
#[command(version, about)]
struct Cli {
    /// Service name prefix.
    #[arg(long, default_value = "scoop")]
    prefix: String,
    /// Ticks to run (0: until killed).
    #[arg(long, default_value_t = 0)]
    ticks: u64,
    /// How to wait for the command.
    #[arg(long, value_enum, default_value_t = WakeArg::Event)]
    wake: WakeArg,
    /// Give up waiting for a command after this many ms and publish the
    /// next state anyway (the controller may be dead).
    #[arg(long, default_value_t = 20)]
    timeout_ms: u64,
    /// Sleep this many ms between ticks (0: as fast as the controller answers).
    #[arg(long, default_value_t = 0)]
    period_ms: u64,
    /// Print one line per received command: `cmd <state_seq> <mode> <expert> <faults> <q...>`.
    #[arg(long)]
    trace: bool,
    /// Publish NaN joint positions from this tick on (fault injection).
    #[arg(long)]
    nan_from: Option<u64>,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(&cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("scoop-standin: error: {e}");
            ExitCode::FAILURE
        }
    }
}

fn run(cli: &Cli) -> anyhow::Result<()> {
    scoop_toss::ipc::cleanup_dead_nodes();
    let ports = RobotPorts::open("scoop-standin", &ServiceNames::new(&cli.prefix))?;
    let mut objects = ObjectsMsg::EMPTY;
    objects.count = 3;
    objects.objects[0] = ObjectEntry { position: [1.2, 0.4, -0.28], collected: 0 };
    objects.objects[1] = ObjectEntry { position: [-2.0, 1.0, -0.28], collected: 0 };
    objects.objects[2] = ObjectEntry { position: [0.5, -3.0, -0.28], collected: 0 };
    let mut robot = RobotState::standing();
    let mut cmd = JointCmdMsg::ZERO;
    let mut rtt = LatencyHistogram::default();
    let (mut answered, mut unanswered) = (0u64, 0u64);
    let timeout = Duration::from_millis(cli.timeout_ms);
    let start = Instant::now();
    let mut seq = 0u64;
    while cli.ticks == 0 || seq < cli.ticks {
        seq += 1;
        let mut state = RobotStateMsg::from_state(seq, start.elapsed().as_nanos() as u64, &robot, status::SIMULATED);
        if cli.nan_from.is_some_and(|t| seq >= t) {
            state.q[0] = f32::NAN;
        }
        publish(&ports.objects, objects)?;
        let t0 = Instant::now();
        ports.publish_state(state)?;
        let mut got = false;
        while t0.elapsed() < timeout {
            if cli.wake == WakeArg::Event && !wait_event(&ports.cmd_ready, timeout.saturating_sub(t0.elapsed()))? {
                continue;
            }
            if receive_newest(&ports.joint_cmd, &mut cmd)? && cmd.state_sequence == seq {
                got = true;
                break;
            }
        }
        if got {
            rtt.record(t0.elapsed().as_nanos() as u64);
            answered += 1;
            // A first-order lag toward the targets: enough for the
            // controller to see its commands take effect.
            for j in 0..12 {
                let q = robot.q[j];
                let target = cmd.q_target[j];
                let next = if cmd.kp[j] > 0.0 { q + 0.5 * (target - q) } else { q };
                robot.dq[j] = (next - q) / 0.02;
                robot.q[j] = next;
            }
            if cli.trace {
                let q: Vec<String> = cmd.q_target.iter().map(|v| format!("{v:.5}")).collect();
                println!("cmd {} {} {} {} {}", cmd.state_sequence, cmd.mode, cmd.expert, cmd.fault_flags, q.join(" "));
            }
        } else {
            unanswered += 1;
        }
        if cli.period_ms > 0 {
            std::thread::sleep(Duration::from_millis(cli.period_ms));
        }
    }
    println!(
        "standin: ticks {seq}, answered {answered}, unanswered {unanswered}, round trip p50 {} ns, p99 {} ns, p99.9 {} ns, max {} ns",
        rtt.quantile(0.5),
        rtt.quantile(0.99),
        rtt.quantile(0.999),
        rtt.max()
    );
    Ok(())
}
