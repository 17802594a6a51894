//! `scoop-controller`: the onboard controller process.
//!
//! Loads the three model files, opens the iceoryx2 services and runs the
//! 50 Hz loop (lockstep with a simulator, or free-run on a robot) with the
//! safety state machine; `replay` re-runs a flight recording.

mod joystick;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand, ValueEnum};
use scoop_toss::controller::realtime::{self, LoopConfig, RealTime, Sync, Wake};
use scoop_toss::controller::recorder::{self, Header, bytes_of};
use scoop_toss::controller::{Controller, ControllerConfig, RunMode, Selector, TickInput};
use scoop_toss::messages::ServiceNames;
use scoop_toss::policy::{Expert, Precision};

/// The Scoop-and-Toss onboard controller.
#[derive(Parser)]
#[command(version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Clone, Copy, ValueEnum)]
enum ModeArg {
    /// The meta-policy picks approach or scoop_toss every tick.
    Auto,
    /// Joystick on robot/teleop: the stick steers the approach expert, the
    /// button collects the nearest object within 1 m.
    Teleop,
    /// Stand at the default pose.
    Hold,
    /// The approach expert only.
    Approach,
    /// The scoop_toss expert only.
    ScoopToss,
}

#[derive(clap::Args)]
struct ModelArgs {
    /// Directory with meta/approach/scoop_toss.{f32,int8}.safetensors.
    #[arg(long, default_value = scoop_toss::SHIPPED_MODELS)]
    models: PathBuf,
    /// Which files to load.
    #[arg(long, value_enum, default_value_t = Precision::Int8)]
    precision: Precision,
    /// What runs once the robot stands.
    #[arg(long, value_enum, default_value_t = ModeArg::Auto)]
    mode: ModeArg,
    /// Do not stand up by itself: wait for a mode request on robot/teleop
    /// (use on hardware).
    #[arg(long)]
    no_auto_start: bool,
    /// Who picks the expert in auto mode: the meta-policy network (the
    /// paper), or the hand-over selector (approach until the object lies at
    /// the ready point and the robot stands still, then scoop_toss).
    #[arg(long, value_enum, default_value_t = Selector::Meta)]
    selector: Selector,
}

#[derive(Subcommand)]
enum Command {
    /// Run the control loop.
    Run {
        #[command(flatten)]
        model: ModelArgs,
        /// Service name prefix (two robots or test runs on one machine use
        /// different prefixes).
        #[arg(long, default_value = "scoop")]
        prefix: String,
        /// Loop clocking.
        #[arg(long, value_enum, default_value_t = Sync::Lockstep)]
        sync: Sync,
        /// How lockstep waits for a state.
        #[arg(long, value_enum, default_value_t = Wake::Event)]
        wake: Wake,
        /// Record every tick's inputs and outputs to this file.
        #[arg(long)]
        record: Option<PathBuf>,
        /// Lock memory (mlockall).
        #[arg(long)]
        mlock: bool,
        /// Run SCHED_FIFO at this priority (1-99; needs privileges).
        #[arg(long, value_parser = clap::value_parser!(i32).range(1..=99))]
        rt_priority: Option<i32>,
        /// Pin to this CPU.
        #[arg(long)]
        cpu: Option<usize>,
        /// Hold /dev/cpu_dma_latency at this many microseconds while running
        /// (0: CPUs stay out of deep idle states, as cyclictest does; the
        /// event wake-up of an idle machine is much faster then).
        #[arg(long, value_name = "US", value_parser = clap::value_parser!(i32).range(0..))]
        cpu_dma_latency: Option<i32>,
        /// Stop after this many ticks.
        #[arg(long)]
        max_ticks: Option<u64>,
        /// Print a status line every this many ticks (0: never).
        #[arg(long, default_value_t = 250)]
        print_every: u64,
        /// At exit, write the tick-latency histogram as an SVG plot here.
        #[arg(long)]
        latency_plot: Option<PathBuf>,
    },
    /// Drive a controller in the joystick mode from the keyboard (or a
    /// script): the stick steers the approach expert, the scoop button
    /// collects the nearest object within 1 m.
    Joystick {
        /// Service name prefix of the controller to drive.
        #[arg(long, default_value = "scoop")]
        prefix: String,
        /// Scripted instead of the keyboard: this stick direction, `x,y`
        /// (base frame, x forward, y left).
        #[arg(long, value_parser = parse_stick, allow_hyphen_values = true)]
        stick: Option<[f32; 2]>,
        /// Scripted: hold the scoop button from this time on, s.
        #[arg(long, requires = "stick")]
        scoop_after: Option<f32>,
        /// Scripted: run this long, s.
        #[arg(long, default_value_t = 10.0, requires = "stick")]
        seconds: f32,
    },
    /// Print the telemetry of a running controller (latency, faults, mode).
    Monitor {
        /// Service name prefix of the controller to watch.
        #[arg(long, default_value = "scoop")]
        prefix: String,
        /// Stop after this many telemetry samples (0: until Ctrl-C).
        #[arg(long, default_value_t = 0)]
        samples: u64,
    },
    /// Re-run a flight recording through the same policy and report
    /// whether every command is bit-identical.
    Replay {
        /// The recording.
        file: PathBuf,
        #[command(flatten)]
        model: ModelArgs,
    },
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("scoop-controller: error: {e}");
            ExitCode::FAILURE
        }
    }
}

