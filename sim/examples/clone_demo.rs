//! Behaviour cloning of the scripted demonstration (ground scoop, then toss)
//! into the scoop_toss actor (`scoop_sim::starts::imitation`), as a warm start for
//! PPO: records DART-noised rollouts, fits the 49 -> 256 -> 128 -> 64 -> 12
//! actor, writes it as a scoop_toss model file, and reports how the clone
//! does from every demonstration state and from settled ground starts
//! (deterministic, and with the action noise PPO will add).
//!
//! Rollouts start from the demonstration's first state, or with
//! `--settled-radius R` from settled ground starts as training draws them
//! (the cube anywhere in the disc of R m, at any yaw). With a library
//! (`scoop_basin`'s JSON lines: cube offset and motion), each of its motions
//! adds `--per-motion` rollouts at its own cube offset.
//!
//! With `--arrival RADIUS SPEED` (and `--approach`), rollouts also start
//! where the approach expert hands over under that arrival rule
//! (`sti::arrival_states`), holding the default pose `--arrival-settle`
//! steps before the motion.
//!
//! `cargo run -p scoop-sim --release --example clone_demo -- OUT.f32.safetensors [--noise 0.3] [--rollouts 512] [--epochs 150] [--settled-radius 0.02]`

use clap::Parser;
use scoop_sim::starts::imitation::{RecordStart, clone_actor, record_motion};
use scoop_sim::tasks::scripted::{DEMO_STATES, Motion};
use scoop_toss::model::{Model, ModelMeta, Role, Weights};
use scoop_toss::policy::PolicyNetwork;

#[derive(Parser)]
struct Args {
    /// Model file to write (f32 safetensors).
    out: String,
    /// DART noise std on the executed actions (action units).
    #[arg(long, default_value_t = 0.5)]
    noise: f32,
    /// Rollouts of the demonstration.
    #[arg(long, default_value_t = 256)]
    rollouts: usize,
    /// Epochs of the fit.
    #[arg(long, default_value_t = 60)]
    epochs: usize,
    /// Start the rollouts from settled ground starts with the cube in this
    /// disc (m) instead of the demonstration's first state.
    #[arg(long)]
    settled_radius: Option<f32>,
    /// Also record as many rollouts from dropped ground starts (the paper's
    /// placement: the robot lands first) with the cube in this disc (m).
    #[arg(long)]
    dropped_radius: Option<f32>,
    /// Disc radius (m) of the settled ground starts the clone is measured on.
    #[arg(long, default_value_t = 0.02)]
    eval_radius: f32,
    /// A motion library (JSON lines of `scoop_basin`).
    #[arg(long)]
    library: Option<String>,
    /// Keep only the rollouts that loaded.
    #[arg(long)]
    only_loaded: bool,
    /// Rollouts per library motion.
    #[arg(long, default_value_t = 16)]
    per_motion: usize,
    /// Also record from the approach expert's hand-over states under this
    /// arrival rule (`tasks::approach::Arrival`; POSE default: none).
    #[arg(long, value_names = ["RADIUS", "SPEED", "POSE"], num_args = 2..=3)]
    arrival: Option<Vec<f32>>,
    /// The approach expert whose hand-over states `--arrival` uses.
    #[arg(long, default_value = "models/approach.f32.safetensors")]
    approach: String,
    /// Approach episodes run for hand-over states (cubes within 1.5 m).
    #[arg(long, default_value_t = 512)]
    arrivals: u64,
    /// Steps at the default pose between the hand-over and the motion.
    #[arg(long, default_value_t = 25)]
    arrival_settle: usize,
    /// The motion recorded from the hand-over states (a JSON file of
    /// `robust_demo_search`; default `Motion::DEMO`).
    #[arg(long)]
    arrival_motion: Option<String>,
    /// Rollouts from the hand-over states (default `--rollouts`).
    #[arg(long)]
    arrival_rollouts: Option<usize>,
    /// More hand-over states, each with its own motion:
    /// `RADIUS,SPEED,POSE,AHEAD,LEFT,MOTION.json,ROLLOUTS` (the rule's disc
    /// centred AHEAD, LEFT m off the ready point; `--arrivals` approach
    /// episodes, `--arrival-settle` steps). Repeatable.
    #[arg(long)]
    extra_arrival: Vec<String>,
}

