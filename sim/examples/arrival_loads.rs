//! The main job's hand-over, measured: the approach expert walks to a cube
//! placed within `--radius` m (as `eval approach` places them) until it
//! hands over, then the scoop_toss expert (or, with `--scoop-toss demo`, the
//! scripted demonstration it was cloned from) takes over in the same world
//! for `--limit` s. Prints where the cube lies at the hand-over and how fast
//! the trunk moves, and how many cubes scoop_toss loads from there: directly,
//! or (with `--settle N`) after holding the default pose N steps first.
//!
//! The hand-over is the paper's success (the scoop centre within
//! `--handover` m, default 10 cm), or with `--arrival RADIUS SPEED` the
//! arrival rule of `tasks::approach::Arrival` (the cube within RADIUS of the
//! ready point, the trunk slower than SPEED).
//!
//! With `--noise STD`, scoop_toss's actions get independent Gaussian noise
//! of that std per joint and step (action units), as PPO's exploration adds
//! it: how much exploration the expert survives.
//!
//! `cargo run -p scoop-sim --release --example arrival_loads -- --approach models/approach.f32.safetensors --settle 25`

use clap::Parser;
use rand::SeedableRng;
use rand_distr::Distribution;
use rayon::prelude::*;
use scoop_sim::physics::world::heading;
use scoop_sim::tasks::approach::{Arrival, arrival_error, pose_error};
use scoop_sim::tasks::scripted::{Motion, action_for_targets, object_from_scoop_tip};
use scoop_sim::{Placement, SceneConfig, World};
use scoop_toss::model::Role;
use scoop_toss::policy::PolicyNetwork;
use scoop_toss::robot::{CONTROL_DT, DEFAULT_POSE, NUM_JOINTS};

#[derive(Parser)]
struct Args {
    /// The approach expert (f32 model file).
    #[arg(long, default_value = "models/approach.f32.safetensors")]
    approach: String,
    /// The scoop_toss expert (f32 model file), or `demo` for a scripted
    /// motion (`--motion`).
    #[arg(long, default_value = "models/scoop_toss.f32.safetensors")]
    scoop_toss: String,
    /// Cubes (episodes), each at its own seed.
    #[arg(long, default_value_t = 100)]
    episodes: u64,
    /// Cubes uniformly within this distance of the base, m.
    #[arg(long, default_value_t = 1.5)]
    radius: f32,
    /// Time scoop_toss gets, s.
    #[arg(long, default_value_t = 3.0)]
    limit: f32,
    /// Steps at the default pose between the hand-over and scoop_toss.
    #[arg(long, default_value_t = 0)]
    settle: usize,
    /// Of the settle, steps spent moving the joint targets linearly from
    /// the measured pose to the default pose (0: the default pose at once).
    #[arg(long, default_value_t = 0)]
    settle_ramp: usize,
    /// Hand over at this scoop-to-cube distance, m (the paper's success).
    #[arg(long, default_value_t = 0.10)]
    handover: f32,
    /// Hand over on the arrival rule instead (POSE default: none).
    #[arg(long, value_names = ["RADIUS", "SPEED", "POSE"], num_args = 2..=3)]
    arrival: Option<Vec<f32>>,
    /// Time approach gets, s.
    #[arg(long, default_value_t = 20.0)]
    approach_time: f32,
    /// With `--scoop-toss demo`: the motion file (`robust_demo_search`'s
    /// JSON; default `scripted::Motion::DEMO`).
    #[arg(long)]
    motion: Option<String>,
    /// Write one row per hand-over (cube from the ready point, yaw,
    /// scooped, loaded, fell) to this CSV file.
    #[arg(long)]
    csv: Option<String>,
    /// Gaussian noise std on scoop_toss's actions (action units).
    #[arg(long, default_value_t = 0.0)]
    noise: f32,
}

/// Cube from the scoop tip (ahead, left), trunk speed, and the cube from
/// the ready point (ahead, left), mean |q - default pose| (rad), mean |dq|
/// (rad/s) at a moment.
type Where = (f32, f32, f32, f32, f32, f32, f32);

struct Handover {
    at: Where,
    /// After the settle.
    settled: Where,
    /// The cube's yaw relative to the trunk's at the hand-over, folded to
    /// 0..45 deg (0: a face towards the scoop lip, 45: an edge).
    yaw_deg: f32,
    /// The cube was in the scoop at some step.
    scooped: bool,
    /// The cube rose above the tray floor's centre (the paper's toss).
    tossed: bool,
    /// The cube from the tray floor's centre (base frame: ahead, left, up)
    /// when it came closest to it, m.
    closest: [f32; 3],
    loaded: bool,
    fell: bool,
}