fn load(args: &ModelArgs) -> anyhow::Result<(Controller, Header)> {
    let precision = args.precision;
    let mode = match args.mode {
        ModeArg::Auto => RunMode::Auto,
        ModeArg::Teleop => RunMode::Teleop,
        ModeArg::Hold => RunMode::Hold,
        ModeArg::Approach => RunMode::Forced(Expert::Approach),
        ModeArg::ScoopToss => RunMode::Forced(Expert::ScoopToss),
    };
    let selector = args.selector;
    let config = ControllerConfig { mode, auto_start: !args.no_auto_start, selector, ..ControllerConfig::default() };
    let (controller, models, lines) = scoop_toss::controller::load(&args.models, precision, config)?;
    for l in lines {
        eprintln!("{l}");
    }
    let header = Header::new(config.recording_mode_name(), config.auto_start, models, precision.name());
    Ok((controller, header))
}

fn run(cli: Cli) -> anyhow::Result<ExitCode> {
    match cli.command {
        Command::Run {
            model,
            prefix,
            sync,
            wake,
            record,
            mlock,
            rt_priority,
            cpu,
            cpu_dma_latency,
            max_ticks,
            print_every,
            latency_plot,
        } => {
            let (mut controller, header) = load(&model)?;
            let rt =
                RealTime { lock_memory: mlock, fifo_priority: rt_priority, cpu, cpu_dma_latency_us: cpu_dma_latency };
            let (report, _rt_guard) = realtime::setup_realtime(&rt);
            for line in report {
                eprintln!("{line}");
            }
            let cfg = LoopConfig {
                names: ServiceNames::new(&prefix),
                node_name: "scoop-controller".into(),
                sync,
                wake,
                record: record.map(|p| (p, header)),
                max_ticks,
                telemetry_every: 10,
                print_every,
                on_tick: None,
            };
            eprintln!("controller on {prefix}/robot/*: waiting for robot/state");
            let s = realtime::run(&mut controller, &cfg)?;
            println!(
                "ticks {}, latency p50 {:.1} us, p99 {:.1} us, max {:.1} us, deadline misses {}, expert switches {}, faults: {}",
                s.ticks,
                s.latency.quantile(0.5) as f64 / 1e3,
                s.latency.quantile(0.99) as f64 / 1e3,
                s.latency.max() as f64 / 1e3,
                s.deadline_misses,
                s.expert_switches,
                realtime::fault_report(&s.faults),
            );
            if cfg.record.is_some() || s.side.records_dropped > 0 {
                println!(
                    "recording: {} records written, {} dropped{}",
                    s.side.records_written,
                    s.side.records_dropped,
                    s.side.recording_error.as_deref().map_or(String::new(), |e| format!(" ({e})"))
                );
            }
            if s.input_failures + s.telemetry_failures + s.side.lines_dropped > 0 {
                println!(
                    "side I/O: {} objects/teleop receive failures, {} telemetry publish failures, {} status lines dropped",
                    s.input_failures, s.telemetry_failures, s.side.lines_dropped
                );
            }
            if let Some(path) = latency_plot {
                let n = s.latency.count().max(1) as f64;
                let points: Vec<(f64, f64)> =
                    s.latency.buckets().map(|(up, c)| (up as f64 / 1e3, c as f64 / n)).collect();
                let title = format!("controller tick latency, {} ticks (state in hand -> command published)", s.ticks);
                std::fs::write(&path, scoop_toss::plot::latency_histogram(&title, &[("tick", points)]))
                    .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
                println!("wrote {}", path.display());
            }
            Ok(ExitCode::SUCCESS)
        }
        Command::Joystick { prefix, stick, scoop_after, seconds } => {
            let script = stick.map(|stick| joystick::Script { stick, scoop_after, seconds });
            joystick::run(&prefix, script)?;
            Ok(ExitCode::SUCCESS)
        }
        Command::Monitor { prefix, samples } => {
            monitor(&prefix, samples)?;
            Ok(ExitCode::SUCCESS)
        }
        Command::Replay { file, model } => {
            let (header, records) = recorder::read(&file).map_err(|e| anyhow::anyhow!("{}: {e}", file.display()))?;
            let (mut controller, ours) = load(&model)?;
            if header.models != ours.models {
                anyhow::bail!(
                    "the recording was made with other models: {:?}, loaded {:?}",
                    header.models,
                    ours.models
                );
            }
            if !header.precision.is_empty() && header.precision != ours.precision {
                anyhow::bail!(
                    "the recording ran {} kernels; pass --precision {} to replay it",
                    header.precision,
                    header.precision
                );
            }
            if header.mode != ours.mode || header.auto_start != ours.auto_start {
                anyhow::bail!(
                    "the recording used mode {} (auto start {}); pass the same --mode / --no-auto-start",
                    header.mode,
                    header.auto_start
                );
            }
            // The controller's state carries from tick to tick: a replay is
            // only exact up to the first record the recorder dropped.
            let whole = records.iter().enumerate().position(|(i, r)| r.tick != i as u64 + 1).unwrap_or(records.len());
            if whole < records.len() {
                println!(
                    "the recording has a gap after tick {whole} (records were dropped while recording); replaying the {whole} ticks before it"
                );
            }
            let records = &records[..whole];
            let mut first_mismatch = None;
            let mut mismatches = 0usize;
            for r in records {
                let cmd = controller.tick(&TickInput { state: &r.state, objects: &r.objects, teleop: &r.teleop });
                if bytes_of(&cmd) != bytes_of(&r.cmd) {
                    mismatches += 1;
                    first_mismatch.get_or_insert(r.tick);
                }
            }
            match first_mismatch {
                None => {
                    println!("replayed {} ticks: every command bit-identical", records.len());
                    Ok(ExitCode::SUCCESS)
                }
                Some(t) => {
                    println!("replayed {} ticks: {mismatches} commands differ, first at tick {t}", records.len());
                    Ok(ExitCode::from(3))
                }
            }
        }
    }
}

