//! `scoop-sim serve`: the simulator as the robot side of the iceoryx2 link,
//! and `collect`, the simulator paired with a controller process collecting
//! objects (the paper's multi-object experiment).
//!
//! Lockstep (default): the sim publishes the state of tick k and the
//! objects, then waits for the command that echoes k before stepping its 4
//! physics substeps with that command's targets and gains. Nothing depends
//! on wall-clock time, so a run is deterministic and equal to driving the
//! same [`scoop_toss::controller::Controller`] in-process. If no answer
//! comes (controller crashed or not started yet) the sim waits, re-publishing
//! the state so a restarted controller pairs again.
//!
//! Real time: the sim steps every 20 ms whatever happens; without a fresh
//! command it damps the motors (kp 0, kd 1), as a motor driver's watchdog would.

use std::time::{Duration, Instant};

use scoop_toss::controller::DAMPING_KD;
use scoop_toss::ipc::{IpcError, RobotPorts, publish, receive_newest, wait_event};
use scoop_toss::messages::{JointCmdMsg, MAX_OBJECTS, ObjectEntry, ObjectsMsg, RobotStateMsg, ServiceNames, status};
use scoop_toss::robot::{CONTROL_DT, NUM_JOINTS};

use crate::physics::config::SceneConfig;
use crate::physics::world::{StepInfo, World};

/// How the sim is clocked.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Clock {
    /// Wait for the command answering each state.
    Lockstep,
    /// Step every 20 ms of wall time.
    RealTime,
}

/// Settings of a serve run.
#[derive(Clone, Debug)]
pub struct ServeConfig {
    /// Service name prefix.
    pub prefix: String,
    /// The scene of every episode.
    pub scene: SceneConfig,
    /// Seed of the first episode (episode e uses seed + e).
    pub seed: u64,
    /// Episodes to run.
    pub episodes: u32,
    /// Clocking.
    pub clock: Clock,
    /// Give up on a run if no controller answers for this long.
    pub give_up_after: Duration,
    /// Print a line when waiting for a controller.
    pub verbose: bool,
    /// Record the first episode and write it as an animated GIF here
    /// (side and top view, `render::Recorder`).
    pub gif: Option<std::path::PathBuf>,
}

/// What one episode did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EpisodeReport {
    /// Episode index.
    pub episode: u32,
    /// Objects in the scene.
    pub objects: usize,
    /// Objects loaded into the tray.
    pub loaded: u32,
    /// Simulated seconds.
    pub seconds: f32,
    /// The robot fell.
    pub fell: bool,
    /// Policy ticks stepped.
    pub ticks: u64,
    /// Ticks stepped without a fresh command (real time only).
    pub unanswered: u64,
    /// FNV-1a over every tick's robot state bits (bit-identity check).
    pub fingerprint: u64,
}

/// The objects message of a world: positions in the base frame.
pub fn objects_msg(world: &World, sequence: u64) -> ObjectsMsg {
    let mut m = ObjectsMsg::EMPTY;
    m.sequence = sequence;
    let n = world.num_objects().min(MAX_OBJECTS);
    m.count = n as u32;
    for i in 0..n {
        m.objects[i] = ObjectEntry { position: world.object_in_base(i), collected: world.object_collected(i) as u32 };
    }
    m
}

/// Waits for the command answering `seq`: spins 50 us (a controller usually
/// answers by then), then sleeps on the `cmd_ready` event.
fn wait_answer(ports: &RobotPorts, seq: u64, cmd: &mut JointCmdMsg, budget: Duration) -> Result<bool, IpcError> {
    let t0 = Instant::now();
    loop {
        if receive_newest(&ports.joint_cmd, cmd)? && cmd.state_sequence == seq {
            return Ok(true);
        }
        let waited = t0.elapsed();
        if waited >= budget {
            return Ok(false);
        }
        if waited > Duration::from_micros(50) {
            wait_event(&ports.cmd_ready, (budget - waited).min(Duration::from_millis(20)))?;
        }
    }
}

/// FNV-1a over the bits of a robot state: a cheap fingerprint to compare
/// two runs for bit-identity.
fn fingerprint(hash: u64, state: &scoop_toss::observation::RobotState) -> u64 {
    let mut h = hash;
    let words = state.orientation.iter().chain(&state.gyro).chain(&state.accel).chain(&state.q).chain(&state.dq);
    for w in words {
        for b in w.to_bits().to_le_bytes() {
            h = (h ^ b as u64).wrapping_mul(0x100_0000_01b3);
        }
    }
    h
}

