//! Behaviour cloning of the scripted demonstration (ground scoop, then toss)
//! into the scoop_toss actor (`scoop_sim::imitation`), as a warm start for
//! PPO: records DART-noised rollouts, fits the 49 -> 256 -> 128 -> 64 -> 12
//! actor, writes it as a scoop_toss model file, and reports how the clone
//! does from every demonstration state (deterministic, and with the action
//! noise PPO will add).
//!
//! `cargo run -p scoop-sim --release --example clone_demo -- OUT.f32.safetensors [noise] [rollouts] [epochs]`

use scoop_sim::imitation::{clone_actor, record};
use scoop_sim::scripted::DEMO_STATES;
use scoop_toss::model::{Model, ModelMeta, Role, Weights};
use scoop_toss::policy::PolicyNetwork;

fn main() {
    let a: Vec<String> = std::env::args().skip(1).collect();
    let Some(out) = a.first() else {
        eprintln!("usage: clone_demo OUT.f32.safetensors [noise 0.5] [rollouts 256] [epochs 60]");
        std::process::exit(2);
    };
    let noise: f32 = a.get(1).and_then(|s| s.parse().ok()).unwrap_or(0.5);
    let rollouts: usize = a.get(2).and_then(|s| s.parse().ok()).unwrap_or(256);
    let epochs: usize = a.get(3).and_then(|s| s.parse().ok()).unwrap_or(60);
    let t = std::time::Instant::now();
    let data = record(noise, rollouts, 100, 11);
    println!(
        "recorded {} pairs from {} rollouts (noise {noise}): {} fell, {} loaded, {:.1} s",
        data.len(),
        data.rollouts,
        data.falls,
        data.loads,
        t.elapsed().as_secs_f32()
    );
    let o = scoop_ppo::regression::FitOptions { epochs, ..Default::default() };
    let (actor, curve) = clone_actor(&data, &[256, 128, 64], &o, 5);
    let show: Vec<String> = curve.iter().step_by((epochs / 8).max(1)).map(|c| format!("{c:.4}")).collect();
    println!(
        "fit: mse by epoch {} ... {:.4}, {:.1} s",
        show.join(" "),
        curve.last().unwrap(),
        t.elapsed().as_secs_f32()
    );
    let prov =
        format!("behaviour clone of scripted::demo_targets (DART noise {noise}, {rollouts} rollouts, {epochs} epochs)");
    let model = Model { meta: ModelMeta::contract(Role::ScoopToss, prov), weights: Weights::F32(actor) };
    model.save(out).expect("write the model");
    println!("wrote {out}");
    let net = PolicyNetwork::new(&model, Role::ScoopToss).expect("a scoop_toss model");
    for (label, n) in [("deterministic", 0.0f32), ("noise 0.5", 0.5)] {
        let r = scoop_sim::imitation::outcomes_by_start(&net, n, if n > 0.0 { 8 } else { 1 }, 3.0, 0.02, 50, true);
        let cells: Vec<String> = r.iter().map(|o| format!("{}/{}", o.loads, o.trials)).collect();
        println!(
            "{label}: loads by demonstration state 0..{DEMO_STATES}, then of 50 cubes on the ground within 2 cm: {}",
            cells.join(" ")
        );
    }
}
