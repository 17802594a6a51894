//! `scoop-sim`: command-line entry to the simulator.
//!
//! - `stand`: the robot at the default pose (zero action) for a while;
//!   prints height, tilt and drift (the stand test's numbers).
//! - `bench`: physics and policy steps/s for 1, 16 and 64 worlds.
//! - `render`: records a scripted episode and writes an animated GIF.
//! - `urdf`: writes the URDF generated from the model.
//! - `train approach`, `export approach`, `eval approach`: the PPO trainer,
//!   model export and evaluation ([`scoop_sim::training::train`], [`scoop_sim::eval`]).

use std::time::Instant;

use clap::{Parser, Subcommand};
use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};
use scoop_sim::render::{Recorder, RenderOptions};
use scoop_sim::starts::scripted;
use scoop_sim::{ObjectKind, SceneConfig, VecEnv, World};
use scoop_toss::robot::{DECIMATION, NUM_JOINTS};

#[derive(Parser)]
#[command(about = "Scoop-and-Toss simulator")]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Stand at the default pose and report height, tilt, drift.
    Stand {
        /// Seconds to stand.
        #[arg(long, default_value_t = 10.0)]
        seconds: f32,
        /// Solver iterations.
        #[arg(long)]
        iterations: Option<usize>,
        /// Link armature, kg m^2.
        #[arg(long)]
        armature: Option<f32>,
        /// Initial trunk height, m.
        #[arg(long)]
        start_height: Option<f32>,
    },
    /// Physics / policy steps per second.
    Bench {
        /// World counts to measure.
        #[arg(long, value_delimiter = ',', default_value = "1,16,64")]
        worlds: Vec<usize>,
        /// Policy steps per world.
        #[arg(long, default_value_t = 500)]
        steps: usize,
        /// Action noise (uniform +-); 0 = zero actions.
        #[arg(long, default_value_t = 0.0)]
        noise: f32,
        /// Rayon threads (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
        /// Bench the robot alone (no objects).
        #[arg(long)]
        robot_only: bool,
    },
    /// Record a scripted scoop-and-toss swing and write an animated GIF.
    Render {
        /// Output GIF path.
        #[arg(long, default_value = "episode.gif")]
        out: String,
        /// Object ("cube", "bucket", "mug", "foam_brick", "potted_meat_can").
        #[arg(long, default_value = "cube")]
        object: String,
        /// Seconds to record.
        #[arg(long, default_value_t = 3.0)]
        seconds: f32,
        /// Script: "load" (toss into the tray) or "swing" (plain upward swing).
        #[arg(long, default_value = "load")]
        script: String,
        /// Instead of a script, run this expert model (approach: a target
        /// 2 m away at --angle; scoop_toss: the object 5 cm in front of the
        /// scoop, or in it with --in-scoop).
        #[arg(long)]
        policy: Option<std::path::PathBuf>,
        /// With --policy approach: direction of the target, degrees (left +).
        #[arg(long, default_value_t = 90.0, allow_hyphen_values = true)]
        angle: f32,
        /// With --policy scoop_toss: start with the object in the scoop.
        #[arg(long)]
        in_scoop: bool,
    },
    /// Solver iterations x link armature sweep: stand and toss numbers.
    Sweep,
    /// The main job: a controller process paired with the simulator over
    /// iceoryx2, collecting cubes scattered within 5 m (the paper's
    /// multi-object experiment: 100 s per episode).
    Collect {
        /// Directory with meta/approach/scoop_toss.{f32,int8}.safetensors.
        #[arg(long, default_value = scoop_toss::SHIPPED_MODELS)]
        models: String,
        /// Model precision the controller runs.
        #[arg(long, value_enum, default_value_t = PrecisionArg::Int8)]
        precision: PrecisionArg,
        /// Cubes per episode.
        #[arg(long, default_value_t = 10)]
        objects: usize,
        /// Episodes.
        #[arg(long, default_value_t = 3)]
        episodes: u32,
        /// Seed of the first episode.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Service name prefix (default: unique per run).
        #[arg(long)]
        prefix: Option<String>,
        /// Who picks the expert: the meta-policy network (the paper) or the
        /// hand-over selector (`src/handover.rs`).
        #[arg(long, value_enum, default_value_t = SelectorArg::Meta)]
        selector: SelectorArg,
        /// Write the first episode as an animated GIF (side and top view,
        /// real time) to this file.
        #[arg(long)]
        gif: Option<std::path::PathBuf>,
        /// The controller writes its flight recording (every tick's inputs
        /// and command) to this file; `scoop-sim mcap` turns it into MCAP.
        #[arg(long)]
        record: Option<std::path::PathBuf>,
    },
    /// The simulator as the robot side of the iceoryx2 link (pair it with
    /// `scoop-controller run`).
    Serve {
        /// Service name prefix.
        #[arg(long, default_value = "scoop")]
        prefix: String,
        /// Cubes per episode (the multi-object scene).
        #[arg(long, default_value_t = 10)]
        objects: usize,
        /// Episodes.
        #[arg(long, default_value_t = 1)]
        episodes: u32,
        /// Seed of the first episode.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Step every 20 ms of wall time instead of waiting for each command.
        #[arg(long)]
        realtime: bool,
        /// Give up after this many seconds without a controller.
        #[arg(long, default_value_t = 60.0)]
        give_up_after: f32,
    },
    /// Run the controller loop (the same code as `scoop-controller run`,
    /// lockstep, event wake-up); `collect` starts it as its own process.
    Controller {
        /// Directory with the model files.
        #[arg(long, default_value = scoop_toss::SHIPPED_MODELS)]
        models: String,
        /// Model precision.
        #[arg(long, value_enum, default_value_t = PrecisionArg::Int8)]
        precision: PrecisionArg,
        /// Service name prefix.
        #[arg(long, default_value = "scoop")]
        prefix: String,
        /// Who picks the expert: the meta-policy network (the paper) or the
        /// hand-over selector (`src/handover.rs`).
        #[arg(long, value_enum, default_value_t = SelectorArg::Meta)]
        selector: SelectorArg,
        /// Flight recording file.
        #[arg(long)]
        record: Option<std::path::PathBuf>,
    },
    /// Convert a flight recording (`collect --record`, `scoop-controller run
    /// --record`) into an MCAP file for Foxglove or any MCAP reader.
    Mcap {
        /// The flight recording.
        recording: std::path::PathBuf,
        /// The MCAP file to write.
        out: std::path::PathBuf,
    },
    /// Write the URDF generated from the model.
    Urdf {
        /// Output path.
        #[arg(long, default_value = "sim/assets/go1_scoop.urdf")]
        out: String,
    },
    /// Train an expert with PPO (resumable; Ctrl-C checkpoints and exits).
    Train(Box<scoop_sim::training::train::TrainCli>),
    /// Export a task's latest checkpoint into models/ (f32, int8, card).
    Export(scoop_sim::training::train::ExportCli),
    /// Evaluate an expert (f32 and int8 through the runtime's kernels).
    Eval(scoop_sim::evaluation::EvalCli),
}

