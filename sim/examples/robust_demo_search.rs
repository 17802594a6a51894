//! Search for a demonstration that loads the cube from anywhere in the
//! curriculum's level-0 disc, not from one exact spot: the cross-entropy
//! method over all 40 numbers of a `scripted::Motion` (the ground scoop's
//! keyframes and ramps, then the toss), seeded from `Motion::FIRST`. Each
//! generation draws fresh cube placements (ahead of the settled scoop tip
//! `ahead` +- `jitter`, sideways +- `jitter`, any yaw) shared by all its
//! candidates, so a candidate is scored by its load rate over the disc,
//! not by one lucky contact. A run that is not loaded still earns partial
//! credit for having the cube in the scoop when the scoop ends.
//!
//! The final motion is measured on held-out placements and printed (and,
//! with an output path, written as one JSON object: scoop, toss, rates).
//!
//! With `seed.json` (a motion this tool wrote, or `demo` for
//! `Motion::DEMO`), the search starts from it
//! instead, at a quarter of the initial std. With `noise` > 0 every run
//! also adds Gaussian noise of that std to every action (the same draws for
//! all candidates of a generation): a motion robust to it can be recorded
//! with that much DART noise and still load, and its clone then tolerates
//! the exploration noise of PPO.
//!
//! With `approach.f32` (and `settle`, `rule` as `radius,speed,pose`), the
//! starts are where that approach expert hands over under the arrival rule
//! (`sti::arrival_states`, cubes within 1.5 m), then the default pose is
//! held `settle` steps before the motion: a motion for the main job's
//! hand-over instead of the settled robot. `jitter` is then unused. A rule
//! `radius,speed,pose,ahead,left` puts the disc's centre off the ready point.
//!
//! `cargo run -p scoop-sim --release --example robust_demo_search -- [generations] [population] [placements] [jitter_m] [out.json] [seed.json] [noise] [approach.f32] [settle] [rule]`

use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};
use rayon::prelude::*;
use scoop_sim::tasks::motion_search::{MotionSearch, Outcome, progress_header, tally, to_motion};
use scoop_sim::tasks::scripted::{
    DEMO_STEPS, Motion, SCOOP_STEPS, action_for_targets, gauss, object_in_scoop, world_with_cube_at,
};
use scoop_sim::{Snapshot, World};

/// Cube 5 cm ahead of the settled scoop tip: the demonstration's cell.
const AHEAD: f32 = 0.05;

/// (loaded, in the scoop when the scoop ended, fell). A hand-over start
/// (`hold` given) begins a fresh episode and holds the default pose `hold`
/// steps before the motion.
fn run(w: &mut World, start: &Snapshot, m: &Motion, noise: (f32, u64), hold: Option<usize>) -> (bool, bool, bool) {
    w.restore(start);
    if let Some(hold) = hold {
        w.start_fresh_episode();
        for _ in 0..hold {
            if w.step(&[0.0; scoop_toss::robot::NUM_JOINTS]).fallen {
                return (false, false, true);
            }
        }
    }
    let mut scooped = false;
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(noise.1);
    for k in 0..DEMO_STEPS + 25 {
        let mut a = action_for_targets(&m.targets(k));
        if noise.0 > 0.0 {
            a.iter_mut().for_each(|v| *v += noise.0 * gauss(&mut rng));
        }
        let info = w.step(&a);
        if k + 1 == SCOOP_STEPS {
            scooped = object_in_scoop(w, 0);
        }
        if info.fallen {
            return (false, scooped, true);
        }
        if info.loaded {
            return (true, scooped, false);
        }
    }
    (false, scooped, false)
}

fn placements(seed: u64, n: usize, jitter: f32) -> Vec<Snapshot> {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let p: Vec<(f32, f32, f32)> = (0..n)
        .map(|_| {
            (
                AHEAD + rng.random_range(-jitter..=jitter),
                rng.random_range(-jitter..=jitter),
                rng.random_range(0.0..core::f32::consts::FRAC_PI_2),
            )
        })
        .collect();
    p.par_iter().map(|&(a, l, y)| world_with_cube_at(a, l, y).snapshot()).collect()
}

/// Per motion: (loads, scooped, falls) over the starts, with action noise
/// of std `noise.0` drawn from seed `noise.1` and the start's index.
fn score(ms: &[Motion], starts: &[Snapshot], noise: (f32, u64), hold: Option<usize>) -> Vec<Outcome> {
    let jobs: Vec<(usize, usize)> = (0..ms.len()).flat_map(|i| (0..starts.len()).map(move |j| (i, j))).collect();
    let r: Vec<(bool, bool, bool)> = jobs
        .par_iter()
        .map_init(
            || world_with_cube_at(AHEAD, 0.0, 0.0),
            |w, &(i, j)| run(w, &starts[j], &ms[i], (noise.0, noise.1 ^ (j as u64) << 20), hold),
        )
        .collect();
    tally(ms.len(), &jobs, &r)
}

