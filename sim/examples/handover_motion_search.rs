//! Search the scoop_toss teacher motion on the main job's own hand-overs:
//! run main-job episodes with the shipped set (int8, the hand-over
//! selector with its walk network and hand-back hold), keep a full world
//! snapshot at every switch to scoop_toss (the cubes already in the tray
//! and the trunk's sway included), and let the cross-entropy method
//! (`tasks::motion_search`) move the motion to what loads from those
//! snapshots: each generation's candidates all run the same snapshots, the
//! default pose for `--settle` ticks and then the motion, within the
//! selector's 130-tick turn, as `handover_episodes --scoop-motion` runs it.
//!
//! `robust_demo_search` draws its hand-overs from fresh episodes of the
//! approach expert alone (cubes within 1.5 m, an empty tray); the main job
//! hands over after walks of metres with the tray filling, and its motion
//! loads less there (`handover_episodes --scoop-motion`), hence this pool.
//! Held-out snapshots come from other episodes' seeds.
//!
//! `cargo run -p scoop-sim --release --example handover_motion_search -- --out /tmp/m.json`

use clap::Parser;
use rand::SeedableRng;
use rand::rngs::Xoshiro256PlusPlus;
use rayon::prelude::*;
use scoop_sim::tasks::motion_search::{MotionSearch, Outcome, progress_header, tally, to_motion};
use scoop_sim::tasks::scripted::{Motion, SCOOP_STEPS, action_for_targets, gauss, object_in_scoop};
use scoop_sim::{Snapshot, World};
use scoop_toss::policy::{Expert, HierarchicalPolicy, Precision, Selection};
use scoop_toss::robot::NUM_JOINTS;

#[derive(Parser)]
struct Args {
    /// Directory of the main job's models (int8 files run).
    #[arg(long, default_value = "models/handover")]
    models: String,
    /// The motion to start from (a motion search's JSON).
    #[arg(long, default_value = "sim/assets/park_motion.json")]
    motion: String,
    /// Main-job episodes whose hand-overs make the search's pool.
    #[arg(long, default_value_t = 96)]
    episodes: u64,
    /// Their first seed.
    #[arg(long, default_value_t = 20_000)]
    seed: u64,
    /// Main-job episodes whose hand-overs are held out.
    #[arg(long, default_value_t = 48)]
    held_out_episodes: u64,
    /// Their first seed.
    #[arg(long, default_value_t = 30_000)]
    held_out_seed: u64,
    /// Generations of the search.
    #[arg(long, default_value_t = 30)]
    generations: usize,
    /// Candidates per generation (the mean first).
    #[arg(long, default_value_t = 24)]
    population: usize,
    /// Hand-overs each generation's candidates run (drawn in turn from the pool).
    #[arg(long, default_value_t = 48)]
    starts: usize,
    /// The search's initial std, times `motion_search::initial_sigma`.
    #[arg(long, default_value_t = 0.25)]
    scale: f32,
    /// Ticks at the default pose before the motion (the turn's first ticks).
    #[arg(long, default_value_t = 25)]
    settle: usize,
    /// Gaussian noise of this std on every action of every run (the same
    /// draws for all candidates of a generation): a motion that still loads
    /// under it can be recorded with as much DART noise.
    #[arg(long, default_value_t = 0.0)]
    noise: f32,
    /// The selector's disc centre, m off the ready point (ahead, left;
    /// default `handover::PARK`).
    #[arg(long, value_names = ["AHEAD", "LEFT"], num_args = 2, allow_negative_numbers = true)]
    centre: Option<Vec<f32>>,
    /// Write the final mean here (JSON: scoop, toss, held-out rates).
    #[arg(long)]
    out: Option<String>,
    /// The worlds the hand-over episodes run in, drawn per episode (a
    /// snapshot keeps its world): a motion searched on them must load
    /// with its targets late or the feet slipping. Default nominal.
    #[command(flatten)]
    worlds: scoop_sim::evaluation::RandomizationArgs,
}

/// Ticks of the selector's scoop_toss turn (`HandoverRule::scoop_ticks`).
const TURN: usize = 130;

/// A hand-over of the main job: the world as scoop_toss's turn begins, and
/// the turn's target.
#[derive(Clone)]
struct Handover {
    world: Snapshot,
    target: usize,
}

/// The hand-overs of main-job episodes `seeds` with the shipped set, each
/// with a full turn left before the episode's time runs out.
fn handovers(
    policy: &HierarchicalPolicy,
    scene: &scoop_sim::SceneConfig,
    seeds: std::ops::Range<u64>,
) -> Vec<Handover> {
    let last_start = (scene.episode.timeout / scoop_toss::robot::CONTROL_DT) as u64 - TURN as u64;
    let per: Vec<Vec<Handover>> = seeds
        .into_par_iter()
        .map(|seed| {
            let mut policy = policy.clone();
            let mut w = World::new(scene.clone(), seed);
            let mut info = w.reset(seed);
            let (mut last, mut k, mut out) = (Expert::Approach, 0u64, Vec::new());
            while info.done.is_none() {
                let step = policy.step(&info.observation, Selection::Handover);
                if step.expert == Expert::ScoopToss
                    && last == Expert::Approach
                    && k <= last_start
                    && let Some(target) = info.target
                {
                    out.push(Handover { world: w.snapshot(), target });
                }
                last = step.expert;
                info = w.step(&step.action);
                k += 1;
            }
            out
        })
        .collect();
    per.into_iter().flatten().collect()
}