/// One `--extra-arrival`: the rule, the motion file, the rollouts.
fn parse_extra(spec: &str) -> (scoop_sim::tasks::approach::Arrival, String, usize) {
    let p: Vec<&str> = spec.split(',').collect();
    assert!(p.len() == 7, "--extra-arrival {spec}: RADIUS,SPEED,POSE,AHEAD,LEFT,MOTION,ROLLOUTS");
    let f = |i: usize| p[i].parse::<f32>().unwrap_or_else(|e| panic!("--extra-arrival {spec}: {}: {e}", p[i]));
    let rule = scoop_sim::tasks::approach::Arrival {
        offset: [f(3), f(4)],
        ..scoop_sim::tasks::approach::Arrival::fixed(f(0), f(1), f(2))
    };
    let n = p[6].parse().unwrap_or_else(|e| panic!("--extra-arrival {spec}: {}: {e}", p[6]));
    (rule, p[5].to_string(), n)
}

fn main() {
    let a = Args::parse();
    let t = std::time::Instant::now();
    let start = a.settled_radius.map_or(RecordStart::Demo, RecordStart::Settled);
    let mut data = record_motion(&Motion::DEMO, start, a.noise, a.rollouts, 100, 11, a.only_loaded);
    if let Some(r) = a.dropped_radius {
        data.extend(record_motion(&Motion::DEMO, RecordStart::Dropped(r), a.noise, a.rollouts, 100, 12, a.only_loaded));
    }
    let mut arrived = 0;
    if let Some(rule) = a.arrival.as_deref() {
        let m = Model::load(&a.approach).unwrap_or_else(|e| panic!("{}: {e}", a.approach));
        let approach = PolicyNetwork::new(&m, Role::Approach).unwrap_or_else(|e| panic!("{}: {e}", a.approach));
        let states = scoop_sim::starts::sti::arrival_states(
            &approach,
            (rule[0], rule[1], rule.get(2).copied().unwrap_or(f32::INFINITY)),
            1.5,
            a.arrivals,
            20.0,
            5000,
        );
        arrived = states.len();
        let start = RecordStart::States(&states, a.arrival_settle);
        let motion = match &a.arrival_motion {
            Some(p) => Motion::read(p).unwrap_or_else(|e| panic!("{e}")),
            None => Motion::DEMO,
        };
        let n = a.arrival_rollouts.unwrap_or(a.rollouts);
        let d = record_motion(&motion, start, a.noise, n, 100, 13, a.only_loaded);
        println!(
            "hand-over rollouts: {} of {} loaded, {} fell ({} states)",
            d.loads,
            d.rollouts,
            d.falls,
            states.len()
        );
        data.extend(d);
    }
    let mut extra = Vec::new();
    for (i, spec) in a.extra_arrival.iter().enumerate() {
        let (rule, motion, n) = parse_extra(spec);
        let m = Model::load(&a.approach).unwrap_or_else(|e| panic!("{}: {e}", a.approach));
        let approach = PolicyNetwork::new(&m, Role::Approach).unwrap_or_else(|e| panic!("{}: {e}", a.approach));
        let states = scoop_sim::starts::sti::arrival_states_under(
            &approach,
            &rule,
            1.5,
            a.arrivals,
            20.0,
            6000 + 1000 * i as u64,
        );
        let motion_m = Motion::read(&motion).unwrap_or_else(|e| panic!("{e}"));
        let d = record_motion(
            &motion_m,
            RecordStart::States(&states, a.arrival_settle),
            a.noise,
            n,
            100,
            14 + i as u64,
            a.only_loaded,
        );
        println!(
            "extra hand-over rollouts ({spec}): {} of {} loaded, {} fell ({} states)",
            d.loads,
            d.rollouts,
            d.falls,
            states.len()
        );
        extra.push(format!("{} hand-over states under {spec}", states.len()));
        data.extend(d);
    }
    if let Some(lib) = &a.library {
        let text = std::fs::read_to_string(lib).unwrap_or_else(|e| panic!("{lib}: {e}"));
        for (i, line) in text.lines().enumerate() {
            let v: serde_json::Value = serde_json::from_str(line).unwrap_or_else(|e| panic!("{lib}:{}: {e}", i + 1));
            let f = |k: &str| v[k].as_f64().unwrap_or_else(|| panic!("{lib}:{}: no {k}", i + 1)) as f32;
            let m = Motion::from_json(&v).unwrap_or_else(|e| panic!("{lib}:{}: {e}", i + 1));
            let cube = RecordStart::Cube(f("ahead_m"), f("lateral_m"), f("yaw_deg").to_radians());
            data.extend(record_motion(&m, cube, a.noise, a.per_motion, 100, 100 + i as u64, a.only_loaded));
        }
    }
    println!(
        "recorded {} pairs from {} rollouts (noise {}, start {start:?}): {} fell, {} loaded, {:.1} s",
        data.len(),
        data.rollouts,
        a.noise,
        data.falls,
        data.loads,
        t.elapsed().as_secs_f32()
    );
    let o = scoop_ppo::regression::FitOptions { epochs: a.epochs, ..Default::default() };
    let (actor, curve) = clone_actor(&data, &scoop_toss::model::HIDDEN, &o, 5);
    let show: Vec<String> = curve.iter().step_by((a.epochs / 8).max(1)).map(|c| format!("{c:.4}")).collect();
    println!(
        "fit: mse by epoch {} ... {:.4}, {:.1} s",
        show.join(" "),
        curve.last().unwrap(),
        t.elapsed().as_secs_f32()
    );
    let from = match start {
        RecordStart::Settled(r) => format!("settled ground starts within {r} m"),
        _ => "its first state".into(),
    };
    let from = match a.dropped_radius {
        Some(r) => format!("{from} and dropped ground starts within {r} m"),
        None => from,
    };
    let from = match a.arrival.as_deref() {
        Some(r) => format!(
            "{from} and {arrived} hand-over states of {} (arrival within {} m below {} m/s, pose {}, {} settle steps, motion {})",
            a.approach,
            r[0],
            r[1],
            r.get(2).map_or("-".into(), |p| p.to_string()),
            a.arrival_settle,
            a.arrival_motion.as_deref().unwrap_or("Motion::DEMO")
        ),
        None => from,
    };
    let from = if extra.is_empty() { from } else { format!("{from} and {}", extra.join(" and ")) };
    let prov = format!(
        "behaviour clone of scripted::demo_targets from {from} (DART noise {}{}, {} rollouts, {} epochs)",
        a.noise,
        if a.only_loaded { ", loaded rollouts only" } else { "" },
        a.rollouts,
        a.epochs
    );
    let model = Model { meta: ModelMeta::contract(Role::ScoopToss, prov), weights: Weights::F32(actor) };
    model.save(&a.out).expect("write the model");
    println!("wrote {}", a.out);
    let net = PolicyNetwork::new(&model, Role::ScoopToss).expect("a scoop_toss model");
    for (label, n, settled) in
        [("deterministic", 0.0f32, true), ("deterministic", 0.0, false), ("noise 0.1", 0.1, false)]
    {
        let r = scoop_sim::starts::imitation::outcomes_by_start(
            &net,
            n,
            if n > 0.0 { 8 } else { 1 },
            3.0,
            a.eval_radius,
            100,
            settled,
        );
        let cells: Vec<String> = r.iter().map(|o| format!("{}/{}", o.loads, o.trials)).collect();
        let kind = if settled { "settled" } else { "dropped" };
        println!(
            "{label}: loads by demonstration state 0..{DEMO_STATES}, then of 100 {kind} starts within {} m: {}",
            a.eval_radius,
            cells.join(" ")
        );
    }
}
