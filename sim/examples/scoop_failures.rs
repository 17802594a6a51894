//! Where does the demonstration fail when the cube is not exactly where it
//! was recorded? Runs `scripted::Motion::DEMO` open loop on cubes moved
//! from its cell (5 cm ahead of the settled scoop tip) one way at a time
//! (ahead, sideways, yaw) and tallies each outcome by phase: the cube in
//! the scoop when the scoop ends (step `SCOOP_STEPS`), then loaded.
//!
//! `cargo run -p scoop-sim --release --example scoop_failures -- [trials per row]`

use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};
use rayon::prelude::*;
use scoop_sim::tasks::scripted::{
    DEMO_STEPS, Motion, SCOOP_STEPS, action_for_targets, object_in_scoop, world_with_cube_at,
};

/// (in the scoop at the end of the scoop, loaded, fell).
fn run(ahead: f32, lateral: f32, yaw: f32) -> (bool, bool, bool) {
    let mut w = world_with_cube_at(ahead, lateral, yaw);
    let mut scooped = false;
    for k in 0..DEMO_STEPS + 20 {
        let info = w.step(&action_for_targets(&Motion::DEMO.targets(k)));
        if k + 1 == SCOOP_STEPS {
            scooped = object_in_scoop(&w, 0);
        }
        if info.fallen {
            return (scooped, false, true);
        }
        if info.loaded {
            return (scooped, true, false);
        }
    }
    (scooped, false, false)
}

fn main() {
    let trials: usize = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(40);
    println!("{:<28} | scooped | loaded | loaded if scooped | fell", "cube moved");
    type Draw = fn(&mut Xoshiro256PlusPlus) -> (f32, f32, f32);
    let rows: [(&str, Draw); 7] = [
        ("none", |_| (0.0, 0.0, 0.0)),
        ("ahead +-1 cm", |r| (r.random_range(-0.01..0.01), 0.0, 0.0)),
        ("ahead +-2 cm", |r| (r.random_range(-0.02..0.02), 0.0, 0.0)),
        ("sideways +-1 cm", |r| (0.0, r.random_range(-0.01..0.01), 0.0)),
        ("sideways +-2 cm", |r| (0.0, r.random_range(-0.02..0.02), 0.0)),
        ("yaw +-10 deg", |r| (0.0, 0.0, r.random_range(-10.0..10.0f32).to_radians())),
        ("yaw 0-45 deg", |r| (0.0, 0.0, r.random_range(0.0..45.0f32).to_radians())),
    ];
    for (name, draw) in rows {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
        let offs: Vec<_> = (0..trials).map(|_| draw(&mut rng)).collect();
        let r: Vec<_> = offs.par_iter().map(|&(a, l, y)| run(0.05 + a, l, y)).collect();
        let s = r.iter().filter(|o| o.0).count();
        let l = r.iter().filter(|o| o.1).count();
        let ls = r.iter().filter(|o| o.0 && o.1).count();
        let f = r.iter().filter(|o| o.2).count();
        println!("{name:<28} | {s:>3}/{trials:<3} | {l:>3}/{trials:<3} | {ls:>3}/{s:<3}           | {f}");
    }
}
