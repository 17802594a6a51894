//! The main job's episodes in-process with the hand-over selector
//! (`scoop_toss::handover`), told as events: each hand-over and what came
//! of it (loaded, missed), each fall with the expert that ran and the steps
//! since the last switch, and each miss with where the tossed cube came
//! down (the totals by tray wall at the end). Shows which side of the
//! hand-over fails; with
//! `--time-split`, where approach's time goes (how long the target lay at
//! each distance from the ready point, and where it lay while approach
//! circled within 15 cm of it).
//!
//! `cargo run -p scoop-sim --release --example handover_episodes -- --models models --episodes 8`

use clap::Parser;
use rayon::prelude::*;
use scoop_sim::World;
use scoop_toss::model::{Model, Role};
use scoop_toss::policy::{Expert, HierarchicalPolicy, Precision, Selection};
use scoop_toss::robot::{CONTROL_DT, NUM_JOINTS, Q_MAX, Q_MIN, tray};

#[derive(Parser)]
struct Args {
    /// Directory with the model files.
    #[arg(long, default_value = "models")]
    models: String,
    /// Episodes (seeds `--seed`..).
    #[arg(long, default_value_t = 8)]
    episodes: u64,
    /// The first episode's seed.
    #[arg(long, default_value_t = 900)]
    seed: u64,
    /// Cubes per episode.
    #[arg(long, default_value_t = 10)]
    objects: usize,
    /// Run the int8 files instead of the f32 ones.
    #[arg(long)]
    int8: bool,
    /// Run the f32 files with their weights rounded to bf16 instead.
    #[arg(long)]
    bf16: bool,
    /// The selector's rule: radius (m), pose (rad), joint speed (rad/s)
    /// (default `HandoverRule::default()`).
    #[arg(long, value_names = ["RADIUS", "POSE", "JOINT_SPEED"], num_args = 3)]
    rule: Option<Vec<f32>>,
    /// Run the same episodes through the controller (`scoop_toss::controller`:
    /// its state machine and safety layer, as `collect` runs it) and print
    /// the totals only.
    #[arg(long)]
    controller: bool,
    /// The selector's disc centre, m off the ready point (`HandoverRule::centre`).
    #[arg(long, value_names = ["AHEAD", "LEFT"], num_args = 2, allow_negative_numbers = true)]
    centre: Option<Vec<f32>>,
    /// The selector's patience, ticks (default `HandoverRule::default()`).
    #[arg(long)]
    patience: Option<u32>,
    /// Print this episode's course once a second: the expert, the trunk,
    /// the target (world and base frame) and the hand-over measures.
    #[arg(long)]
    trace: Option<u64>,
    /// Another walk network (f32) than the directory's `approach_walk`
    /// file, running while the target is farther than `--walk-distance`
    /// from the ready point.
    #[arg(long)]
    walk: Option<String>,
    /// With `--walk`: the distance, m.
    #[arg(long, default_value_t = scoop_toss::handover::WALK_DISTANCE)]
    walk_distance: f32,
    /// Leave the directory's walk network out (approach alone).
    #[arg(long)]
    no_walk: bool,
    /// Choose the expert by the meta network instead of the selector
    /// (`Selection::Meta`; the controller's `Selector::Meta`).
    #[arg(long)]
    meta: bool,
    /// With `--meta`: this meta model file instead of the directory's
    /// (`meta.{f32,int8}.safetensors` by the precision).
    #[arg(long)]
    meta_file: Option<String>,
    /// In-process: hold the default pose this many ticks before the
    /// policy's first tick (as the controller's stand-up does).
    #[arg(long, default_value_t = 0)]
    stand_first: u32,
    /// Rapier solver iterations of the scene (default the simulator's).
    #[arg(long)]
    solver_iterations: Option<usize>,
    /// Warm-start the joint constraints (`SceneConfig::warmstart_joints`).
    #[arg(long)]
    warmstart_joints: bool,
    /// The world the episodes run in (default nominal): the main job's
    /// robustness (`--friction 0.6`, `--latency-ms 20`, ...).
    #[command(flatten)]
    dynamics: scoop_sim::evaluation::DynamicsArgs,
    /// Print every tick a joint reads past its limit by more than the
    /// controller's margin (`controller::Q_MARGIN`, where it faults).
    #[arg(long)]
    over_limit: bool,
    /// Steps between two lines of the trace.
    #[arg(long, default_value_t = 50)]
    trace_every: u64,
    /// Print where approach's time goes: its ticks by the target's distance
    /// from the ready point, and where the target lies (2 cm cells, ahead
    /// and left of the ready point) while approach runs within 15 cm of it.
    #[arg(long)]
    time_split: bool,
    /// A trunk tilted over 30 degrees for this long, s, counts as a fall
    /// (`EpisodeConfig::down_limit`; default the main job's, 1 s).
    #[arg(long)]
    down_limit: Option<f32>,
    /// The selector's hold after a hand-back: the default pose while the
    /// trunk is tilted over DEG degrees, in the first TICKS ticks of
    /// approach's turn (`HandbackSettle`; default
    /// `HandbackSettle::MEASURED`, as the controller loads the set).
    #[arg(long, value_names = ["DEG", "TICKS"], num_args = 2)]
    handback_settle: Option<Vec<f32>>,
    /// Approach runs at once after a hand-back (no `HandbackSettle`).
    #[arg(long)]
    no_handback_settle: bool,
    /// The actions of an episode's first TICKS ticks ramp up from 0
    /// (`HierarchicalPolicy::set_start_ramp`, `ControllerConfig::start_ramp`
    /// with `--controller`; measured: `controller::START_RAMP`).
    #[arg(long)]
    start_ramp: Option<u32>,
    /// When approach has run TICKS ticks in a row with the target within
    /// 0.3 m of the ready point (close in, not handing over), the target is
    /// deferred for SECONDS: the robot goes for the next nearest cube and
    /// comes back to this one later.
    #[arg(long, value_names = ["TICKS", "SECONDS"], num_args = 2)]
    unstick: Option<Vec<f32>>,
    /// When approach has run TICKS ticks in a row with the target within
    /// RADIUS m of the ready point without handing over, scoop_toss takes
    /// its turn anyway (130 ticks).
    #[arg(long, value_names = ["TICKS", "RADIUS"], num_args = 2)]
    stuck_scoop: Option<Vec<f32>>,
    /// Run this open-loop motion (a `robust_demo_search` JSON file) in
    /// scoop_toss's turns instead of the network: the default pose for
    /// `--motion-settle` ticks, then the motion. Measures the teacher the
    /// clone was made from on the main job's own hand-overs.
    #[arg(long)]
    scoop_motion: Option<String>,
    /// With `--scoop-motion`: ticks at the default pose first.
    #[arg(long, default_value_t = 25)]
    motion_settle: u64,
    /// With `--scoop-motion`: start the motion at the first tick of the
    /// turn past MIN with the joints' mean speed under SPEED rad/s (at MAX
    /// at the latest) instead of after `--motion-settle` ticks.
    #[arg(long, value_names = ["MIN", "MAX", "SPEED"], num_args = 3)]
    motion_trigger: Option<Vec<f32>>,
}