/// Expert selector on the command line.
#[derive(Clone, Copy, clap::ValueEnum)]
enum SelectorArg {
    /// The meta-policy network.
    Meta,
    /// The hand-over selector.
    Handover,
}

impl From<SelectorArg> for scoop_toss::controller::Selector {
    fn from(s: SelectorArg) -> Self {
        match s {
            SelectorArg::Meta => scoop_toss::controller::Selector::Meta,
            SelectorArg::Handover => scoop_toss::controller::Selector::Handover,
        }
    }
}

/// Model precision on the command line.
#[derive(Clone, Copy, clap::ValueEnum)]
enum PrecisionArg {
    F32,
    Int8,
    /// The f32 files, weights rounded to bf16 at load.
    Bf16,
}

impl From<PrecisionArg> for scoop_toss::policy::Precision {
    fn from(p: PrecisionArg) -> Self {
        match p {
            PrecisionArg::F32 => scoop_toss::policy::Precision::F32,
            PrecisionArg::Int8 => scoop_toss::policy::Precision::Int8,
            PrecisionArg::Bf16 => scoop_toss::policy::Precision::Bf16,
        }
    }
}

fn print_load(episode: u32, n: u32, t: f32) {
    println!("episode {episode}: object {n} loaded at {t:.1} s");
}

fn print_episode(r: &scoop_sim::serve::EpisodeReport) {
    let per = if r.loaded > 0 { format!("{:.1} s", r.seconds / r.loaded as f32) } else { "-".into() };
    println!(
        "episode {}: loaded {}/{} objects in {:.1} s (time per object {per}){}, fingerprint {:016x}",
        r.episode,
        r.loaded,
        r.objects,
        r.seconds,
        if r.fell { ", fell" } else { "" },
        r.fingerprint
    );
}

fn exit_on_error(what: &str, r: Result<(), String>) {
    if let Err(e) = r {
        eprintln!("scoop-sim {what}: {e}");
        std::process::exit(1);
    }
}

