//! DAgger for scoop_toss on the main job's own hand-overs: the clone of an
//! open-loop motion loads less than the motion itself once it drifts from
//! the states it was cloned on (`handover_episodes --scoop-motion`), so
//! each round runs main-job episodes (the hand-over selector, approach and
//! its walk network, 10 cubes), lets the motion (with DART noise, share
//! `beta`) or the learner (the rest) run each scoop_toss turn, labels every
//! tick of every turn with the motion's action at the same tick of the turn,
//! adds the pairs to all rounds' data and refits the learner from its
//! current weights. Each round's learner is measured, deterministic, on
//! held-out episodes (f32 and int8, the seeds `handover_episodes` uses by
//! default), and the round that loads the most in int8 is written.
//!
//! A deviation from the paper (PPO alone), as the clone it refines: the
//! labels are the motion's, not a reward's.
//!
//! `cargo run -p scoop-sim --release --example dagger_handover -- OUT.f32.safetensors`

use clap::Parser;
use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};
use rand_distr::{Distribution, Normal};
use rayon::prelude::*;
use scoop_sim::World;
use scoop_sim::starts::imitation::{DemoData, refit};
use scoop_sim::tasks::scripted::{Motion, action_for_targets};
use scoop_toss::model::{Model, ModelMeta, Role, Weights};
use scoop_toss::observation::OBS_DIM;
use scoop_toss::policy::{Expert, HierarchicalPolicy, Precision, Selection};
use scoop_toss::robot::{ACTION_CLIP, NUM_JOINTS};

#[derive(Parser)]
struct Args {
    /// Model file to write (f32 safetensors): the best round.
    out: String,
    /// Directory of the main job's models (approach, its walk network, meta).
    #[arg(long, default_value = "models/handover")]
    models: String,
    /// The scoop_toss actor to start from (f32; default the directory's).
    #[arg(long)]
    start: Option<String>,
    /// The teacher: an open-loop motion (`robust_demo_search` JSON).
    #[arg(long, default_value = "sim/assets/park_motion.json")]
    motion: String,
    /// Ticks at the default pose before the motion (as it was searched).
    #[arg(long, default_value_t = 25)]
    settle: u64,
    /// Rounds.
    #[arg(long, default_value_t = 6)]
    rounds: usize,
    /// Training episodes per round (100 s each, 10 cubes).
    #[arg(long, default_value_t = 96)]
    episodes: u64,
    /// Held-out episodes (seeds 900..).
    #[arg(long, default_value_t = 48)]
    eval_episodes: u64,
    /// Share of turns the teacher runs in round 0; it halves each round.
    #[arg(long, default_value_t = 1.0)]
    beta: f32,
    /// Keep the teacher's share at `--beta` every round (DART on the main
    /// job's hand-overs) instead of halving it.
    #[arg(long)]
    keep_beta: bool,
    /// Layers whose weights get a second int8 digit in each round's int8
    /// file (`scoop-model quantize --two-digit-weights`); the inputs of
    /// layers 0 and 2 get two digits either way.
    #[arg(long, value_delimiter = ',')]
    two_digit_weights: Vec<usize>,
    /// Leave out the pairs of a turn in which the robot fell.
    #[arg(long)]
    drop_falls: bool,
    /// Noise std (action units) on the teacher's actions when it runs.
    #[arg(long, default_value_t = 0.05)]
    noise: f32,
    /// Epochs of each round's fit over all rounds' data.
    #[arg(long, default_value_t = 10)]
    epochs: usize,
    /// Learning rate of the fit.
    #[arg(long, default_value_t = 3e-4)]
    learning_rate: f32,
    /// Seed of the noise, the turn draws and the fit.
    #[arg(long, default_value_t = 7)]
    seed: u64,
    /// The worlds every episode (recorded and held out) runs in, drawn per
    /// episode (`--latency-ms-range 0 20`: the clone learns the teacher's
    /// actions with its targets late). Default nominal.
    #[command(flatten)]
    worlds: scoop_sim::evaluation::RandomizationArgs,
    /// The main job's scene in those worlds (set in `main` from the
    /// options, once).
    #[arg(skip)]
    scene: scoop_sim::SceneConfig,
    /// Only measure the start actor: its mean |action - teacher's label|
    /// by tick of the turn, in turns that loaded and turns that missed.
    #[arg(long)]
    diagnose: bool,
}

/// Ticks of a turn per bin of the diagnosis.
const BIN: u64 = 10;
/// Bins of the diagnosis (a turn is 130 ticks).
const BINS: usize = 14;

/// What one episode gave: its pairs, objects loaded, hand-overs, a fall.
struct Episode {
    data: DemoData,
    loaded: u32,
    handovers: u32,
    fell: bool,
    /// Sum of mean |action - label| and ticks, by bin of the turn's tick,
    /// for turns that loaded (0) and missed (1), where the policy ran.
    errors: [[(f64, u64); BINS]; 2],
}