/// One episode: its events, objects loaded, hand-overs, hand-backs (the
/// switches from scoop_toss to approach), steps, and the fall (the expert
/// that ran, steps since the last switch).
type Story = (String, u32, u32, u32, u32, Option<(Expert, u64)>, Split, Vec<(f32, bool)>);

/// Approach's ticks by the target's distance from the ready point (over
/// 0.3 m, 0.15-0.3, 0.045-0.15, closer), scoop_toss's ticks, and the ticks
/// by the target's 2 cm cell (ahead, left) while approach runs within 15 cm.
#[derive(Default, Clone)]
struct Split {
    bands: [u64; 4],
    scoop_toss: u64,
    near: std::collections::BTreeMap<(i32, i32), u64>,
    /// Missed turns by what became of the target ([`MISSES`]).
    misses: [u64; MISSES.len()],
}

/// What became of a missed target: never in the scoop; scooped but not
/// tossed through the tray's rim height; tossed and down through it beyond
/// the tray's front, back, left or right wall (the wall it missed by most);
/// down through the rim within the walls and still out.
const MISSES: [&str; 7] =
    ["never in the scoop", "scooped, not over the rim", "in front", "behind", "left", "right", "bounced out"];

/// The [`MISSES`] class of a missed turn.
fn miss_class(scooped: bool, rim: Option<[f32; 2]>) -> usize {
    let half = tray::WIDTH * 0.5;
    match (scooped, rim) {
        (false, _) => 0,
        (true, None) => 1,
        (true, Some([x, y])) if x.abs().max(y.abs()) < half => 6,
        (true, Some([x, y])) if x.abs() >= y.abs() => 2 + (x < 0.0) as usize,
        (true, Some([_, y])) => 4 + (y < 0.0) as usize,
    }
}

