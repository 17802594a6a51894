//! The meta-policy network cloned from the hand-over selector
//! (`scoop_toss::handover`): episodes of the main job's scene (cubes within
//! 5 m, the nearest uncollected one the target) run with the given experts
//! and walk network, every step labelled with the selector's choice; the
//! 49 -> 256 -> 128 -> 64 -> 2 network is fitted to the labels (logit +1
//! for the chosen expert, -1 for the other), then DAgger rounds run the
//! fitted network and label the states it reaches, with the selector kept
//! in step with what ran (see `record`). Writes `meta.{f32,int8}.safetensors`
//! into `--out` and reports objects loaded per episode with the selector
//! and with the network (f32 and int8), over held-out seeds.
//!
//! A deviation from the paper (its meta-policy is trained by PPO on
//! r_toss + b_load_objs): a warm start for that training, and a meta-policy
//! that works with the experts at hand.
//!
//! `cargo run -p scoop-sim --release --example clone_meta -- --experts models/handover --out /tmp/meta`

use clap::Parser;
use rand::SeedableRng;
use rand::rngs::Xoshiro256PlusPlus;
use rayon::prelude::*;
use scoop_sim::World;
use scoop_sim::evaluation::meta::{MetaSummary, run_episodes};
use scoop_toss::handover::{Handover, HandoverRule};
use scoop_toss::model::{Model, Role};
use scoop_toss::observation::OBS_DIM;
use scoop_toss::policy::{Expert, HierarchicalPolicy, Precision, Selection};

#[derive(Parser)]
struct Args {
    /// Directory with the experts' (and a meta's, for its shape) model files.
    #[arg(long, default_value = "models")]
    experts: String,
    /// Directory to write the meta model files into.
    #[arg(long)]
    out: String,
    /// Episodes recorded per round.
    #[arg(long, default_value_t = 24)]
    episodes: usize,
    /// Cubes per episode.
    #[arg(long, default_value_t = 10)]
    objects: usize,
    /// DAgger rounds after the first fit.
    #[arg(long, default_value_t = 2)]
    rounds: usize,
    /// Epochs of each fit.
    #[arg(long, default_value_t = 30)]
    epochs: usize,
    /// Held-out episodes for the report.
    #[arg(long, default_value_t = 12)]
    eval_episodes: usize,
    /// Extra copies of each tick where the selector starts a hand-over (a
    /// few per episode among thousands: without them the clone learns to
    /// keep scoop_toss going but never to start it).
    #[arg(long, default_value_t = 0)]
    start_copies: usize,
}

/// `policy` with its meta network replaced by `meta`.
fn with_meta(policy: &HierarchicalPolicy, meta: &Model, precision: Precision) -> HierarchicalPolicy {
    let mut p = policy.clone();
    p.set_meta(meta, precision).expect("a meta model");
    p
}

/// One episode: (scaled observations, labels, objects loaded), driven by
/// the selector (`by_network` false) or by the policy's meta network.
///
/// The labels come from a selector kept in step with what ran: where the
/// network keeps approach going at a tick the selector starts (or
/// continues) scoop_toss, the label says scoop_toss and the selector's
/// turn ends there, so later ticks are labelled from the robot's actual
/// state rather than from a motion that never ran.
fn record(
    policy: &HierarchicalPolicy,
    by_network: bool,
    objects: usize,
    seed: u64,
    start_copies: usize,
) -> (Vec<f32>, Vec<f32>, u32) {
    let scales = scoop_sim::tasks::training_scales();
    let mut policy = policy.clone();
    let mut rule = Handover::new(HandoverRule::default());
    let mut w = World::new(scoop_sim::physics::config::collect_scene(objects), seed);
    let mut info = w.reset(seed);
    let (mut xs, mut ys) = (Vec::new(), Vec::new());
    let mut previous = Expert::Approach;
    while info.done.is_none() {
        let label = rule.choose(&info.observation);
        let mut x = [0.0; OBS_DIM];
        scales.apply(&info.observation, &mut x);
        let y: &[f32] = if label == Expert::ScoopToss { &[-1.0, 1.0] } else { &[1.0, -1.0] };
        let copies = if label == Expert::ScoopToss && previous == Expert::Approach { 1 + start_copies } else { 1 };
        for _ in 0..copies {
            xs.extend_from_slice(&x);
            ys.extend_from_slice(y);
        }
        let step = policy.step(&info.observation, if by_network { Selection::Meta } else { Selection::Handover });
        if step.expert == Expert::Approach && label == Expert::ScoopToss {
            rule.reset();
        }
        previous = step.expert;
        info = w.step(&step.action);
    }
    (xs, ys, info.metrics.loaded_objects)
}

