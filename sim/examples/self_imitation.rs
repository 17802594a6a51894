//! Self-imitation of scoop_toss from where approach hands over (filtered
//! behaviour cloning, as in expert iteration): each round rolls the current
//! actor out from the approach expert's hand-over states (`sti::arrival_states`
//! under `--arrival`), with and without action noise, keeps the rollouts that
//! loaded (`imitation::record_successes`), adds them to the data of all
//! rounds and refits the actor from its current weights. Load rates are
//! measured, deterministic, on hand-over states of other seeds than the
//! training ones. Writes the round with the best held-out load rate.
//!
//! A deviation from the paper (PPO alone): PPO from these states stalled,
//! because the clone falls under the exploration noise PPO needs (see
//! `arrival_loads --noise`).
//!
//! `cargo run -p scoop-sim --release --example self_imitation -- OUT.f32.safetensors --start models/handover/scoop_toss.f32.safetensors --approach models/handover/approach.f32.safetensors`

use clap::Parser;
use scoop_sim::starts::imitation::{DemoData, loads_from_states, record_successes, refit};
use scoop_toss::model::{Model, ModelMeta, Role, Weights};
use scoop_toss::policy::PolicyNetwork;

#[derive(Parser)]
struct Args {
    /// Model file to write (f32 safetensors): the best round.
    out: String,
    /// The scoop_toss actor to start from (f32 model file).
    #[arg(long, default_value = "models/handover/scoop_toss.f32.safetensors")]
    start: String,
    /// The approach expert whose hand-over states are the starts.
    #[arg(long, default_value = "models/handover/approach.f32.safetensors")]
    approach: String,
    /// The arrival rule of the hand-over (radius m, trunk speed m/s, pose rad).
    #[arg(long, value_names = ["RADIUS", "SPEED", "POSE"], num_args = 3, default_values_t = [0.045, 0.2, 0.33])]
    arrival: Vec<f32>,
    /// Approach episodes run for training states.
    #[arg(long, default_value_t = 1024)]
    train_episodes: u64,
    /// Approach episodes run for held-out states.
    #[arg(long, default_value_t = 400)]
    eval_episodes: u64,
    /// Rounds.
    #[arg(long, default_value_t = 6)]
    rounds: usize,
    /// Rollouts per state and round (the first without noise).
    #[arg(long, default_value_t = 4)]
    per_state: usize,
    /// Action noise std of the other rollouts (action units).
    #[arg(long, default_value_t = 0.05)]
    noise: f32,
    /// Time to load, s.
    #[arg(long, default_value_t = 3.0)]
    limit: f32,
    /// Steps kept after a load (standing with the cube in the tray).
    #[arg(long, default_value_t = 25)]
    hold: usize,
    /// Epochs of each round's fit over all rounds' data.
    #[arg(long, default_value_t = 10)]
    epochs: usize,
    /// Learning rate of the fit.
    #[arg(long, default_value_t = 3e-4)]
    learning_rate: f32,
    /// Seed of the rollouts' noise and the fit.
    #[arg(long, default_value_t = 7)]
    seed: u64,
}

fn load_model(path: &str) -> Model {
    Model::load(path).unwrap_or_else(|e| {
        eprintln!("{path}: {e}");
        std::process::exit(1)
    })
}

fn main() {
    let a = Args::parse();
    let t = std::time::Instant::now();
    let start = load_model(&a.start);
    let Weights::F32(dense) = &start.weights else {
        eprintln!("{}: f32 weights needed (int8 cannot be trained)", a.start);
        std::process::exit(1)
    };
    let approach = scoop_sim::load_network(&a.approach, Role::Approach, scoop_toss::policy::Precision::F32)
        .unwrap_or_else(|e| {
            eprintln!("{e}");
            std::process::exit(1)
        });
    let rule = (a.arrival[0], a.arrival[1], a.arrival[2]);
    let arrivals = |n, seed| scoop_sim::starts::sti::arrival_states(&approach, rule, 1.5, n, 20.0, seed);
    let train = arrivals(a.train_episodes, 20_000);
    let held_out = arrivals(a.eval_episodes, 90_000);
    println!(
        "{} training and {} held-out hand-over states ({:.0} s)",
        train.len(),
        held_out.len(),
        t.elapsed().as_secs_f32()
    );
    let mut mlp = scoop_ppo::mlp::Mlp::from_dense(dense).expect("an MLP");
    let mut rng = <rand::rngs::Xoshiro256PlusPlus as rand::SeedableRng>::seed_from_u64(a.seed);
    let model_of = |mlp: &scoop_ppo::mlp::Mlp, round: usize| Model {
        meta: ModelMeta::contract(
            Role::ScoopToss,
            format!(
                "self-imitation of {} (round {round}: {} rollouts per hand-over state of {} under arrival {} m, {} m/s, {} rad, noise {}, {} epochs at {} per round, {} s to load)",
                a.start, a.per_state, a.approach, rule.0, rule.1, rule.2, a.noise, a.epochs, a.learning_rate, a.limit
            ),
        ),
        weights: Weights::F32(mlp.to_dense()),
    };
    let mut data = DemoData::default();
    let mut best: Option<(u64, usize)> = None;
    for round in 0..=a.rounds {
        let model = model_of(&mlp, round);
        let net = PolicyNetwork::new(&model, Role::ScoopToss).expect("the actor it fits is a scoop_toss network");
        let eval = loads_from_states(&net, &held_out, a.limit);
        println!(
            "round {round}: held-out {}/{} loaded, {} fell ({:.0} s)",
            eval.loads,
            eval.trials,
            eval.falls,
            t.elapsed().as_secs_f32()
        );
        if best.is_none_or(|(l, _)| eval.loads > l) {
            best = Some((eval.loads, round));
            model.save(&a.out).expect("write the model");
        }
        if round == a.rounds {
            break;
        }
        let d = record_successes(&net, &train, a.per_state, a.noise, a.limit, a.hold, a.seed + round as u64);
        println!("  rollouts: {} of {} loaded, {} fell; {} pairs added", d.loads, d.rollouts, d.falls, d.len());
        data.extend(d);
        let (first, last) = refit(&mut mlp, &data, a.epochs, a.learning_rate, &mut rng);
        println!("  fit on {} pairs: mse {first:.5} -> {last:.5} ({:.0} s)", data.len(), t.elapsed().as_secs_f32());
    }
    let (loads, round) = best.expect("round 0 ran");
    println!("wrote {} (round {round}, {loads}/{} held-out loads)", a.out, held_out.len());
}
