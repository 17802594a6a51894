//! The controller process's loop around [`super::Controller::tick`]: wait
//! for a state (lockstep) or a deadline (free-run), tick, publish the
//! command. Nothing in here allocates once the loop runs.
//!
//! The rule: only the robot link (the state and command ports) and the
//! safety rules decide what the loop does. Recording and status lines go to
//! side threads ([`super::side`]) through bounded lock-free queues; a failed
//! receive on `robot/objects` or `robot/teleop` keeps their last values and
//! a failed telemetry publish loses that sample. Each of these is counted,
//! reported once on stderr and flagged in telemetry's `io_status`, and the
//! loop goes on controlling the robot.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use super::recorder::{Header, Record, Recorder};
use super::side::{Side, SideReport, StatusLine, io_status};
use super::telemetry::LatencyHistogram;
use super::{Controller, Fault, STALE_TICKS, TickInput};
use crate::ipc::{ControllerPorts, IpcError, publish, receive_newest, wait_event};
use crate::messages::{ObjectsMsg, RobotStateMsg, ServiceNames, TelemetryMsg, TeleopMsg, status};
use crate::robot::CONTROL_DT;
use iceoryx2::port::update_connections::UpdateConnections;

/// How the loop is clocked.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum Sync {
    /// Tick on every new state (simulator pairing): the command answers it.
    Lockstep,
    /// Tick on absolute 50 Hz deadlines with the newest state (robot).
    FreeRun,
}

/// How the lockstep loop waits for a state.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum Wake {
    /// Spin on the subscriber: lowest latency, burns a core.
    BusyPoll,
    /// Sleep on the `state_ready` event.
    Event,
}

/// Optional real-time setup of the process.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RealTime {
    /// `mlockall(MCL_CURRENT | MCL_FUTURE)`: no page faults in the loop.
    pub lock_memory: bool,
    /// SCHED_FIFO at this priority (1-99).
    pub fifo_priority: Option<i32>,
    /// Pin the process to this CPU.
    pub cpu: Option<usize>,
    /// Hold `/dev/cpu_dma_latency` at this many microseconds (0: keep the
    /// CPUs out of deep idle states, as cyclictest does): an idle machine's
    /// wake-up from a sleeping CPU costs far more than the tick itself.
    pub cpu_dma_latency_us: Option<i32>,
}

/// What [`setup_realtime`] holds for the process's lifetime (the
/// `/dev/cpu_dma_latency` request lasts while its file stays open).
#[derive(Debug, Default)]
pub struct RealTimeGuard {
    _cpu_dma_latency: Option<std::fs::File>,
}

/// Everything the loop needs besides the controller.
#[derive(Clone, Debug)]
pub struct LoopConfig {
    /// Service names.
    pub names: ServiceNames,
    /// iceoryx2 node name.
    pub node_name: String,
    /// Clocking.
    pub sync: Sync,
    /// Lockstep wake-up.
    pub wake: Wake,
    /// Flight recording file and its header.
    pub record: Option<(PathBuf, Header)>,
    /// Stop after this many ticks (tests, benchmarks).
    pub max_ticks: Option<u64>,
    /// Publish telemetry every this many ticks.
    pub telemetry_every: u64,
    /// Print a status line every this many ticks (0: never).
    pub print_every: u64,
    /// Called on the loop's thread after each tick's command is out, with
    /// the tick count (tests: counting allocations from a given tick on).
    pub on_tick: Option<fn(u64)>,
}

/// What a run did.
#[derive(Clone, Debug)]
pub struct Summary {
    /// Ticks run.
    pub ticks: u64,
    /// Tick latency histogram (state in hand -> command published).
    pub latency: LatencyHistogram,
    /// Free-run deadlines missed.
    pub deadline_misses: u64,
    /// Faults by kind.
    pub faults: [u64; 6],
    /// Expert switches.
    pub expert_switches: u64,
    /// The side threads' account (recording written, dropped, its error).
    pub side: SideReport,
    /// Failed receives on `robot/objects` / `robot/teleop`.
    pub input_failures: u64,
    /// Failed telemetry publishes.
    pub telemetry_failures: u64,
}