/// The cube's yaw relative to the trunk's, folded to 0..45 deg.
fn relative_yaw_deg(w: &World) -> f32 {
    let cube = *w.physics().bodies[w.handles().objects[0].body].rotation();
    let d = (heading(cube) - heading(w.trunk_pose().rotation)).to_degrees().rem_euclid(90.0);
    d.min(90.0 - d)
}

fn load(path: &str, role: Role) -> PolicyNetwork {
    scoop_sim::load_network(path, role, scoop_toss::policy::Precision::F32).unwrap_or_else(|e| {
        eprintln!("{e}");
        std::process::exit(1)
    })
}

fn where_now(w: &World) -> Where {
    let (a, l) = object_from_scoop_tip(w, 0);
    let (e, v) = arrival_error(w, 0);
    let s = w.current_info().state;
    let dq = s.dq.iter().map(|v| v.abs()).sum::<f32>() / NUM_JOINTS as f32;
    (a, l, v, e[0], e[1], pose_error(&s.q), dq)
}

fn main() {
    let a = Args::parse();
    let approach = load(&a.approach, Role::Approach);
    let scoop_toss = (a.scoop_toss != "demo").then(|| load(&a.scoop_toss, Role::ScoopToss));
    let motion = match &a.motion {
        Some(p) => Motion::read(p).unwrap_or_else(|e| {
            eprintln!("{e}");
            std::process::exit(1)
        }),
        None => Motion::DEMO,
    };
    let mut cfg =
        SceneConfig { placement: Placement::AroundBase { radius: a.radius, min: 0.3 }, ..SceneConfig::default() };
    cfg.episode.load_time_limit = 600.0;
    cfg.episode.timeout = 600.0;
    let rule = a.arrival.as_deref().map(|r| Arrival::fixed(r[0], r[1], r.get(2).copied().unwrap_or(f32::INFINITY)));
    let handed_over = |w: &World, info: &scoop_sim::StepInfo| match &rule {
        Some(r) => r.reached_in(0, w, 0, &info.state.q),
        None => info.scoop_distance < a.handover,
    };
    let runs: Vec<Option<Handover>> = (0..a.episodes)
        .into_par_iter()
        .map_init(
            || (approach.clone(), scoop_toss.clone()),
            |(ap, st), seed| {
                let mut w = World::new(cfg.clone(), 1000 + seed);
                let mut info = w.current_info();
                let mut act = [0.0; NUM_JOINTS];
                let mut arrived = false;
                for _ in 0..(a.approach_time / CONTROL_DT) as usize {
                    if handed_over(&w, &info) {
                        arrived = true;
                        break;
                    }
                    ap.run(&info.observation, &mut act);
                    info = w.step(&act);
                    if info.fallen {
                        return None;
                    }
                }
                if !arrived {
                    return None;
                }
                let at = where_now(&w);
                let yaw_deg = relative_yaw_deg(&w);
                let mut fell = false;
                let q0 = info.state.q;
                for k in 0..a.settle {
                    let t = ((k + 1) as f32 / a.settle_ramp.max(1) as f32).min(1.0);
                    let q: [f32; NUM_JOINTS] = core::array::from_fn(|j| q0[j] + t * (DEFAULT_POSE[j] - q0[j]));
                    info = w.step(&action_for_targets(&q));
                    fell |= info.fallen;
                }
                let settled = where_now(&w);
                let (mut loaded, mut scooped) = (false, false);
                let mut closest = (f32::INFINITY, [0.0f32; 3]);
                let mut rng = rand::rngs::Xoshiro256PlusPlus::seed_from_u64(seed);
                let noise = rand_distr::Normal::new(0.0f32, a.noise.max(1e-12)).expect("a finite noise std");
                for k in 0..(a.limit / CONTROL_DT) as usize {
                    if loaded || fell {
                        break;
                    }
                    match st {
                        Some(st) => st.run(&info.observation, &mut act),
                        None => act = action_for_targets(&motion.targets(k)),
                    }
                    if a.noise > 0.0 {
                        act.iter_mut().for_each(|v| *v += noise.sample(&mut rng));
                    }
                    info = w.step(&act);
                    loaded |= info.loaded;
                    fell |= info.fallen;
                    scooped |= scoop_sim::tasks::scripted::object_in_scoop(&w, 0);
                    if info.object_tray_distance < closest.0 {
                        let c = scoop_toss::robot::tray::FLOOR_CENTER;
                        let b = info.target_in_base;
                        closest = (info.object_tray_distance, [b[0] - c[0], b[1] - c[1], b[2] - c[2]]);
                    }
                }
                let tossed = info.metrics.toss.is_some();
                Some(Handover { at, settled, yaw_deg, scooped, tossed, closest: closest.1, loaded, fell })
            },
        )
        .collect();
    let arr: Vec<&Handover> = runs.iter().flatten().collect();
    if let Some(path) = &a.csv {
        let mut out = String::from("ready_ahead_m,ready_left_m,trunk_speed_m_s,yaw_deg,scooped,loaded,fell\n");
        for h in &arr {
            out += &format!(
                "{},{},{},{},{},{},{}\n",
                h.at.3, h.at.4, h.at.2, h.yaw_deg, h.scooped as u8, h.loaded as u8, h.fell as u8
            );
        }
        std::fs::write(path, out).unwrap_or_else(|e| panic!("{path}: {e}"));
    }
    let n = arr.len();
    println!("{n} of {} cubes within {} m handed over by approach", a.episodes, a.radius);
    let pct = |f: &dyn Fn(&Handover) -> f32| -> String {
        let mut v: Vec<f32> = arr.iter().map(|h| f(h)).collect();
        v.sort_by(f32::total_cmp);
        if v.is_empty() {
            return "-".into();
        }
        format!("{:.3} {:.3} {:.3}", v[v.len() / 10], v[v.len() / 2], v[v.len() * 9 / 10])
    };
    type Moment = (&'static str, fn(&Handover) -> Where);
    let moments: [Moment; 2] = [("at the hand-over", |h| h.at), ("after the settle", |h| h.settled)];
    for (name, get) in moments {
        println!(
            "{name}, 10/50/90%: cube from the scoop tip ahead {} m, left {} m; from the ready point ahead {} m, left {} m; trunk speed {} m/s; pose error {} rad; joint speed {} rad/s",
            pct(&|h| get(h).0),
            pct(&|h| get(h).1),
            pct(&|h| get(h).3),
            pct(&|h| get(h).4),
            pct(&|h| get(h).2),
            pct(&|h| get(h).5),
            pct(&|h| get(h).6)
        );
    }
    // Where it fails: by the cube's place from the ready point at the
    // hand-over and its yaw, in terciles of the handed-over episodes.
    type Key = (&'static str, fn(&Handover) -> f32);
    let keys: [Key; 3] = [("ready ahead m", |h| h.at.3), ("ready left m", |h| h.at.4), ("cube yaw deg", |h| h.yaw_deg)];
    for (name, key) in keys {
        let mut v: Vec<f32> = arr.iter().map(|h| key(h)).collect();
        v.sort_by(f32::total_cmp);
        if v.len() < 3 {
            break;
        }
        let cuts = [v[v.len() / 3], v[2 * v.len() / 3]];
        let cells: Vec<String> = (0..3)
            .map(|b| {
                let inb: Vec<&&Handover> = arr
                    .iter()
                    .filter(|h| {
                        let x = key(h);
                        (b == 0 || x >= cuts[b - 1]) && (b == 2 || x < cuts[b])
                    })
                    .collect();
                let (lo, hi) = (if b == 0 { v[0] } else { cuts[b - 1] }, if b == 2 { v[v.len() - 1] } else { cuts[b] });
                format!(
                    "[{lo:.3}, {hi:.3}]: {}/{} loaded, {} scooped, {} fell",
                    inb.iter().filter(|h| h.loaded).count(),
                    inb.len(),
                    inb.iter().filter(|h| h.scooped).count(),
                    inb.iter().filter(|h| h.fell).count()
                )
            })
            .collect();
        println!("by {name}: {}", cells.join("; "));
    }
    let missed: Vec<&&Handover> = arr.iter().filter(|h| h.scooped && !h.loaded && !h.fell).collect();
    if !missed.is_empty() {
        let med = |k: usize| {
            let mut v: Vec<f32> = missed.iter().map(|h| h.closest[k]).collect();
            v.sort_by(f32::total_cmp);
            format!("{:.3} {:.3} {:.3}", v[v.len() / 10], v[v.len() / 2], v[v.len() * 9 / 10])
        };
        println!(
            "scooped, not loaded: {} ({} rose above the tray floor's centre); closest to the tray floor's centre, 10/50/90%: ahead {} m, left {} m, up {} m",
            missed.len(),
            missed.iter().filter(|h| h.tossed).count(),
            med(0),
            med(1),
            med(2)
        );
    }
    let scooped = arr.iter().filter(|x| x.scooped).count();
    println!("the cube was in the scoop in {scooped} of {n}, loaded in {}", arr.iter().filter(|x| x.loaded).count());
    let loads = arr.iter().filter(|x| x.loaded).count();
    let falls = arr.iter().filter(|x| x.fell).count();
    println!(
        "{} after the hand-over (settle {} steps, {} s, action noise {}): {loads} of {n} loaded, {falls} fell",
        if scoop_toss.is_some() { "scoop_toss" } else { "the scripted demonstration" },
        a.settle,
        a.limit,
        a.noise
    );
}
