//! Random search for the toss that continues the scripted ground scoop
//! (`scripted::GROUND_SCOOP`) into the tray: from the demonstration's state
//! after `k` policy steps (the cube in the scoop), an FR-leg tuck then fling
//! with the rear legs crouched and the other joints at the default pose
//! (`scripted::TossParams`: 8 parameters) until the demonstration's end, then
//! the default pose. Prints every improvement; a cube loaded and still in
//! the tray of the standing robot 3 s after the scoop scores above 10.
//!
//! With `noise` > 0, a candidate's score is instead the number of loads over
//! `trials` runs with Gaussian noise of that std on every action (the
//! exploration noise a policy learning from it meets): the search then looks
//! for a robust toss, not just one that loads.
//!
//! `cargo run -p scoop-sim --release --example demo_toss_search -- [samples] [k] [noise] [trials]`

use rand::SeedableRng;
use rand::rngs::Xoshiro256PlusPlus;
use rayon::prelude::*;
use scoop_sim::tasks::scripted::{
    DEMO_STEPS, GROUND_SCOOP, SCOOP_STEPS, TossParams, action_for_targets, keyframe_targets, world_with_cube_in_front,
};

fn main() {
    let samples: usize = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(2000);
    let k0: usize = std::env::args().nth(2).and_then(|s| s.parse().ok()).unwrap_or(44);
    let noise: f32 = std::env::args().nth(3).and_then(|s| s.parse().ok()).unwrap_or(0.0);
    let trials: u64 = std::env::args().nth(4).and_then(|s| s.parse().ok()).unwrap_or(8);
    let mut w = world_with_cube_in_front(0.05);
    for k in 0..k0 {
        w.step(&action_for_targets(&keyframe_targets(&GROUND_SCOOP, k)));
    }
    println!("start after {k0} steps: cube in the scoop {}", scoop_sim::tasks::scripted::object_in_scoop(&w, 0));
    let snap = w.snapshot();
    let one = |p: &TossParams, seed: u64| -> bool {
        let mut w = w_from(&snap);
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
        let normal = rand_distr::Normal::new(0.0f32, noise.max(1e-9)).expect("std");
        for k in 0..150usize {
            let mut a = action_for_targets(&after_scoop(p, k));
            a.iter_mut().for_each(|v| *v += rand_distr::Distribution::sample(&normal, &mut rng));
            let info = w.step(&a);
            if info.fallen {
                return false;
            }
        }
        // Loaded, still in the tray, and standing at the end.
        w.current_info().loaded
    };
    let score = |p: &TossParams| -> (f32, bool) {
        if noise > 0.0 {
            let loads = (0..trials).filter(|&t| one(p, t)).count();
            return (loads as f32, loads as u64 == trials);
        }
        let mut w = w_from(&snap);
        let mut best = f32::MIN;
        let mut loaded_steps = 0;
        for k in 0..150usize {
            let info = w.step(&action_for_targets(&after_scoop(p, k)));
            if info.fallen {
                return (best - 5.0, false);
            }
            loaded_steps += info.loaded as u32;
            best = best.max(if info.loaded { 10.0 + loaded_steps as f32 * 0.01 } else { -info.object_tray_distance });
        }
        (best, loaded_steps > 40)
    };
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
    let seed = if noise > 0.0 { scoop_sim::tasks::scripted::DEMO_TOSS } else { TossParams::LOAD_TOSS };
    let mut best: (f32, TossParams) = (f32::MIN, seed);
    let (s0, ok0) = score(&best.1);
    println!(
        "the seed toss ({}) from there: score {s0:.3} loaded {ok0}",
        if noise > 0.0 { "DEMO_TOSS" } else { "LOAD_TOSS" }
    );
    best.0 = s0;
    let batch = 64;
    for round in 0..samples.div_ceil(batch) {
        // Half random, half around the best so far.
        let cands: Vec<TossParams> = (0..batch)
            .map(|i| {
                if i % 2 == 0 || best.0 < 0.0 && round < 4 {
                    TossParams::random(&mut rng)
                } else {
                    best.1.perturbed(&mut rng, 0.15)
                }
            })
            .collect();
        let scored: Vec<(f32, bool)> = cands.par_iter().map(score).collect();
        for (c, (s, ok)) in cands.iter().zip(scored) {
            if s > best.0 {
                best = (s, *c);
                println!("round {round}: score {s:.3} loaded {ok}: {:?}", c.0);
            }
        }
    }
}

/// The demonstration's targets `k` steps after the scoop with toss `p`: the
/// toss, then the default pose.
fn after_scoop(p: &TossParams, k: usize) -> [f32; 12] {
    if k < DEMO_STEPS - SCOOP_STEPS { p.targets(k) } else { scoop_toss::robot::DEFAULT_POSE }
}

fn w_from(s: &scoop_sim::Snapshot) -> scoop_sim::World {
    let mut w = world_with_cube_in_front(0.05);
    w.restore(s);
    w
}