fn main() {
    let a: Vec<String> = std::env::args().skip(1).collect();
    let arg = |i: usize, d: f32| a.get(i).and_then(|s| s.parse().ok()).unwrap_or(d);
    let (gens, pop, k, jitter) = (arg(0, 60.0) as usize, arg(1, 24.0) as usize, arg(2, 16.0) as usize, arg(3, 0.02));
    let out = a.get(4);
    let noise: f32 = a.get(6).and_then(|s| s.parse().ok()).unwrap_or(0.0);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(11);
    // The seed motion (a file this tool wrote, or `demo`): searched from at
    // a quarter of the initial std; without one, Motion::FIRST at full std.
    let seed_motion = match a.get(5) {
        Some(p) if p == "demo" => Some(Motion::DEMO),
        Some(p) if p != "-" => Some(Motion::read(p).unwrap_or_else(|e| panic!("{e}"))),
        _ => None,
    };
    let start_motion = seed_motion.unwrap_or(Motion::FIRST);
    let mut search = match seed_motion {
        Some(m) => MotionSearch::new(&m, 0.25),
        None => MotionSearch::new(&Motion::FIRST, 1.0),
    };
    let t = std::time::Instant::now();
    // Hand-over starts: a pool drawn once (held-out ones from other seeds).
    let arrivals = a.get(7).filter(|p| *p != "-").map(|p| {
        let m = scoop_toss::model::Model::load(p).unwrap_or_else(|e| panic!("{p}: {e}"));
        let net = scoop_toss::policy::PolicyNetwork::new(&m, scoop_toss::model::Role::Approach)
            .unwrap_or_else(|e| panic!("{p}: {e}"));
        let rule: Vec<f32> = a
            .get(9)
            .map_or("0.045,0.275,inf".into(), |s| s.clone())
            .split(',')
            .map(|v| v.parse().expect("rule"))
            .collect();
        // An optional fourth and fifth number: the disc's centre off the
        // ready point (ahead, left; m).
        let rule_at = scoop_sim::tasks::approach::Arrival {
            offset: [rule.get(3).copied().unwrap_or(0.0), rule.get(4).copied().unwrap_or(0.0)],
            ..scoop_sim::tasks::approach::Arrival::fixed(rule[0], rule[1], rule[2])
        };
        let collect = |n, seed| scoop_sim::starts::sti::arrival_states_under(&net, &rule_at, 1.5, n, 20.0, seed);
        let (pool, held) = (collect((gens * k) as u64 * 5 / 4, 50_000), collect(250, 900_000));
        println!(
            "{} hand-over starts for the search, {} held out ({:.0} s)",
            pool.len(),
            held.len(),
            t.elapsed().as_secs_f32()
        );
        (pool, held)
    });
    let hold = arrivals.is_some().then(|| arg(8, 25.0) as usize);
    let held = match &arrivals {
        Some((_, h)) => h[..h.len().min(200)].to_vec(),
        None => placements(999, 200, jitter),
    };
    let draw = |g: usize| match &arrivals {
        Some((pool, _)) => (0..k).map(|i| pool[(g * k + i) % pool.len()].clone()).collect(),
        None => placements(g as u64 + 1, k, jitter),
    };
    let base = score(&[start_motion], &held, (0.0, 0), hold)[0];
    println!(
        "the starting motion on {} held-out starts: loads {} scooped {} falls {}",
        held.len(),
        base.0,
        base.1,
        base.2
    );
    println!("{}", progress_header(k));
    for g in 0..gens {
        let starts: Vec<Snapshot> = draw(g);
        let (mean, best) = search.generation(&mut rng, pop, |ms| score(ms, &starts, (noise, g as u64 + 1), hold));
        println!("{}", search.progress(g, mean, best, t.elapsed().as_secs_f32()));
    }
    let m = to_motion(&search.mean);
    let r = score(&[m], &held, (0.0, 0), hold)[0];
    let rn = score(&[m], &held, (noise, 999), hold)[0];
    if noise > 0.0 {
        println!("final mean with action noise {noise}: loads {} scooped {} falls {}", rn.0, rn.1, rn.2);
    }
    println!(
        "final mean on {} held-out starts: loads {} scooped {} falls {} ({:.0} s)",
        held.len(),
        r.0,
        r.1,
        r.2,
        t.elapsed().as_secs_f32()
    );
    println!("scoop {:?}\ntoss {:?}", m.scoop, m.toss.0);
    if let Some(p) = out {
        let mut line = m.to_json();
        line["jitter_m"] = jitter.into();
        line["held_out"] = serde_json::json!({"placements": held.len(), "loads": r.0, "scooped": r.1, "falls": r.2});
        line["hand_over"] = serde_json::json!({"approach": a.get(7), "settle": hold, "rule": a.get(9)});
        line["action_noise"] = noise.into();
        line["held_out_noisy"] = serde_json::json!({"loads": rn.0, "scooped": rn.1, "falls": rn.2});
        std::fs::write(p, format!("{line}\n")).unwrap_or_else(|e| panic!("{p}: {e}"));
    }
}