fn main() {
    let cli = Cli::parse();
    match cli.cmd {
        Cmd::Stand { seconds, iterations, armature, start_height } => {
            let mut cfg = SceneConfig::robot_only();
            if let Some(h) = start_height {
                cfg.start_height = h;
            }
            if let Some(i) = iterations {
                cfg.solver_iterations = i;
            }
            if let Some(a) = armature {
                cfg.armature = a;
            }
            let mut w = World::new(cfg, 0);
            let start = w.trunk_pose().translation;
            let steps = (seconds / scoop_toss::robot::CONTROL_DT) as usize;
            let t0 = Instant::now();
            let (mut zmin, mut zmax, mut tilt_max) = (f32::MAX, f32::MIN, 0.0f32);
            let mut hip_dq = 0.0f32;
            let mut p1 = start;
            for k in 0..steps {
                if k == 50 {
                    p1 = w.trunk_pose().translation;
                }
                let info = w.step(&[0.0; NUM_JOINTS]);
                let p = w.trunk_pose().translation;
                let g = info.state.projected_gravity();
                if k >= 50 {
                    zmin = zmin.min(p.z);
                    zmax = zmax.max(p.z);
                    tilt_max = tilt_max.max((-g[2]).clamp(-1.0, 1.0).acos().to_degrees());
                    for j in [0, 3, 6, 9] {
                        hip_dq = hip_dq.max(info.state.dq[j].abs());
                    }
                }
            }
            let dt = t0.elapsed().as_secs_f64();
            let p = w.trunk_pose().translation;
            let drift = ((p.x - start.x).powi(2) + (p.y - start.y).powi(2)).sqrt();
            let drift1 = ((p.x - p1.x).powi(2) + (p.y - p1.y).powi(2)).sqrt();
            println!("position after 1 s {p1:?}, final {p:?}; drift after the first second {:.1} mm", drift1 * 1e3);
            println!(
                "stand {seconds} s: trunk z {zmin:.4}..{zmax:.4} m (final {:.4}), max tilt {tilt_max:.2} deg, drift {:.1} mm, max |hip dq| after 1 s {hip_dq:.3} rad/s; {:.1} us per physics step",
                p.z,
                drift * 1e3,
                dt * 1e6 / (steps * DECIMATION) as f64
            );
        }
        Cmd::Bench { worlds, steps, noise, threads, robot_only } => {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads.unwrap_or(0)).build().expect("rayon pool");
            pool.install(|| {
                println!("rayon threads: {}", rayon::current_num_threads());
                let mut w = World::new(SceneConfig::default(), 0);
                let t0 = Instant::now();
                for s in 0..200 {
                    w.reset(s);
                }
                println!("reset (rebuild of the full scene): {:.1} us", t0.elapsed().as_secs_f64() * 1e6 / 200.0);
                for n in worlds {
                    let cfg = if robot_only { SceneConfig::robot_only() } else { SceneConfig::default() };
                    let mut env = VecEnv::new(cfg, n, 1);
                    let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
                    let mut actions = vec![[0.0f32; NUM_JOINTS]; n];
                    // Warm up (settle, allocate contact caches).
                    for _ in 0..20 {
                        env.step(&actions);
                    }
                    let t0 = Instant::now();
                    for _ in 0..steps {
                        if noise > 0.0 {
                            for a in actions.iter_mut().flatten() {
                                *a = rng.random_range(-noise..noise);
                            }
                        }
                        env.step(&actions);
                    }
                    let dt = t0.elapsed().as_secs_f64();
                    let policy = (n * steps) as f64 / dt;
                    println!(
                        "worlds {n:3}: {policy:9.0} policy steps/s, {:9.0} physics steps/s ({:.1} us per world physics step per core)",
                        policy * DECIMATION as f64,
                        1e6 / (policy * DECIMATION as f64) * rayon::current_num_threads().min(n) as f64
                    );
                }
            });
        }
        Cmd::Render { out, object, seconds, script, policy, angle, in_scoop } => {
            let Some(kind) = ObjectKind::from_name(&object) else {
                eprintln!("scoop-sim render: unknown object {object:?}");
                std::process::exit(2);
            };
            let steps = (seconds / scoop_toss::robot::CONTROL_DT) as usize;
            let (w, rec) = match &policy {
                None => {
                    let mut w = scripted::world_with_object_in_scoop(kind);
                    let mut rec = Recorder::new(&w);
                    for k in 0..steps {
                        let a =
                            if script == "swing" { scripted::toss_action(k) } else { scripted::load_toss_action(k) };
                        w.step(&a);
                        rec.record(&w);
                    }
                    (w, rec)
                }
                Some(path) => {
                    let model = scoop_toss::model::Model::load(path).unwrap_or_else(|e| {
                        eprintln!("scoop-sim render: {}: {e}", path.display());
                        std::process::exit(1);
                    });
                    let role = model.meta.role;
                    let mut cfg = match role {
                        scoop_toss::model::Role::Approach => {
                            let a = angle.to_radians();
                            SceneConfig::fixed(vec![(kind, [2.0 * a.cos(), 2.0 * a.sin(), kind.rest_height() + 0.001])])
                        }
                        _ => SceneConfig {
                            objects: vec![kind],
                            in_scoop_fraction: if in_scoop { 1.0 } else { 0.0 },
                            ..SceneConfig::default()
                        },
                    };
                    cfg.episode.load_time_limit = seconds;
                    cfg.episode.timeout = seconds;
                    let mut net = scoop_toss::policy::PolicyNetwork::new(&model, role).unwrap_or_else(|e| {
                        eprintln!("scoop-sim render: {}: {e}", path.display());
                        std::process::exit(1);
                    });
                    let mut w = World::new(cfg, 1);
                    let mut info = w.reset(1);
                    let mut rec = Recorder::new(&w);
                    let mut a = [0.0f32; NUM_JOINTS];
                    for _ in 0..steps {
                        net.run(&info.observation, &mut a);
                        info = w.step(&a);
                        rec.record(&w);
                        if info.done.is_some() {
                            break;
                        }
                    }
                    (w, rec)
                }
            };
            rec.write_gif(&out, &RenderOptions::default()).expect("writing the GIF");
            println!(
                "wrote {out} ({} frames), toss height {:.3} m, metrics {:?}",
                rec.len(),
                w.metrics().toss_height,
                w.metrics()
            );
        }
        Cmd::Sweep => {
            println!(
                "iters armature | stand z(final) drift(mm) | toss height(m) fired | hip dq rms (other legs, toss) | us/physics step"
            );
            for iterations in [1, 2, 4, 8] {
                for armature in [0.0, 0.001, 0.002, 0.005] {
                    let cfg = SceneConfig { solver_iterations: iterations, armature, ..SceneConfig::robot_only() };
                    let mut w = World::new(cfg, 0);
                    let start = w.trunk_pose().translation;
                    for _ in 0..500 {
                        w.step(&[0.0; NUM_JOINTS]);
                    }
                    let p = w.trunk_pose().translation;
                    let drift = ((p.x - start.x).powi(2) + (p.y - start.y).powi(2)).sqrt();
                    let mut t = scripted::world_with_object_in_scoop_with(ObjectKind::Cube, iterations, armature);
                    let (mut sq, mut n) = (0.0f64, 0usize);
                    let t0 = Instant::now();
                    for k in 0..75 {
                        let info = t.step(&scripted::toss_action(k));
                        for j in [0, 6, 9] {
                            sq += (info.state.dq[j] as f64).powi(2);
                            n += 1;
                        }
                    }
                    let us = t0.elapsed().as_secs_f64() * 1e6 / (75 * DECIMATION) as f64;
                    let m = t.metrics();
                    println!(
                        "{iterations:5} {armature:8.3} | {:.4} {:6.1} | {:.3} {} | {:.3} | {us:.1}",
                        p.z,
                        drift * 1e3,
                        m.toss_height,
                        m.toss.is_some(),
                        (sq / n as f64).sqrt()
                    );
                }
            }
        }
        Cmd::Collect { models, precision, objects, episodes, seed, prefix, selector, gif, record } => {
            let prefix = prefix.unwrap_or_else(|| format!("scoop-collect/{}", std::process::id()));
            let precision_name = scoop_toss::policy::Precision::from(precision).name();
            // Refuse early, with the reason, if the models are not there.
            let cfg = scoop_toss::controller::ControllerConfig::default();
            if let Err(e) = scoop_toss::controller::load(std::path::Path::new(&models), precision.into(), cfg) {
                eprintln!("scoop-sim collect: {e}");
                std::process::exit(1);
            }
            let exe = std::env::current_exe().expect("own executable path");
            let mut controller = std::process::Command::new(exe)
                .args(["controller", "--models", &models, "--precision", precision_name, "--prefix", &prefix])
                .args(["--selector", scoop_toss::controller::Selector::from(selector).name()])
                .args(record.iter().flat_map(|r| [std::ffi::OsStr::new("--record"), r.as_os_str()]))
                .spawn()
                .expect("start the controller process");
            println!("controller process {} paired with the simulator on {prefix}/robot/*", controller.id());
            let serve = scoop_sim::serve::ServeConfig {
                prefix: prefix.clone(),
                scene: scoop_sim::physics::config::collect_scene(objects),
                seed,
                episodes,
                clock: scoop_sim::serve::Clock::Lockstep,
                give_up_after: std::time::Duration::from_secs(30),
                verbose: false,
                gif: gif.clone(),
            };
            let result = scoop_sim::serve::serve(&serve, print_load, print_episode);
            if let (Some(g), Ok(_)) = (&gif, &result) {
                println!("wrote {} (episode 0)", g.display());
            }
            // SIGTERM: the controller leaves its loop and exits cleanly.
            // SAFETY: kill(2) on our own child process.
            unsafe { libc::kill(controller.id() as i32, libc::SIGTERM) };
            let _ = controller.wait();
            match result {
                Ok(reports) => {
                    let n = reports.len().max(1) as f32;
                    let loaded: u32 = reports.iter().map(|r| r.loaded).sum();
                    let secs: f32 = reports.iter().map(|r| r.seconds).sum();
                    println!(
                        "mean loaded objects {:.2} per episode, time per object {}",
                        loaded as f32 / n,
                        if loaded > 0 { format!("{:.1} s", secs / loaded as f32) } else { "-".into() }
                    );
                }
                Err(e) => {
                    eprintln!("scoop-sim collect: {e}");
                    std::process::exit(1);
                }
            }
        }
        Cmd::Serve { prefix, objects, episodes, seed, realtime, give_up_after } => {
            let serve = scoop_sim::serve::ServeConfig {
                prefix,
                scene: scoop_sim::physics::config::collect_scene(objects),
                seed,
                episodes,
                clock: if realtime { scoop_sim::serve::Clock::RealTime } else { scoop_sim::serve::Clock::Lockstep },
                give_up_after: std::time::Duration::from_secs_f32(give_up_after),
                verbose: true,
                gif: None,
            };
            if let Err(e) = scoop_sim::serve::serve(&serve, print_load, print_episode) {
                eprintln!("scoop-sim serve: {e}");
                std::process::exit(1);
            }
        }
        Cmd::Controller { models, precision, prefix, selector, record } => {
            use scoop_toss::controller::realtime::{LoopConfig, Sync, Wake};
            let cfg = scoop_toss::controller::ControllerConfig { selector: selector.into(), ..Default::default() };
            let (mut controller, hashes, _) =
                match scoop_toss::controller::load(std::path::Path::new(&models), precision.into(), cfg) {
                    Ok(c) => c,
                    Err(e) => {
                        eprintln!("scoop-sim controller: {e}");
                        std::process::exit(1);
                    }
                };
            let lc = LoopConfig {
                names: scoop_toss::messages::ServiceNames::new(&prefix),
                node_name: "scoop-sim-controller".into(),
                sync: Sync::Lockstep,
                wake: Wake::Event,
                record: record.map(|p| {
                    let p_name = scoop_toss::policy::Precision::from(precision).name();
                    // As `scoop-controller run` names it (its replay reads it back).
                    let mode = match scoop_toss::controller::Selector::from(selector) {
                        scoop_toss::controller::Selector::Handover => "Auto/handover",
                        _ => "Auto",
                    };
                    (p, scoop_toss::controller::recorder::Header::new(mode, cfg.auto_start, hashes, p_name))
                }),
                max_ticks: None,
                telemetry_every: 10,
                print_every: 0,
                on_tick: None,
            };
            if let Err(e) = scoop_toss::controller::realtime::run(&mut controller, &lc) {
                eprintln!("scoop-sim controller: {e}");
                std::process::exit(1);
            }
        }
        Cmd::Mcap { recording, out } => match scoop_sim::mcap_export::export(&recording, &out) {
            Ok(x) => println!(
                "wrote {} ({} ticks, {} messages on {:?})",
                out.display(),
                x.ticks,
                x.messages,
                scoop_sim::mcap_export::TOPICS
            ),
            Err(e) => {
                eprintln!("scoop-sim mcap: {e}");
                std::process::exit(1);
            }
        },
        Cmd::Urdf { out } => {
            std::fs::write(&out, scoop_sim::physics::urdf::to_urdf()).expect("writing the URDF");
            println!("wrote {out}");
        }
        Cmd::Train(a) => exit_on_error("train", scoop_sim::training::train::run_train(&a)),
        Cmd::Export(a) => exit_on_error("export", scoop_sim::training::train::run_export(&a)),
        Cmd::Eval(a) => exit_on_error("eval", scoop_sim::evaluation::run_eval(&a)),
    }
}