/// One main-job episode. In each scoop_toss turn the teacher runs (noised)
/// with probability `beta`, else the policy's own scoop_toss; with
/// `record`, every tick of every turn is kept with the teacher's label.
fn episode(policy: &HierarchicalPolicy, m: &Motion, a: &Args, seed: u64, beta: f32, record: bool) -> Episode {
    let scales = scoop_sim::tasks::training_scales();
    let mut policy = policy.clone();
    let mut w = World::new(a.scene.clone(), seed);
    let mut info = w.reset(seed);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed ^ a.seed.wrapping_mul(0x9E37_79B9_7F4A_7C15));
    let normal = Normal::new(0.0f32, a.noise.max(1e-12)).expect("finite std");
    let (mut last, mut since, mut teacher) = (Expert::Approach, 0u64, false);
    let mut e = Episode { data: DemoData::default(), loaded: 0, handovers: 0, fell: false, errors: Default::default() };
    let (mut turn, mut loads_before) = ([(0f64, 0u64); BINS], 0);
    // The current turn's pairs, kept once the turn ends (or the episode
    // ends without a fall in it).
    let mut pending = DemoData::default();
    while info.done.is_none() {
        let mut step = policy.step(&info.observation, Selection::Handover);
        if step.expert != last {
            if step.expert == Expert::ScoopToss {
                e.handovers += 1;
                since = 0;
                teacher = rng.random::<f32>() < beta;
                (turn, loads_before) = ([(0.0, 0); BINS], info.metrics.loaded_objects);
            } else {
                e.data.extend(std::mem::take(&mut pending));
                let class = (info.metrics.loaded_objects == loads_before) as usize;
                for (acc, t) in e.errors[class].iter_mut().zip(turn) {
                    (acc.0, acc.1) = (acc.0 + t.0, acc.1 + t.1);
                }
            }
            last = step.expert;
        }
        if step.expert == Expert::ScoopToss {
            let label = match since.checked_sub(a.settle) {
                Some(j) => action_for_targets(&m.targets(j as usize)),
                None => [0.0; NUM_JOINTS],
            };
            if record {
                let mut x = [0.0; OBS_DIM];
                scales.apply(&info.observation, &mut x);
                pending.obs.extend_from_slice(&x);
                pending.actions.extend_from_slice(&label);
            }
            if !teacher {
                let err = step.action.iter().zip(&label).map(|(x, y)| (x - y).abs()).sum::<f32>() / NUM_JOINTS as f32;
                let b = &mut turn[((since / BIN) as usize).min(BINS - 1)];
                (b.0, b.1) = (b.0 + err as f64, b.1 + 1);
            }
            if teacher {
                step.action = label.map(|v| (v + normal.sample(&mut rng)).clamp(-ACTION_CLIP, ACTION_CLIP));
            }
            since += 1;
        }
        info = w.step(&step.action);
    }
    e.loaded = info.metrics.loaded_objects;
    e.fell = info.metrics.fell;
    if !(e.fell && a.drop_falls) {
        e.data.extend(pending);
    }
    e
}

/// Episodes `seeds`, in parallel: their pairs joined, loads, hand-overs, falls.
fn episodes(
    policy: &HierarchicalPolicy,
    m: &Motion,
    a: &Args,
    seeds: std::ops::Range<u64>,
    beta: f32,
    record: bool,
) -> Episode {
    let runs: Vec<Episode> = seeds.into_par_iter().map(|s| episode(policy, m, a, s, beta, record)).collect();
    let mut all =
        Episode { data: DemoData::default(), loaded: 0, handovers: 0, fell: false, errors: Default::default() };
    let mut falls = 0;
    for r in runs {
        for (acc, x) in all.errors.iter_mut().flatten().zip(r.errors.iter().flatten()) {
            (acc.0, acc.1) = (acc.0 + x.0, acc.1 + x.1);
        }
        all.loaded += r.loaded;
        all.handovers += r.handovers;
        falls += r.fell as usize;
        all.data.extend(r.data);
    }
    all.data.falls = falls;
    all
}