/// One episode: every tick builds the state and objects messages (sequence
/// numbers from `*seq` on), asks `answer` for the command and steps the
/// world with it (`None`: damp the motors). `on_load` hears of each load
/// (objects so far, time s), `on_tick` sees the world after each step.
pub fn run_episode(
    world: &mut World,
    (episode, seed): (u32, u64),
    seq: &mut u64,
    clock_ns: impl Fn() -> u64,
    mut answer: impl FnMut(&RobotStateMsg, &ObjectsMsg) -> Result<Option<JointCmdMsg>, IpcError>,
    mut on_load: impl FnMut(u32, f32),
    mut on_tick: impl FnMut(&World),
) -> Result<EpisodeReport, IpcError> {
    let max_ticks = (world.config().episode.timeout / CONTROL_DT).ceil() as u64 + 1;
    let mut info: StepInfo = world.reset(seed);
    let (mut ticks, mut unanswered, mut loaded) = (0u64, 0u64, 0u32);
    let mut hash = 0xcbf2_9ce4_8422_2325u64;
    while ticks < max_ticks && info.done.is_none() {
        *seq += 1;
        let start = if ticks == 0 { status::EPISODE_START } else { 0 };
        let state = RobotStateMsg::from_state(
            *seq,
            clock_ns(),
            &info.state,
            status::SIMULATED | status::MOTORS_ENABLED | start,
        );
        let objects = objects_msg(world, *seq);
        info = match answer(&state, &objects)? {
            Some(cmd) => world.step_targets(&cmd.q_target, &cmd.kp, &cmd.kd),
            None => {
                unanswered += 1;
                let (q, _) = world.joint_state();
                world.step_targets(&q, &[0.0; NUM_JOINTS], &[DAMPING_KD; NUM_JOINTS])
            }
        };
        hash = fingerprint(hash, &info.state);
        ticks += 1;
        on_tick(world);
        if info.metrics.loaded_objects > loaded {
            loaded = info.metrics.loaded_objects;
            on_load(loaded, ticks as f32 * CONTROL_DT);
        }
    }
    let m = info.metrics;
    Ok(EpisodeReport {
        episode,
        objects: world.num_objects(),
        loaded: m.loaded_objects,
        seconds: ticks as f32 * CONTROL_DT,
        fell: m.fell,
        ticks,
        unanswered,
        fingerprint: hash,
    })
}

/// Runs the episodes against a controller over iceoryx2; calls `on_load`
/// (episode, objects loaded so far, time s) as each object is loaded and
/// retained, and `on_episode` after each episode.
pub fn serve(
    cfg: &ServeConfig,
    mut on_load: impl FnMut(u32, u32, f32),
    mut on_episode: impl FnMut(&EpisodeReport),
) -> Result<Vec<EpisodeReport>, IpcError> {
    scoop_toss::ipc::cleanup_dead_nodes();
    let ports = RobotPorts::open("scoop-sim", &ServiceNames::new(&cfg.prefix))?;
    let start = Instant::now();
    let clock = || start.elapsed().as_nanos() as u64;
    let mut seq = 0u64;
    let mut reports = Vec::new();
    let mut cmd = JointCmdMsg::ZERO;
    for episode in 0..cfg.episodes {
        let seed = cfg.seed + episode as u64;
        let mut world = World::new(cfg.scene.clone(), seed);
        let mut recorder = (episode == 0 && cfg.gif.is_some()).then(|| crate::render::Recorder::new(&world));
        let report = run_episode(
            &mut world,
            (episode, seed),
            &mut seq,
            clock,
            |state, objects| {
                publish(&ports.objects, *objects)?;
                ports.publish_state(*state)?;
                match cfg.clock {
                    Clock::RealTime => {
                        let got = wait_answer(&ports, state.sequence, &mut cmd, Duration::from_secs_f32(CONTROL_DT))?;
                        let next = start + Duration::from_secs_f64(state.sequence as f64 * CONTROL_DT as f64);
                        if let Some(d) = next.checked_duration_since(Instant::now()) {
                            std::thread::sleep(d);
                        }
                        Ok(got.then_some(cmd))
                    }
                    Clock::Lockstep => {
                        let waiting = Instant::now();
                        let mut told = false;
                        loop {
                            if wait_answer(&ports, state.sequence, &mut cmd, Duration::from_millis(200))? {
                                return Ok(Some(cmd));
                            }
                            if waiting.elapsed() > cfg.give_up_after {
                                return Err(IpcError::Transfer(format!(
                                    "no controller answered on {}/robot/joint_cmd for {:?}",
                                    cfg.prefix, cfg.give_up_after
                                )));
                            }
                            if cfg.verbose && !told {
                                eprintln!("scoop-sim: waiting for a controller on {}/robot/*", cfg.prefix);
                                told = true;
                            }
                            // Again, for a controller that connected meanwhile.
                            publish(&ports.objects, *objects)?;
                            ports.publish_state(*state)?;
                        }
                    }
                }
            },
            |n, t| on_load(episode, n, t),
            |w| {
                if let Some(r) = &mut recorder {
                    r.record(w);
                }
            },
        )?;
        if let (Some(r), Some(path)) = (&recorder, &cfg.gif) {
            // Every 5th tick at 100 ms a frame: the episode in real time.
            let o = crate::render::RenderOptions {
                every: 5,
                frame_delay_ms: 100,
                width: 480,
                height: 270,
                ..Default::default()
            };
            r.write_gif(&path.to_string_lossy(), &o)
                .map_err(|e| IpcError::Transfer(format!("writing {}: {e}", path.display())))?;
        }
        on_episode(&report);
        reports.push(report);
    }
    Ok(reports)
}

/// The same episodes with the controller called in-process: what lockstep
/// over iceoryx2 must reproduce bit for bit.
pub fn in_process(
    scene: &SceneConfig,
    seed: u64,
    episodes: u32,
    controller: &mut scoop_toss::controller::Controller,
) -> Vec<EpisodeReport> {
    use scoop_toss::controller::TickInput;
    use scoop_toss::messages::TeleopMsg;
    let mut seq = 0u64;
    (0..episodes)
        .map(|episode| {
            let seed = seed + episode as u64;
            let mut world = World::new(scene.clone(), seed);
            run_episode(
                &mut world,
                (episode, seed),
                &mut seq,
                || 0,
                |state, objects| Ok(Some(controller.tick(&TickInput { state, objects, teleop: &TeleopMsg::IDLE }))),
                |_, _| {},
                |_| {},
            )
            .expect("no IPC in-process")
        })
        .collect()
}
