//! Load rate of a scoop_toss model when the cube starts resting in the
//! scoop (the training option `--in-scoop-fraction`; one start state, so one
//! outcome), beside the cube on the ground within 0.3 m of the point 5 cm in
//! front of the scoop tip (50 placements): 20 s each, deterministic policy.
//!
//! `cargo run -p scoop-sim --release --example in_scoop_loads [model]`

use rayon::prelude::*;
use scoop_sim::{SceneConfig, World};
use scoop_toss::model::{Model, Role};
use scoop_toss::policy::PolicyNetwork;

fn main() {
    let path = std::env::args().nth(1).unwrap_or_else(|| "models/scoop_toss.f32.safetensors".into());
    let model = Model::load(&path).expect("model");
    let net = PolicyNetwork::new(&model, Role::ScoopToss).expect("a scoop_toss model");
    for in_scoop in [true, false] {
        let mut cfg = SceneConfig {
            in_scoop_fraction: if in_scoop { 1.0 } else { 0.0 },
            placement: scoop_sim::Placement::ScoopFront { radius: if in_scoop { 0.0 } else { 0.3 } },
            ..SceneConfig::default()
        };
        cfg.episode.load_time_limit = 20.0;
        let n = if in_scoop { 1u64 } else { 50 };
        let r: Vec<(bool, bool)> = (0..n)
            .into_par_iter()
            .map_init(
                || net.clone(),
                |net, seed| {
                    let mut w = World::new(cfg.clone(), seed);
                    let mut info = w.reset(seed);
                    let mut a = [0.0; 12];
                    while info.done.is_none() {
                        net.run(&info.observation, &mut a);
                        info = w.step(&a);
                    }
                    (info.metrics.load.is_some(), info.metrics.fell)
                },
            )
            .collect();
        let loads = r.iter().filter(|x| x.0).count();
        let falls = r.iter().filter(|x| x.1).count();
        let what = if in_scoop { "in the scoop" } else { "on the ground within 0.3 m" };
        println!("cube {what}: {loads}/{n} loaded, {falls}/{n} falls");
    }
}