fn main() -> anyhow::Result<()> {
    let mut a = Args::parse();
    a.scene = a.worlds.applied_to(scoop_sim::physics::config::collect_scene(10))?;
    let t = std::time::Instant::now();
    let dir = std::path::Path::new(&a.models);
    let load = |p: std::path::PathBuf| Model::load(&p).map_err(|e| anyhow::anyhow!("{}: {e}", p.display()));
    let start_path = a.start.clone().map_or_else(|| dir.join(Precision::F32.file_name(Role::ScoopToss)), Into::into);
    let start = load(start_path.clone())?;
    let Weights::F32(dense) = &start.weights else {
        anyhow::bail!("{}: f32 weights needed (int8 cannot be trained)", start_path.display());
    };
    let motion = Motion::read(&a.motion)?;
    // The main job's other networks, in both precisions.
    let others = |p: Precision| -> anyhow::Result<(Model, Model, Option<scoop_toss::policy::PolicyNetwork>)> {
        let walk = p.load_walk(dir).map_err(|e| anyhow::anyhow!("walk network: {e}"))?;
        let walk =
            walk.map(|m| scoop_toss::policy::PolicyNetwork::with_precision(&m, Role::Approach, p)).transpose()?;
        Ok((load(dir.join(p.file_name(Role::Meta)))?, load(dir.join(p.file_name(Role::Approach)))?, walk))
    };
    let (f32s, int8s) = (others(Precision::F32)?, others(Precision::Int8)?);
    let policy_with = |scoop_toss: &Model, p: Precision| -> anyhow::Result<HierarchicalPolicy> {
        let (meta, approach, walk) = if p == Precision::Int8 { &int8s } else { &f32s };
        let mut h = HierarchicalPolicy::with_precision(meta, approach, scoop_toss, p)?;
        h.set_walk_with_hold(walk.clone());
        Ok(h)
    };
    let model_of = |mlp: &scoop_ppo::mlp::Mlp, round: usize| Model {
        meta: ModelMeta::contract(
            Role::ScoopToss,
            format!(
                "DAgger of {} on the main job's hand-overs of {} (round {round}: teacher {} after {} ticks at the default pose, {} episodes a round, teacher share {} {}, noise {}, {} epochs at {} per round; worlds {})",
                start_path.display(),
                a.models,
                a.motion,
                a.settle,
                a.episodes,
                a.beta,
                if a.keep_beta { "every round" } else { "halving" },
                a.noise,
                a.epochs,
                a.learning_rate,
                a.scene.randomization.map_or("nominal".to_string(), |r| format!("{r:?}"))
            ),
        ),
        weights: Weights::F32(mlp.to_dense()),
    };
    let mut mlp = scoop_ppo::mlp::Mlp::from_dense(dense).map_err(|e| anyhow::anyhow!("{e}"))?;
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(a.seed);
    let mut data = DemoData::default();
    let mut best: Option<(u32, usize)> = None;
    let held_out = 900..900 + a.eval_episodes;
    if a.diagnose {
        let f = episodes(&policy_with(&start, Precision::F32)?, &motion, &a, held_out, 0.0, false);
        println!("{} loaded in {} hand-overs; mean |action - label| by tick of the turn:", f.loaded, f.handovers);
        for b in 0..BINS {
            let m = |c: usize| f.errors[c][b].0 / f.errors[c][b].1.max(1) as f64;
            println!(
                "  ticks {:3}..{:3}: loaded {:.4}, missed {:.4}",
                b as u64 * BIN,
                (b as u64 + 1) * BIN,
                m(0),
                m(1)
            );
        }
        return Ok(());
    }
    for round in 0..=a.rounds {
        let model = model_of(&mlp, round);
        model.save(format!("{}.round{round}", a.out))?;
        let int8 = scoop_toss::quantize::with_weight_digits(
            &model,
            scoop_toss::quantize::quantize_model_with(&model, &[0, 2])?,
            &a.two_digit_weights,
        )?;
        let f = episodes(&policy_with(&model, Precision::F32)?, &motion, &a, held_out.clone(), 0.0, false);
        let q = episodes(&policy_with(&int8, Precision::Int8)?, &motion, &a, held_out.clone(), 0.0, false);
        let all = scoop_toss::quantize::with_weight_digits(&model, int8.clone(), &[0, 1, 2, 3])?;
        let q4 = episodes(&policy_with(&all, Precision::Int8)?, &motion, &a, held_out.clone(), 0.0, false);
        println!(
            "  int8 with a second weight digit in every layer: {} in {}, {} falls",
            q4.loaded, q4.handovers, q4.data.falls
        );
        println!(
            "round {round}: held-out {} episodes: f32 {} loaded in {} hand-overs, {} falls; int8 {} in {}, {} falls ({:.0} s)",
            a.eval_episodes,
            f.loaded,
            f.handovers,
            f.data.falls,
            q.loaded,
            q.handovers,
            q.data.falls,
            t.elapsed().as_secs_f32()
        );
        if best.is_none_or(|(l, _)| q.loaded > l) {
            best = Some((q.loaded, round));
            model.save(&a.out)?;
        }
        if round == a.rounds {
            break;
        }
        let beta = if a.keep_beta { a.beta } else { a.beta * 0.5f32.powi(round as i32) };
        let seeds = 10_000 + round as u64 * a.episodes;
        let d = episodes(&policy_with(&model, Precision::F32)?, &motion, &a, seeds..seeds + a.episodes, beta, true);
        println!(
            "  {} episodes at teacher share {beta:.3}: {} loaded in {} hand-overs, {} falls; {} pairs added",
            a.episodes,
            d.loaded,
            d.handovers,
            d.data.falls,
            d.data.len()
        );
        data.extend(d.data);
        let (first, last) = refit(&mut mlp, &data, a.epochs, a.learning_rate, &mut rng);
        println!("  fit on {} pairs: mse {first:.5} -> {last:.5} ({:.0} s)", data.len(), t.elapsed().as_secs_f32());
    }
    let (loads, round) = best.expect("round 0 ran");
    println!("wrote {} (round {round}, {loads} loaded in int8 on the held-out episodes)", a.out);
    Ok(())
}