/// Applies [`RealTime`]; returns one line per setting saying what the OS
/// did, and the guard to keep while the loop runs. Refusals (no privilege,
/// no such CPU, no such device) are reported, not fatal.
pub fn setup_realtime(rt: &RealTime) -> (Vec<String>, RealTimeGuard) {
    let mut report = Vec::new();
    let mut guard = RealTimeGuard::default();
    if let Some(us) = rt.cpu_dma_latency_us {
        use std::io::Write;
        let held = std::fs::OpenOptions::new()
            .write(true)
            .open("/dev/cpu_dma_latency")
            .and_then(|mut f| f.write_all(&us.to_ne_bytes()).map(|()| f));
        report.push(match held {
            Ok(f) => {
                guard._cpu_dma_latency = Some(f);
                format!("/dev/cpu_dma_latency {us} us: held")
            }
            Err(e) => format!("/dev/cpu_dma_latency {us} us: refused ({e}), continuing"),
        });
    }
    let os_err = || std::io::Error::last_os_error();
    if rt.lock_memory {
        // SAFETY: plain syscall with constant flags.
        let r = unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) };
        report.push(if r == 0 {
            "mlockall: ok".into()
        } else {
            format!("mlockall: refused ({}), continuing", os_err())
        });
    }
    if let Some(prio) = rt.fifo_priority {
        let param = libc::sched_param { sched_priority: prio };
        // SAFETY: valid pointer to an initialized sched_param.
        let r = unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) };
        report.push(if r == 0 {
            format!("SCHED_FIFO priority {prio}: ok")
        } else {
            format!("SCHED_FIFO priority {prio}: refused ({}), continuing with the default scheduler", os_err())
        });
    }
    if let Some(cpu) = rt.cpu {
        // SAFETY: cpu_set_t is plain data; CPU_SET indexes within its size
        // (checked against CPU_SETSIZE first).
        let r = unsafe {
            let mut set: libc::cpu_set_t = core::mem::zeroed();
            if cpu >= libc::CPU_SETSIZE as usize {
                -1
            } else {
                libc::CPU_SET(cpu, &mut set);
                libc::sched_setaffinity(0, core::mem::size_of::<libc::cpu_set_t>(), &set)
            }
        };
        report.push(if r == 0 {
            format!("CPU affinity {cpu}: ok")
        } else {
            format!("CPU affinity {cpu}: refused, continuing")
        });
    }
    (report, guard)
}

/// Absolute-deadline sleep on CLOCK_MONOTONIC (no drift, unlike sleep(20 ms)).
struct Deadline {
    next: libc::timespec,
    period_ns: i64,
}

impl Deadline {
    fn now() -> libc::timespec {
        let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
        // SAFETY: valid out-pointer.
        unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
        ts
    }

    fn ns(ts: &libc::timespec) -> i64 {
        ts.tv_sec * 1_000_000_000 + ts.tv_nsec
    }

    fn start(period: Duration) -> Self {
        let mut d = Self { next: Self::now(), period_ns: period.as_nanos() as i64 };
        d.advance();
        d
    }

    fn advance(&mut self) {
        let t = Self::ns(&self.next) + self.period_ns;
        self.next = libc::timespec { tv_sec: t / 1_000_000_000, tv_nsec: t % 1_000_000_000 };
    }

    fn sleep(&self) {
        // SAFETY: valid timespec; EINTR just wakes us early (loop re-checks).
        unsafe { libc::clock_nanosleep(libc::CLOCK_MONOTONIC, libc::TIMER_ABSTIME, &self.next, core::ptr::null_mut()) };
    }

    /// Moves to the next deadline; returns how many were missed.
    fn next_after_tick(&mut self) -> u64 {
        self.advance();
        let now = Self::ns(&Self::now());
        let mut missed = 0;
        while Self::ns(&self.next) < now {
            self.advance();
            missed += 1;
        }
        missed
    }
}

