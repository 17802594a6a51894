//! Load and fall rate of a scoop_toss model from each state of the scripted
//! demonstration (`scripted::ground_scoop_starts`) and from the cube on the
//! ground (`imitation::outcomes_by_start`): `trials` episodes per
//! demonstration state with Gaussian action noise of std `noise` (0:
//! deterministic, one trial), `limit` s to load, and `ground` (50) cubes on the ground
//! in a disc of `radius` m around the point 5 cm in front of the scoop tip.
//!
//! With `settled`, the ground cubes are placed around the demonstration's
//! own first state (`SceneConfig::settled_start`).
//!
//! `cargo run -p scoop-sim --release --example demo_start_loads -- [model] [noise] [trials] [limit] [radius] [settled|dropped] [ground]`

use scoop_toss::model::{Model, Role};
use scoop_toss::policy::PolicyNetwork;

fn main() {
    let a: Vec<String> = std::env::args().skip(1).collect();
    let path = a.first().cloned().unwrap_or_else(|| "models/scoop_toss.f32.safetensors".into());
    let noise: f32 = a.get(1).and_then(|s| s.parse().ok()).unwrap_or(0.0);
    let trials: u64 = if noise > 0.0 { a.get(2).and_then(|s| s.parse().ok()).unwrap_or(20) } else { 1 };
    let limit: f32 = a.get(3).and_then(|s| s.parse().ok()).unwrap_or(3.0);
    let radius: f32 = a.get(4).and_then(|s| s.parse().ok()).unwrap_or(0.02);
    let settled = a.get(5).is_some_and(|s| s == "settled");
    let ground: u64 = a.get(6).and_then(|s| s.parse().ok()).unwrap_or(50);
    let model = match Model::load(&path) {
        Ok(m) => m,
        Err(e) => {
            eprintln!("{path}: {e}");
            std::process::exit(1);
        }
    };
    let net = PolicyNetwork::new(&model, Role::ScoopToss).unwrap_or_else(|e| {
        eprintln!("{path}: {e}");
        std::process::exit(1);
    });
    println!("{path}: noise {noise}, {trials} trials per start, load limit {limit} s");
    println!("start      loads  falls");
    let r = scoop_sim::starts::imitation::outcomes_by_start(&net, noise, trials, limit, radius, ground, settled);
    let n = r.len() - 1;
    for (k, o) in r.iter().enumerate() {
        let name = if k < n { format!("demo_{k}") } else { format!("ground r{radius}") };
        println!("{name:<10} {:>5}  {:>5}   of {}", o.loads, o.falls, o.trials);
    }
}
