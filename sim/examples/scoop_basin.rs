//! Is a ground scoop-and-toss physically robust, and for which cube
//! positions? For a grid of cube offsets in front of the settled scoop tip
//! (ahead x sideways x yaw), an evolution strategy seeded from the
//! demonstration (`scripted::Motion::FIRST`: ground scoop, then toss)
//! searches an open-loop motion that loads the cube; the motion's basin is
//! then its load rate over random perturbations of the cube (+-1 cm each
//! way, +-10 deg). A cell is loadable when its motion loads at least half of
//! its perturbations.
//!
//! With an output path, every found motion is written there as one JSON
//! object a line (cell, basin, the motion's parameters): a library of
//! demonstrations for other cube offsets.
//!
//! `cargo run -p scoop-sim --release --example scoop_basin -- [samples per cell] [perturbations] [cells: all|centre] [out.jsonl]`

use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};
use rayon::prelude::*;
use scoop_sim::World;
use scoop_sim::tasks::scripted::{DEMO_STEPS, Motion, NK, NP, action_for_targets, gauss, world_with_cube_at};

/// Outcome of one motion on one cube placement: loaded, or how close.
fn run(m: &Motion, ahead: f32, lateral: f32, yaw: f32) -> (bool, f32) {
    let mut w: World = world_with_cube_at(ahead, lateral, yaw);
    let mut best = f32::MIN;
    for k in 0..DEMO_STEPS + 20 {
        let info = w.step(&action_for_targets(&m.targets(k)));
        if info.fallen {
            return (false, best - 5.0);
        }
        if info.loaded {
            return (true, 10.0);
        }
        let in_scoop = scoop_sim::tasks::scripted::object_in_scoop(&w, 0) as u8 as f32;
        best = best.max(in_scoop + info.object_height * 4.0 - info.object_tray_distance);
    }
    (false, best)
}

fn perturbed(m: &Motion, rng: &mut Xoshiro256PlusPlus, sigma: f32) -> Motion {
    let mut out = *m;
    for (i, p) in out.scoop.iter_mut().enumerate() {
        // Keyframe joints in rad, ramp durations in steps.
        let s = if i >= NP - NK { 1.5 } else { 0.08 };
        *p += gauss(rng) * s * sigma;
        if i >= NP - NK {
            *p = p.max(1.0);
        }
    }
    out.toss = out.toss.perturbed(rng, 0.05 * sigma);
    out
}

fn main() {
    let a: Vec<String> = std::env::args().skip(1).collect();
    let samples: usize = a.first().and_then(|s| s.parse().ok()).unwrap_or(192);
    let perturbations: usize = a.get(1).and_then(|s| s.parse().ok()).unwrap_or(20);
    let centre_only = a.get(2).is_some_and(|s| s == "centre");
    let mut library = a.get(3).map(|p| std::fs::File::create(p).unwrap_or_else(|e| panic!("{p}: {e}")));
    let aheads = [0.02f32, 0.04, 0.06, 0.08, 0.10];
    let laterals = [-0.04f32, -0.02, 0.0, 0.02, 0.04];
    let yaws = [0.0f32, 15.0, 30.0];
    let mut cells = Vec::new();
    for &y in &yaws {
        for &l in &laterals {
            for &d in &aheads {
                if !centre_only || l == 0.0 && y == 0.0 {
                    cells.push((d, l, y));
                }
            }
        }
    }
    println!("{} cells, {samples} search samples each, basin over {perturbations} perturbations", cells.len());
    println!("ahead_cm lateral_cm yaw_deg | demo loads | found at sample | basin load rate");
    let mut loadable = 0;
    let t = std::time::Instant::now();
    for (ci, &(d, l, y)) in cells.iter().enumerate() {
        let yaw = y.to_radians();
        let demo = run(&Motion::FIRST, d, l, yaw).0;
        // (1+1)-ES in batches of 16, seeded from the demonstration.
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(ci as u64 + 1);
        let mut best = (Motion::FIRST, run(&Motion::FIRST, d, l, yaw).1);
        let mut found = if demo { Some(0) } else { None };
        let mut n = 0;
        while found.is_none() && n < samples {
            let cands: Vec<Motion> = (0..16).map(|_| perturbed(&best.0, &mut rng, 1.0)).collect();
            let r: Vec<(bool, f32)> = cands.par_iter().map(|m| run(m, d, l, yaw)).collect();
            for (m, (ok, s)) in cands.iter().zip(r) {
                n += 1;
                if s > best.1 {
                    best = (*m, s);
                }
                if ok && found.is_none() {
                    found = Some(n);
                }
            }
        }
        let basin = if found.is_some() {
            let mut prng = Xoshiro256PlusPlus::seed_from_u64(1000 + ci as u64);
            let offs: Vec<(f32, f32, f32)> = (0..perturbations)
                .map(|_| {
                    (
                        prng.random_range(-0.01..0.01f32),
                        prng.random_range(-0.01..0.01f32),
                        prng.random_range(-10.0..10.0f32).to_radians(),
                    )
                })
                .collect();
            let m = best.0;
            let ok = offs.par_iter().filter(|(a, b, c)| run(&m, d + a, l + b, yaw + c).0).count();
            ok as f32 / perturbations as f32
        } else {
            0.0
        };
        loadable += (basin >= 0.5) as usize;
        if let (Some(f), Some(_)) = (library.as_mut(), found) {
            use std::io::Write as _;
            let mut line = best.0.to_json();
            for (k, v) in [("ahead_m", d), ("lateral_m", l), ("yaw_deg", y), ("basin", basin)] {
                line[k] = v.into();
            }
            writeln!(f, "{line}").expect("write the library");
        }
        println!(
            "{:>8.0} {:>10.0} {:>7.0} | {:>10} | {:>15} | {:>5.0}%",
            d * 100.0,
            l * 100.0,
            y,
            demo,
            found.map_or("-".into(), |n| n.to_string()),
            basin * 100.0
        );
    }
    println!(
        "loadable cells (basin >= 50%): {loadable} of {} ({:.0}%), {:.0} s",
        cells.len(),
        100.0 * loadable as f32 / cells.len() as f32,
        t.elapsed().as_secs_f32()
    );
}