/// Runs the loop until a signal, `max_ticks`, or an IPC error.
pub fn run(controller: &mut Controller, cfg: &LoopConfig) -> Result<Summary, IpcError> {
    let stop = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        let _ = signal_hook::flag::register(sig, Arc::clone(&stop));
    }
    crate::ipc::cleanup_dead_nodes();
    let ports = ControllerPorts::open(&cfg.node_name, &cfg.names)?;
    // The ready signal of the handshake: one telemetry sample with sequence
    // 0 once every port is open (history 1 keeps it for a robot side that
    // subscribes later).
    publish(&ports.telemetry, TelemetryMsg { mode: controller.mode().code(), ..TelemetryMsg::ZERO })?;
    let recorder = match &cfg.record {
        Some((path, header)) => Some(
            Recorder::create(path, header)
                .map_err(|e| IpcError::Transfer(format!("cannot create recording {}: {e}", path.display())))?,
        ),
        None => None,
    };
    let mut side =
        Side::start(recorder).map_err(|e| IpcError::Transfer(format!("cannot start the side threads: {e}")))?;
    let (mut input_failures, mut telemetry_failures) = (0u64, 0u64);

    let mut state = RobotStateMsg::ZERO;
    let mut objects = ObjectsMsg::EMPTY;
    let mut teleop = TeleopMsg::IDLE;
    let mut latency = LatencyHistogram::default();
    let mut window = LatencyHistogram::default(); // since the last status line
    let mut tele_window = LatencyHistogram::default(); // since the last telemetry sample
    let mut deadline_misses = 0u64;
    let mut deadline = Deadline::start(Duration::from_secs_f32(CONTROL_DT));
    let period = Duration::from_secs_f32(CONTROL_DT);
    let mut telemetry_seq = 0u64;
    let mut ticks = 0u64;
    // Lockstep: when the last state came; the link is stale STALE_TICKS
    // periods after it.
    let mut last_state_at = Instant::now();
    let stale_after = period * STALE_TICKS;
    let mut last_print = Instant::now();

    while !stop.load(Ordering::Relaxed) && cfg.max_ticks.is_none_or(|m| ticks < m) {
        // Wait for the next tick's reason to run. Lockstep waits one period
        // at most, and no longer than the moment the link turns stale, so
        // the damping command goes out on time.
        let wait = match last_state_at.checked_add(stale_after).and_then(|t| t.checked_duration_since(Instant::now())) {
            Some(left) if state.sequence != 0 && !left.is_zero() => left.min(period),
            _ => period,
        };
        let got_state = match cfg.sync {
            Sync::FreeRun => {
                deadline.sleep();
                receive_newest(&ports.state, &mut state)?
            }
            Sync::Lockstep => match cfg.wake {
                Wake::BusyPoll => {
                    let t0 = Instant::now();
                    let mut got = false;
                    // Spin, but tick anyway after the wait without a state,
                    // so a dead peer is detected as stale.
                    while !got && t0.elapsed() < wait && !stop.load(Ordering::Relaxed) {
                        got = receive_newest(&ports.state, &mut state)?;
                        if !got {
                            core::hint::spin_loop();
                        }
                    }
                    got
                }
                Wake::Event => {
                    let mut got = receive_newest(&ports.state, &mut state)?;
                    if !got {
                        wait_event(&ports.state_ready, wait)?;
                        got = receive_newest(&ports.state, &mut state)?;
                    }
                    got
                }
            },
        };
        if stop.load(Ordering::Relaxed) {
            break;
        }
        // Lockstep ticks once per state, so a run is deterministic whatever
        // the timing. A silent link ticks once STALE_TICKS periods have
        // passed since the last state, and every period after, with the last
        // state marked stale (damping at once).
        let mut input_state = state;
        if cfg.sync == Sync::Lockstep {
            if got_state {
                last_state_at = Instant::now();
            } else {
                if state.sequence == 0 {
                    // Until a robot side talks, deliver the ready sample to
                    // telemetry subscribers that arrived since (iceoryx2
                    // hands history over on a publisher's update).
                    let _ = ports.telemetry.update_connections();
                    continue;
                }
                if last_state_at.elapsed() < stale_after {
                    continue;
                }
                input_state.status |= status::STALE_LINK;
            }
        }
        let t_in = Instant::now();
        // Auxiliary inputs: a failed receive keeps the last value.
        let inputs_ok =
            receive_newest(&ports.objects, &mut objects).is_ok() & receive_newest(&ports.teleop, &mut teleop).is_ok();
        if !inputs_ok {
            if input_failures == 0 {
                side.notice(
                    "robot/objects or robot/teleop: receive failed; keeping the last values, the controller goes on",
                );
            }
            input_failures += 1;
            side.flag(io_status::INPUT_FAILED);
        }
        let cmd = controller.tick(&TickInput { state: &input_state, objects: &objects, teleop: &teleop });
        publish(&ports.joint_cmd, cmd)?;
        // The notify is a system call (~5-10 us); a busy-polling peer does
        // not need it.
        if cfg.wake == Wake::Event {
            let _ = ports.cmd_ready.notify();
        }
        let ns = t_in.elapsed().as_nanos() as u64;
        if got_state || cfg.sync == Sync::FreeRun {
            latency.record(ns);
            window.record(ns);
            tele_window.record(ns);
        }
        ticks += 1;
        side.record(Record { tick: ticks, state: input_state, objects, teleop, cmd, latency_ns: ns });
        if cfg.sync == Sync::FreeRun {
            deadline_misses += deadline.next_after_tick();
        }
        if cfg.telemetry_every > 0 && ticks.is_multiple_of(cfg.telemetry_every) {
            telemetry_seq += 1;
            let c = controller.counters();
            let msg = TelemetryMsg {
                sequence: telemetry_seq,
                ticks,
                latency_p50_ns: tele_window.quantile(0.5),
                latency_p99_ns: tele_window.quantile(0.99),
                latency_max_ns: tele_window.max(),
                deadline_misses,
                expert_switches: c.expert_switches,
                faults: c.faults,
                mode: controller.mode().code(),
                expert: controller.expert().map_or(255, |e| e as u8),
                io_status: side.io_status(),
                _pad: 0,
                records_dropped: side.records_dropped().min(u32::MAX as u64) as u32,
            };
            if publish(&ports.telemetry, msg).is_err() {
                if telemetry_failures == 0 {
                    side.notice("robot/telemetry: publish failed; the controller goes on");
                }
                telemetry_failures += 1;
                side.flag(io_status::TELEMETRY_FAILED);
            }
            tele_window.clear();
        }
        if cfg.print_every > 0 && ticks.is_multiple_of(cfg.print_every) {
            let c = controller.counters();
            side.status(StatusLine {
                ticks,
                mode: controller.mode().name(),
                expert: controller.expert().map_or("-", |e| e.name()),
                p50_ns: window.quantile(0.5),
                p99_ns: window.quantile(0.99),
                max_ns: window.max(),
                deadline_misses,
                faults: c.faults.iter().sum(),
                expert_switches: c.expert_switches,
                window_s: last_print.elapsed().as_secs_f32(),
            });
            window.clear();
            last_print = Instant::now();
        }
        if let Some(f) = cfg.on_tick {
            f(ticks);
        }
    }
    let side = side.finish(Duration::from_secs(2));
    let c = controller.counters();
    Ok(Summary {
        ticks,
        latency,
        deadline_misses,
        faults: c.faults,
        expert_switches: c.expert_switches,
        side,
        input_failures,
        telemetry_failures,
    })
}

/// One line per fault kind that occurred.
pub fn fault_report(faults: &[u64; 6]) -> String {
    let parts: Vec<String> = Fault::ALL
        .iter()
        .filter(|f| faults[**f as usize] > 0)
        .map(|f| format!("{} x{}", f.name(), faults[*f as usize]))
        .collect();
    if parts.is_empty() { "none".into() } else { parts.join(", ") }
}