/// The monitor's text for the loop's I/O conditions (empty when none).
fn io_flags(bits: u8, records_dropped: u32) -> String {
    use scoop_toss::controller::side::io_status as io;
    let names = [
        (io::RECORDING_FAILED, "recording failed"),
        (io::RECORDS_DROPPED, "records dropped"),
        (io::LINES_DROPPED, "status lines dropped"),
        (io::INPUT_FAILED, "objects/teleop input failed"),
        (io::TELEMETRY_FAILED, "telemetry failed"),
    ];
    let set: Vec<String> = names
        .iter()
        .filter(|(b, _)| bits & b != 0)
        .map(|(b, n)| if *b == io::RECORDS_DROPPED { format!("{n} {records_dropped}") } else { (*n).into() })
        .collect();
    if set.is_empty() { String::new() } else { format!("  io [{}]", set.join(", ")) }
}

fn monitor(prefix: &str, samples: u64) -> anyhow::Result<()> {
    use scoop_toss::controller::Fault;
    use scoop_toss::ipc::{node, open_pubsub, receive_newest};
    use scoop_toss::messages::TelemetryMsg;
    let node = node("scoop-monitor")?;
    let names = ServiceNames::new(prefix);
    let sub = open_pubsub::<TelemetryMsg>(&node, &names.telemetry)?
        .subscriber_builder()
        .create()
        .map_err(|e| anyhow::anyhow!("telemetry subscriber: {e:?}"))?;
    let mut t = TelemetryMsg::ZERO;
    let mut seen = 0u64;
    let mut last = 0u64;
    eprintln!("watching {}", names.telemetry);
    while samples == 0 || seen < samples {
        if receive_newest(&sub, &mut t)? && t.sequence != last {
            last = t.sequence;
            seen += 1;
            let faults: Vec<String> = Fault::ALL
                .iter()
                .filter(|f| t.faults[**f as usize] > 0)
                .map(|f| format!("{} {}", f.name(), t.faults[*f as usize]))
                .collect();
            let io = io_flags(t.io_status, t.records_dropped);
            println!(
                "tick {:>8}  mode {}  expert {}  latency p50 {:>6.1} us  p99 {:>6.1} us  max {:>7.1} us  misses {}  switches {}  faults [{}]{io}",
                t.ticks,
                t.mode,
                t.expert,
                t.latency_p50_ns as f64 / 1e3,
                t.latency_p99_ns as f64 / 1e3,
                t.latency_max_ns as f64 / 1e3,
                t.deadline_misses,
                t.expert_switches,
                faults.join(", ")
            );
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    Ok(())
}

/// Parses `x,y` into a finite stick direction.
fn parse_stick(s: &str) -> Result<[f32; 2], String> {
    let (x, y) = s.split_once(',').ok_or_else(|| format!("{s:?}: expected x,y"))?;
    let p = |v: &str| v.trim().parse::<f32>().map_err(|e| format!("{v:?}: {e}"));
    let v = [p(x)?, p(y)?];
    if v.iter().all(|c| c.is_finite()) { Ok(v) } else { Err(format!("{s:?}: not finite")) }
}