fn main() {
    let a = Args::parse();
    let t = std::time::Instant::now();
    // The directory's experts and walk network, as the controller loads them.
    let experts = |p| {
        HierarchicalPolicy::load_dir(&a.experts, p).unwrap_or_else(|e| {
            eprintln!("{}: {e}", a.experts);
            std::process::exit(1)
        })
    };
    let (hf, hq) = (experts(Precision::F32), experts(Precision::Int8));
    let mut policy = hq.clone();
    let (mut xs, mut ys) = (Vec::new(), Vec::new());
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(5);
    let mut mlp = scoop_ppo::mlp::Mlp::new(&Role::Meta.dims(), &mut rng);
    let out = std::path::Path::new(&a.out);
    std::fs::create_dir_all(out).expect("output directory");
    for round in 0..=a.rounds {
        let runs: Vec<_> = (0..a.episodes)
            .into_par_iter()
            .map(|e| record(&policy, round > 0, a.objects, 10_000 * (round as u64 + 1) + e as u64, a.start_copies))
            .collect();
        let loaded: u32 = runs.iter().map(|r| r.2).sum();
        for (x, y, _) in runs {
            xs.extend(x);
            ys.extend(y);
        }
        let share = ys.chunks(2).filter(|y| y[1] > 0.0).count() as f32 / (ys.len() / 2) as f32;
        let o = scoop_ppo::regression::FitOptions { epochs: a.epochs, ..Default::default() };
        let curve = scoop_ppo::regression::fit(&mut mlp, &xs, &ys, &o, &mut rng);
        println!(
            "round {round}: {} driving, {:.2} loaded per episode; {} pairs ({:.1}% scoop_toss), fit mse {:.4} -> {:.4}, {:.0} s",
            if round == 0 { "selector" } else { "network" },
            loaded as f32 / a.episodes as f32,
            ys.len() / 2,
            100.0 * share,
            curve[0],
            curve.last().unwrap(),
            t.elapsed().as_secs_f32()
        );
        let prov = format!(
            "behaviour clone of the hand-over selector (scoop_toss::handover, default rule) over {} episodes of {} cubes, {} DAgger rounds, {} extra copies of each hand-over tick, experts from {}",
            a.episodes * (round + 1),
            a.objects,
            round,
            a.start_copies,
            a.experts
        );
        let scales = scoop_sim::tasks::training_scales();
        scoop_sim::training::card::export_models(Role::Meta, &mlp.to_dense(), &scales, &prov, out)
            .expect("write the meta");
        let m = Model::load(out.join(Precision::Int8.file_name(Role::Meta))).expect("written");
        policy = with_meta(&hq, &m, Precision::Int8);
    }
    let mf = Model::load(out.join(Precision::F32.file_name(Role::Meta))).expect("written");
    let mq = Model::load(out.join(Precision::Int8.file_name(Role::Meta))).expect("written");
    for (name, policy, selection) in [
        ("hand-over selector, f32 experts", hf.clone(), Selection::Handover),
        ("hand-over selector, int8 experts", hq.clone(), Selection::Handover),
        ("cloned meta f32", with_meta(&hf, &mf, Precision::F32), Selection::Meta),
        ("cloned meta int8", with_meta(&hq, &mq, Precision::Int8), Selection::Meta),
    ] {
        let s = MetaSummary::of(&run_episodes(&policy, selection, a.objects, a.eval_episodes, 900));
        println!(
            "{name}: {:.2} loaded per episode, time per object {}, scoop_toss {:.0}% of steps, {} falls of {}",
            s.loaded,
            s.time_per_object.map_or("-".into(), |t| format!("{t:.1} s")),
            100.0 * s.scoop_toss_share,
            s.falls,
            s.episodes
        );
    }
}
