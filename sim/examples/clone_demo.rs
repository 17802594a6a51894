//! Behaviour cloning of the scripted demonstration (ground scoop, then toss)
//! into the scoop_toss actor (`scoop_sim::imitation`), as a warm start for
//! PPO: records DART-noised rollouts, fits the 49 -> 256 -> 128 -> 64 -> 12
//! actor, writes it as a scoop_toss model file, and reports how the clone
//! does from every demonstration state (deterministic, and with the action
//! noise PPO will add).
//!
//! With a library (`scoop_basin`'s JSON lines: cube offset and motion), each
//! of its motions adds `per_motion` recorded rollouts at its own cube offset.
//!
//! `cargo run -p scoop-sim --release --example clone_demo -- OUT.f32.safetensors [noise] [rollouts] [epochs] [library.jsonl] [per_motion]`

use scoop_sim::imitation::{clone_actor, record, record_motion};
use scoop_sim::scripted::DEMO_STATES;
use scoop_sim::scripted::{Motion, NP, TossParams};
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
    let mut data = record(noise, rollouts, 100, 11);
    if let Some(lib) = a.get(4) {
        let per: usize = a.get(5).and_then(|s| s.parse().ok()).unwrap_or(16);
        let text = std::fs::read_to_string(lib).unwrap_or_else(|e| panic!("{lib}: {e}"));
        for (i, line) in text.lines().enumerate() {
            let v: serde_json::Value = serde_json::from_str(line).unwrap_or_else(|e| panic!("{lib}:{}: {e}", i + 1));
            let f = |k: &str| v[k].as_f64().unwrap_or_else(|| panic!("{lib}:{}: no {k}", i + 1)) as f32;
            let nums = |k: &str| -> Vec<f32> {
                v[k].as_array()
                    .map(|a| a.iter().filter_map(|x| x.as_f64()).map(|x| x as f32).collect())
                    .unwrap_or_default()
            };
            let (scoop, toss) = (nums("scoop"), nums("toss"));
            let scoop: [f32; NP] =
                scoop.try_into().unwrap_or_else(|_| panic!("{lib}:{}: scoop needs {NP} values", i + 1));
            let toss: [f32; 8] = toss.try_into().unwrap_or_else(|_| panic!("{lib}:{}: toss needs 8 values", i + 1));
            let m = Motion { scoop, toss: TossParams(toss) };
            let cube = (f("ahead_m"), f("lateral_m"), f("yaw_deg").to_radians());
            data.extend(record_motion(&m, Some(cube), noise, per, 100, 100 + i as u64));
        }
    }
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