impl Split {
    fn add(&mut self, o: &Split) {
        for (a, b) in self.bands.iter_mut().zip(o.bands) {
            *a += b;
        }
        self.scoop_toss += o.scoop_toss;
        for (a, b) in self.misses.iter_mut().zip(o.misses) {
            *a += b;
        }
        for (k, v) in &o.near {
            *self.near.entry(*k).or_default() += v;
        }
    }

    fn print(&self) {
        let s = |t: u64| t as f32 * CONTROL_DT;
        let b = self.bands;
        println!(
            "time split: approach {:.0} s with the target over 0.3 m from the ready point, {:.0} s at 0.15-0.3 m, {:.0} s at 0.045-0.15 m, {:.0} s closer; scoop_toss {:.0} s",
            s(b[0]),
            s(b[1]),
            s(b[2]),
            s(b[3]),
            s(self.scoop_toss)
        );
        println!("approach's seconds within 15 cm, by the target's cell (ahead, left of the ready point, cm):");
        let mut cells: Vec<_> = self.near.iter().collect();
        cells.sort_by(|a, b| b.1.cmp(a.1));
        for ((x, y), t) in cells.into_iter().take(16) {
            println!("  ({:+3}..{:+3}, {:+3}..{:+3}): {:.0} s", 2 * x, 2 * x + 2, 2 * y, 2 * y + 2, s(*t));
        }
    }
}