/// One turn of motion `m` from hand-over `h`: (loaded, the target in the
/// scoop when the scoop ended, fell).
fn run(w: &mut World, h: &Handover, m: &Motion, settle: usize, noise: (f32, u64)) -> (bool, bool, bool) {
    w.restore(&h.world);
    let before = w.current_info().metrics.loaded_objects;
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(noise.1);
    let mut scooped = false;
    for k in 0..TURN {
        let mut a = match k.checked_sub(settle) {
            Some(j) => action_for_targets(&m.targets(j)),
            None => [0.0; NUM_JOINTS],
        };
        if noise.0 > 0.0 {
            a.iter_mut().for_each(|v| *v += noise.0 * gauss(&mut rng));
        }
        let info = w.step(&a);
        if k + 1 == settle + SCOOP_STEPS {
            scooped = object_in_scoop(w, h.target);
        }
        if info.metrics.loaded_objects > before {
            return (true, scooped, false);
        }
        if info.metrics.fell || info.done.is_some() {
            return (false, scooped, info.metrics.fell);
        }
    }
    (false, scooped, false)
}

/// Per motion: (loads, scooped, falls) over the hand-overs.
fn score(ms: &[Motion], hs: &[Handover], settle: usize, noise: (f32, u64)) -> Vec<Outcome> {
    let jobs: Vec<(usize, usize)> = (0..ms.len()).flat_map(|i| (0..hs.len()).map(move |j| (i, j))).collect();
    let scene = scoop_sim::physics::config::collect_scene(10);
    let r: Vec<(bool, bool, bool)> = jobs
        .par_iter()
        .map_init(
            || World::new(scene.clone(), 0),
            |w, &(i, j)| run(w, &hs[j], &ms[i], settle, (noise.0, noise.1 ^ ((j as u64) << 20))),
        )
        .collect();
    tally(ms.len(), &jobs, &r)
}

fn main() -> anyhow::Result<()> {
    let a = Args::parse();
    let t = std::time::Instant::now();
    let mut policy = HierarchicalPolicy::load_dir(&a.models, Precision::Int8)?;
    if let Some(c) = &a.centre {
        policy.set_handover_rule(scoop_toss::handover::HandoverRule {
            centre: [c[0], c[1]],
            ..scoop_toss::handover::HandoverRule::default()
        });
    }
    let start = Motion::read(&a.motion)?;
    // The main job's scene in the worlds asked for.
    let scene = a.worlds.applied_to(scoop_sim::physics::config::collect_scene(10))?;
    let pool = handovers(&policy, &scene, a.seed..a.seed + a.episodes);
    let held = handovers(&policy, &scene, a.held_out_seed..a.held_out_seed + a.held_out_episodes);
    anyhow::ensure!(!pool.is_empty() && !held.is_empty(), "no hand-overs in the episodes");
    println!("{} hand-overs for the search, {} held out ({:.0} s)", pool.len(), held.len(), t.elapsed().as_secs_f32());
    let base = score(&[start], &held, a.settle, (0.0, 0))[0];
    println!("{} on the held-out hand-overs: loads {} scooped {} falls {}", a.motion, base.0, base.1, base.2);
    let mut search = MotionSearch::new(&start, a.scale);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(a.seed);
    println!("{}", progress_header(a.starts));
    for g in 0..a.generations {
        let starts: Vec<Handover> = (0..a.starts).map(|i| pool[(g * a.starts + i) % pool.len()].clone()).collect();
        let (mean, best) =
            search.generation(&mut rng, a.population, |ms| score(ms, &starts, a.settle, (a.noise, g as u64 + 1)));
        println!("{}", search.progress(g, mean, best, t.elapsed().as_secs_f32()));
    }
    let m = to_motion(&search.mean);
    let r = score(&[m], &held, a.settle, (0.0, 0))[0];
    println!(
        "final mean on the {} held-out hand-overs: loads {} scooped {} falls {} (start: {} {} {}; {:.0} s)",
        held.len(),
        r.0,
        r.1,
        r.2,
        base.0,
        base.1,
        base.2,
        t.elapsed().as_secs_f32()
    );
    if let Some(p) = &a.out {
        let mut line = m.to_json();
        line["held_out"] = serde_json::json!({"placements": held.len(), "loads": r.0, "scooped": r.1, "falls": r.2});
        line["start_held_out"] =
            serde_json::json!({"motion": a.motion, "loads": base.0, "scooped": base.1, "falls": base.2});
        line["hand_over"] = serde_json::json!({
            "main_job": a.models, "centre": a.centre, "episodes": a.episodes, "seed": a.seed, "settle": a.settle,
            "generations": a.generations, "population": a.population, "starts": a.starts, "scale": a.scale,
            "latency_ms_range": a.worlds.latency_ms_range, "friction_range": a.worlds.friction_range
        });
        line["action_noise"] = a.noise.into();
        std::fs::write(p, format!("{line}\n"))?;
        println!("wrote {p}");
    }
    Ok(())
}
