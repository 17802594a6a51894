//! Load and fall rate of a scoop_toss model from each state of the scripted
//! ground-scoop demonstration (`scripted::ground_scoop_starts`) and from the
//! cube on the ground at curriculum level 0: `trials` episodes per start with
//! Gaussian action noise of std `noise` (0: deterministic, one trial),
//! `limit` s to load.
//!
//! `cargo run -p scoop-sim --release --example demo_start_loads -- [model] [noise] [trials] [limit]`

use rand::SeedableRng;
use rand::rngs::Xoshiro256PlusPlus;
use rand_distr::{Distribution, Normal};
use rayon::prelude::*;
use scoop_sim::{SceneConfig, World};
use scoop_toss::model::{Model, Role};
use scoop_toss::policy::PolicyNetwork;

fn main() {
    let a: Vec<String> = std::env::args().skip(1).collect();
    let path = a.first().cloned().unwrap_or_else(|| "models/scoop_toss.f32.safetensors".into());
    let noise: f32 = a.get(1).and_then(|s| s.parse().ok()).unwrap_or(0.0);
    let trials: u64 = if noise > 0.0 { a.get(2).and_then(|s| s.parse().ok()).unwrap_or(20) } else { 1 };
    let limit: f32 = a.get(3).and_then(|s| s.parse().ok()).unwrap_or(3.0);
    let model = Model::load(&path).expect("model");
    let net = PolicyNetwork::new(&model, Role::ScoopToss).expect("a scoop_toss model");
    let n = scoop_sim::scripted::DEMO_STATES;
    println!("{path}: noise {noise}, {trials} trials per start, load limit {limit} s");
    println!("start      loads  falls  mean steps");
    for start in 0..=n {
        let mut cfg = SceneConfig::default();
        cfg.episode.load_time_limit = limit;
        let r: Vec<(bool, bool, u32)> = (0..trials)
            .into_par_iter()
            .map_init(
                || net.clone(),
                |net, t| {
                    let mut w = World::new(cfg.clone(), t);
                    if start < n {
                        w.start_from_demo(start);
                    }
                    let mut rng = Xoshiro256PlusPlus::seed_from_u64(t ^ 0x5eed);
                    let normal = Normal::new(0.0f32, noise.max(1e-9)).expect("std");
                    let mut info = w.current_info();
                    let mut act = [0.0; 12];
                    while info.done.is_none() {
                        net.run(&info.observation, &mut act);
                        if noise > 0.0 {
                            for x in &mut act {
                                *x += normal.sample(&mut rng);
                            }
                        }
                        info = w.step(&act);
                    }
                    (info.metrics.load.is_some(), info.metrics.fell, w.steps())
                },
            )
            .collect();
        let loads = r.iter().filter(|x| x.0).count();
        let falls = r.iter().filter(|x| x.1).count();
        let steps = r.iter().map(|x| x.2 as f32).sum::<f32>() / r.len() as f32;
        let name = if start < n { format!("demo_{start}") } else { "ground".into() };
        println!("{name:<10} {loads:>5}  {falls:>5}  {steps:>6.0}");
    }
}