fn main() {
    let a = Args::parse();
    let scene = scene(&a).unwrap_or_else(|e| {
        eprintln!("handover_episodes: {e}");
        std::process::exit(2);
    });
    let p = match (a.int8, a.bf16) {
        (true, _) => Precision::Int8,
        (false, true) => Precision::Bf16,
        _ => Precision::F32,
    };
    let load = |r| {
        let path = std::path::Path::new(&a.models).join(p.file_name(r));
        Model::load(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
    };
    let meta = match &a.meta_file {
        Some(f) => Model::load(f).unwrap_or_else(|e| panic!("{f}: {e}")),
        None => load(Role::Meta),
    };
    let mut policy =
        HierarchicalPolicy::with_precision(&meta, &load(Role::Approach), &load(Role::ScoopToss), p).expect("models");
    let selection = if a.meta { Selection::Meta } else { Selection::Handover };
    let mut rule = scoop_toss::handover::HandoverRule::default();
    if let Some(r) = &a.rule {
        (rule.radius, rule.pose, rule.joint_speed) = (r[0], r[1], r[2]);
    }
    if let Some(v) = &a.centre {
        rule.centre = [v[0], v[1]];
    }
    if let Some(p) = a.patience {
        rule.patience_ticks = p;
    }
    policy.set_handover_rule(rule);
    policy.set_handback_settle(match &a.handback_settle {
        _ if a.no_handback_settle => None,
        Some(v) => Some(scoop_toss::policy::HandbackSettle { tilt: v[0].to_radians(), ticks: v[1] as u32 }),
        None => Some(scoop_toss::policy::HandbackSettle::MEASURED),
    });
    let start_ramp = a.start_ramp.filter(|&t| t > 0);
    policy.set_start_ramp(start_ramp);
    // The directory's walk network, as the controller loads it.
    if !a.no_walk && a.walk.is_none() {
        let m = p.load_walk(std::path::Path::new(&a.models)).unwrap_or_else(|e| panic!("walk network: {e}"));
        let net = m.map(|m| scoop_toss::policy::PolicyNetwork::with_precision(&m, Role::Approach, p).expect("walk"));
        policy.set_walk(net);
    }
    if a.controller {
        let cfg = scoop_toss::controller::ControllerConfig {
            selector: if a.meta {
                scoop_toss::controller::Selector::Meta
            } else {
                scoop_toss::controller::Selector::Handover
            },
            start_ramp,
            ..Default::default()
        };
        // The policy above (its rule and walk network) under the controller.
        let mut c = scoop_toss::controller::Controller::new(policy.clone(), cfg);
        if let Some(e) = a.trace {
            // One episode through the controller, told tick by tick.
            use scoop_toss::controller::TickInput;
            use scoop_toss::messages::TeleopMsg;
            let seed = a.seed + e;
            let mut w = World::new(scene.clone(), seed);
            let mut seq = 0;
            let (mut k, mut last) = (0u64, None);
            let mut last_q = scoop_toss::robot::DEFAULT_POSE;
            let step = scoop_toss::controller::max_step();
            let report = scoop_sim::serve::run_episode(
                &mut w,
                (e as u32, seed),
                &mut seq,
                || 0,
                |state, objects| {
                    let cmd = c.tick(&TickInput { state, objects, teleop: &TeleopMsg::IDLE });
                    let now = c.expert();
                    if k % a.trace_every == 0 || now != last {
                        let t = objects.nearest_uncollected().unwrap_or([f32::NAN; 3]);
                        let g = state.robot_state().projected_gravity();
                        eprintln!(
                            "{:5.2}s mode {} expert {:?}; target base ({:+.2} {:+.2} {:+.2}); gravity {:+.2?}; faults {:#x}",
                            k as f32 * CONTROL_DT, cmd.mode, now.map(|x| x.name()), t[0], t[1], t[2], g, cmd.fault_flags
                        );
                    }
                    let limited: Vec<usize> =
                        (0..NUM_JOINTS).filter(|&j| (cmd.q_target[j] - last_q[j]).abs() >= step[j] * 0.999).collect();
                    if !limited.is_empty() && cmd.kp[0] > 0.0 {
                        eprintln!("{:5.2}s rate limit on joints {limited:?}", k as f32 * CONTROL_DT);
                    }
                    last_q = cmd.q_target;
                    if cmd.fault_flags != 0 {
                        let m = |v: &[f32]| v.iter().fold(0f32, |a, x| a.max(x.abs()));
                        eprintln!(
                            "        fault state: max |dq| {:.1} (joint {:?}), max |gyro| {:.1}, max |accel| {:.1}, |quat|^2 {:.3}, q {:+.2?}",
                            m(&state.dq),
                            state.dq.iter().map(|x| x.abs()).enumerate().max_by(|a, b| a.1.total_cmp(&b.1)).map(|x| x.0),
                            m(&state.gyro),
                            m(&state.accel),
                            state.orientation.iter().map(|x| x * x).sum::<f32>(),
                            state.q
                        );
                    }
                    last = now;
                    k += 1;
                    Ok(Some(cmd))
                },
                |_, _| {},
                |_| {},
            )
            .expect("in-process");
            print_report(&report);
            return;
        }
        let r = scoop_sim::serve::in_process(&scene, a.seed, a.episodes as u32, &mut c);
        r.iter().for_each(print_report);
        let loaded: u32 = r.iter().map(|e| e.loaded).sum();
        let falls = r.iter().filter(|e| e.fell).count();
        println!("{} episodes through the controller: {loaded} loaded, {falls} ended in a fall", a.episodes);
        let f = c.counters().faults;
        println!(
            "fault ticks: {}",
            scoop_toss::controller::Fault::ALL
                .iter()
                .map(|x| format!("{x:?} {}", f[*x as usize]))
                .collect::<Vec<_>>()
                .join(", ")
        );
        return;
    }
    let motion = a.scoop_motion.as_ref().map(|f| scoop_sim::tasks::scripted::Motion::read(f).expect("motion file"));
    let stories: Vec<Story> = (0..a.episodes)
        .into_par_iter()
        .map(|e| {
            let seed = a.seed + e;
            let mut policy = policy.clone();
            let mut w = World::new(scene.clone(), seed);
            let mut info = w.reset(seed);
            for _ in 0..a.stand_first {
                info = w.step(&[0.0; NUM_JOINTS]);
            }
            let (mut last, mut since, mut k) = (Expert::Approach, 0u64, 0u64);
            let mut walk =
                a.walk.as_ref().map(|p| scoop_sim::load_network(p, Role::Approach, Precision::F32).expect("walk model"));
            let (mut story, mut handovers, mut handbacks, mut loads_at_start) = (String::new(), 0u32, 0u32, 0u32);
            let mut split = Split::default();
            // The fall's context: the ready-point distance at the last tick
            // and the trunk's tilt (deg) over the last second's ticks.
            let (mut last_d, mut tilts) = (0f32, std::collections::VecDeque::with_capacity(51));
            // Each hand-back's tilt (deg), and whether a fall came within 3 s
            // of it.
            let mut backs: Vec<(f32, bool)> = Vec::new();
            // During a scoop_toss turn: whether the target sat in the scoop
            // at some tick, and the highest it rose (m above its rest).
            let (mut scooped, mut peak, mut turn_target) = (false, 0f32, None);
            // Where a tossed target came down through the tray's rim height
            // (base frame, m off the tray floor's centre).
            let mut rim: Option<[f32; 2]> = None;
            let mut prev_z = f32::NAN;
            let mut close_ticks = 0u32;
            let (mut stuck_ticks, mut forced_left) = (0u32, 0u32);
            let mut motion_start: Option<u64> = None;
            while info.done.is_none() {
                let mut step = if forced_left > 0 {
                    forced_left -= 1;
                    policy.step(&info.observation, Selection::Forced(Expert::ScoopToss))
                } else {
                    policy.step(&info.observation, selection)
                };
                let (d, _, _) = scoop_toss::handover::measure(&info.observation);
                if let Some(sc) = &a.stuck_scoop {
                    stuck_ticks = if step.expert == Expert::Approach && d < sc[1] { stuck_ticks + 1 } else { 0 };
                    if stuck_ticks as f32 > sc[0] {
                        stuck_ticks = 0;
                        forced_left = 129;
                        policy.reset_handover();
                        step = policy.step(&info.observation, Selection::Forced(Expert::ScoopToss));
                    }
                }
                if let Some(u) = &a.unstick {
                    close_ticks = if step.expert == Expert::Approach && d < 0.3 { close_ticks + 1 } else { 0 };
                    if close_ticks as f32 > u[0]
                        && let Some(t) = info.target
                    {
                        w.defer_target(t, (u[1] / CONTROL_DT) as u32);
                        policy.reset_handover();
                        close_ticks = 0;
                        story.push_str(&format!(" {:.1}s deferred the target;", k as f32 * CONTROL_DT));
                    }
                }
                last_d = d;
                let g = &info.observation.0[scoop_toss::observation::GRAVITY];
                tilts.push_back(scoop_sim::physics::metrics::tilt([g[0], g[1], g[2]]).to_degrees());
                if tilts.len() > 50 {
                    tilts.pop_front();
                }
                if step.expert == Expert::ScoopToss {
                    split.scoop_toss += 1;
                } else {
                    split.bands[[0.3, 0.15, 0.045].iter().take_while(|&&b| d < b).count()] += 1;
                    if d < 0.15 {
                        let (ahead, left) = scoop_toss::handover::level_target(&info.observation);
                        let r = scoop_toss::kinematics::ready_point();
                        let cell = |v: f32| (v * 50.0).floor() as i32;
                        *split.near.entry((cell(ahead - r[0]), cell(left - r[1]))).or_default() += 1;
                    }
                }
                if let Some(far) = walk.as_mut()
                    && step.expert == Expert::Approach
                    && d > a.walk_distance
                {
                    far.run(&info.observation, &mut step.action);
                }
                if step.expert != last {
                    let t = k as f32 * CONTROL_DT;
                    if step.expert == Expert::ScoopToss {
                        handovers += 1;
                        loads_at_start = info.metrics.loaded_objects;
                        (scooped, peak, turn_target) = (false, 0.0, info.target);
                        (rim, prev_z) = (None, f32::NAN);
                        // Where the simulator sees the cube and the trunk.
                        let (e, v) = match info.target {
                            Some(i) => scoop_sim::tasks::approach::arrival_error(&w, i),
                            None => ([f32::NAN; 2], f32::NAN),
                        };
                        let pose = scoop_sim::tasks::approach::pose_error(&info.state.q);
                        // The cube's yaw against the trunk's heading, folded
                        // into (-45, 45] degrees (a cube is the same every 90).
                        let yaw = info.target.map_or(f32::NAN, |i| {
                            let rel = scoop_sim::physics::world::heading(w.object_state(i).pose.rotation)
                                - scoop_sim::physics::world::heading(w.trunk_pose().rotation);
                            let q = core::f32::consts::FRAC_PI_2;
                            (rel - q * (rel / q).round()).to_degrees()
                        });
                        story += &format!(
                            " {t:.1}s hand-over (cube {:+.0} {:+.0} cm off the ready point, yaw {yaw:+.0} deg, trunk {v:.2} m/s, pose {pose:.2});",
                            100.0 * e[0],
                            100.0 * e[1]
                        );
                    } else {
                        handbacks += 1;
                        backs.push((tilts.back().copied().unwrap_or(0.0), false));
                        let got = info.metrics.loaded_objects > loads_at_start;
                        let pose = scoop_sim::tasks::approach::pose_error(&info.state.q);
                        if !got {
                            split.misses[miss_class(scooped, rim)] += 1;
                        }
                        let how = if got {
                            String::new()
                        } else {
                            let at = rim.map_or(String::new(), |r| {
                                format!(", down through the rim {:+.0} {:+.0} cm off the tray", 100.0 * r[0], 100.0 * r[1])
                            });
                            format!(
                                ", {}, rose {:.0} cm{at}",
                                if scooped { "scooped" } else { "never in the scoop" },
                                100.0 * peak
                            )
                        };
                        story += &format!(" {t:.1}s {} (pose {pose:.2}{how});", if got { "loaded" } else { "missed" });
                    }
                    last = step.expert;
                    since = 0;
                }
                if let Some(m) = &motion
                    && step.expert == Expert::ScoopToss
                {
                    if since == 0 {
                        motion_start = None;
                    }
                    let (_, _, speed) = scoop_toss::handover::measure(&info.observation);
                    let due = match &a.motion_trigger {
                        Some(t) => since as f32 >= t[1] || (since as f32 >= t[0] && speed < t[2]),
                        None => since >= a.motion_settle,
                    };
                    if motion_start.is_none() && due {
                        motion_start = Some(since);
                    }
                    step.action = match motion_start {
                        Some(s0) => scoop_sim::tasks::scripted::action_for_targets(&m.targets((since - s0) as usize)),
                        None => [0.0; NUM_JOINTS],
                    };
                }
                if a.trace == Some(e) && k % a.trace_every == 0 {
                    let p = w.trunk_pose();
                    let (d, pose, speed) = scoop_toss::handover::measure(&info.observation);
                    let tw = info.target.map_or([f32::NAN; 3], |i| w.object_position(i));
                    let tb = info.target_in_base;
                    eprintln!(
                        "{:5.1}s {:10} trunk ({:+.2} {:+.2}) yaw {:+.0} deg; target {:?} at ({:+.2} {:+.2} {:+.2}), base ({:+.2} {:+.2} {:+.2}); ready-point distance {:.3} pose {pose:.2} |dq| {speed:.2}; trunk z {:.2} gravity {:+.2?}",
                        k as f32 * CONTROL_DT,
                        step.expert.name(),
                        p.translation[0],
                        p.translation[1],
                        scoop_sim::physics::world::heading(p.rotation).to_degrees(),
                        info.target,
                        tw[0], tw[1], tw[2], tb[0], tb[1], tb[2], d,
                        p.translation[2],
                        &info.observation.0[scoop_toss::observation::GRAVITY]
                    );
                    eprintln!("        on the ground: {}", ground_contacts(&w));
                }
                info = w.step(&step.action);
                if step.expert == Expert::ScoopToss
                    && let Some(i) = turn_target
                {
                    scooped |= scoop_sim::tasks::scripted::object_in_scoop(&w, i);
                    peak = peak.max(w.object_position(i)[2] - scoop_sim::ObjectKind::Cube.rest_height());
                    let b = w.object_in_base(i);
                    let (c, top) = (tray::FLOOR_CENTER, tray::FLOOR_CENTER[2] + tray::WALL_HEIGHT);
                    if rim.is_none() && peak > 0.1 && prev_z >= top && b[2] < top {
                        rim = Some([b[0] - c[0], b[1] - c[1]]);
                    }
                    prev_z = b[2];
                }
                // The controller faults a joint read this far past its limit.
                let over = (0..NUM_JOINTS)
                    .map(|j| (info.state.q[j] - Q_MAX[j]).max(Q_MIN[j] - info.state.q[j]))
                    .fold(f32::MIN, f32::max);
                if over > scoop_toss::controller::Q_MARGIN && (a.trace == Some(e) || a.over_limit) {
                    eprintln!(
                        "{:5.2}s {} a joint {over:.2} rad past its limit: q {:+.2?}",
                        k as f32 * CONTROL_DT,
                        step.expert.name(),
                        info.state.q
                    );
                }
                k += 1;
                since += 1;
            }
            let fell = info.metrics.fell.then_some((last, since));
            if let (Some((Expert::Approach, s)), Some(b)) = (fell, backs.last_mut())
                && s <= 150
            {
                b.1 = true;
            }
            if let Some((e, s)) = fell {
                let who = if e == Expert::Approach && last_d > scoop_toss::handover::WALK_DISTANCE { "walk" } else { "close" };
                let first = tilts.front().copied().unwrap_or(0.0);
                story += &format!(
                    " {:.1}s FELL ({}, {s} steps after the switch; {who}, ready-point distance {last_d:.2} m, tilt {first:.0} deg 1 s before)",
                    k as f32 * CONTROL_DT,
                    e.name()
                );
            }
            (story, info.metrics.loaded_objects, handovers, handbacks, k as u32, fell, split, backs)
        })
        .collect();
    // The switch test: falls within 1 s (50 steps) of a switch, by the
    // expert switched to, and within 3 s: approach's falls after a
    // hand-back mostly come 1.2-1.7 s after it, outside the 1 s window.
    let (mut falls, mut soon, mut within_3s) = ([0u32; 2], [0u32; 2], [0u32; 2]);
    for (e, (story, loaded, handovers, handbacks, steps, fell, _, _)) in stories.iter().enumerate() {
        println!("episode {e}: {loaded} loaded, {handovers} hand-overs, {:.1} s:{story}", *steps as f32 * CONTROL_DT);
        if let Some((x, since)) = fell {
            falls[*x as usize] += 1;
            // scoop_toss runs only after a switch; approach after one once
            // scoop_toss has handed back (the first approach follows none).
            let switched = *x == Expert::ScoopToss || *handbacks > 0;
            if *since <= 50 && switched {
                soon[*x as usize] += 1;
            }
            if *since <= 150 && switched {
                within_3s[*x as usize] += 1;
            }
        }
    }
    let loaded: u32 = stories.iter().map(|s| s.1).sum();
    let handovers: u32 = stories.iter().map(|s| s.2).sum();
    let handbacks: u32 = stories.iter().map(|s| s.3).sum();
    println!(
        "{} episodes: {loaded} loaded in {handovers} hand-overs; falls while approach ran {}, while scoop_toss ran {}",
        a.episodes, falls[0], falls[1]
    );
    println!(
        "switch test: {handovers} switches approach -> scoop_toss, {} falls within 1 s ({} within 3 s); {handbacks} switches scoop_toss -> approach, {} falls within 1 s ({} within 3 s)",
        soon[1], within_3s[1], soon[0], within_3s[0]
    );
    // Falls within 3 s of a hand-back by the hand-back's tilt.
    let bands = [0.0f32, 5.0, 10.0, 15.0, 20.0, 30.0, 180.0];
    let mut by = vec![(0u32, 0u32); bands.len() - 1];
    for (tilt, fell) in stories.iter().flat_map(|s| s.7.iter()) {
        let i = bands.windows(2).position(|b| *tilt >= b[0] && *tilt < b[1]).unwrap_or(0);
        by[i].0 += 1;
        by[i].1 += u32::from(*fell);
    }
    let row: Vec<String> =
        bands.windows(2).zip(&by).map(|(b, (n, f))| format!("{:.0}-{:.0} deg: {f}/{n}", b[0], b[1])).collect();
    println!("falls within 3 s of a hand-back, by the trunk's tilt at it: {}", row.join(", "));
    let mut all = Split::default();
    for s in &stories {
        all.add(&s.6);
    }
    let misses: Vec<String> = MISSES.iter().zip(all.misses).map(|(m, n)| format!("{m} {n}")).collect();
    println!("missed turns (where the tossed target came down through the tray's rim height): {}", misses.join(", "));
    if a.time_split {
        all.print();
    }
}

/// One controller episode's line.
fn print_report(r: &scoop_sim::serve::EpisodeReport) {
    println!("episode {}: {} loaded, {:.1} s{}", r.episode, r.loaded, r.seconds, if r.fell { ", fell" } else { "" });
}

/// The main job's scene, with the down limit, solver settings and changed
/// world asked; an error for a world option out of range.
fn scene(a: &Args) -> scoop_sim::Result<scoop_sim::SceneConfig> {
    let mut s = scoop_sim::physics::config::collect_scene(a.objects);
    s.warmstart_joints = a.warmstart_joints;
    if let Some(i) = a.solver_iterations {
        s.solver_iterations = i;
    }
    if let Some(d) = a.down_limit {
        s.episode.down_limit = d;
    }
    s.dynamics = a.dynamics.dynamics()?;
    Ok(s)
}

/// Names of the robot parts pressing on the ground (trace).
fn ground_contacts(w: &World) -> String {
    let (ph, h) = (w.physics(), w.handles());
    let mut out = Vec::new();
    for p in ph.narrow_phase.contact_pairs_with(h.ground) {
        if p.total_impulse_magnitude() <= 0.0 {
            continue;
        }
        let c = if p.collider1 == h.ground { p.collider2 } else { p.collider1 };
        let name = if let Some(l) = h.feet.iter().position(|&f| f == c) {
            format!("foot {l}")
        } else if c == h.trunk_collider {
            "trunk".into()
        } else if h.tray.contains(&c) {
            "tray".into()
        } else if h.scoop.contains(&c) {
            "scoop".into()
        } else if h.objects.iter().any(|o| o.collider == c) {
            continue;
        } else {
            let body = ph.colliders[c].parent();
            match h.child.iter().position(|&b| Some(b) == body) {
                Some(j) => format!("link of joint {j}"),
                None => "other".into(),
            }
        };
        out.push(name);
    }
    out.join(", ")
}
