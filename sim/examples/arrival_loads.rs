//! The main job's hand-over, measured: the approach expert walks to a cube
//! placed within `radius` m (as `eval approach` places them) until the scoop
//! centre is within 10 cm of it (its success criterion), then the
//! scoop_toss expert takes over in the same world for `limit` s. Prints
//! where the cube lies relative to the scoop tip at the hand-over and how
//! fast the trunk moves, and how many cubes scoop_toss loads from there:
//! directly, and (with `settle` > 0) after holding the default pose that
//! many steps first.
//!
//! `cargo run -p scoop-sim --release --example arrival_loads -- [approach.f32] [scoop_toss.f32] [episodes] [radius] [limit_s] [settle]`

use rayon::prelude::*;
use scoop_sim::scripted::object_from_scoop_tip;
use scoop_sim::{Placement, SceneConfig, World};
use scoop_toss::model::{Model, Role};
use scoop_toss::policy::PolicyNetwork;
use scoop_toss::robot::{CONTROL_DT, NUM_JOINTS};

struct Arrival {
    ahead: f32,
    lateral: f32,
    speed: f32,
    loaded: bool,
    fell: bool,
}

fn load(path: &str, role: Role) -> PolicyNetwork {
    let m = Model::load(path).unwrap_or_else(|e| {
        eprintln!("{path}: {e}");
        std::process::exit(1)
    });
    PolicyNetwork::new(&m, role).unwrap_or_else(|e| {
        eprintln!("{path}: {e}");
        std::process::exit(1)
    })
}

fn main() {
    let a: Vec<String> = std::env::args().skip(1).collect();
    let s = |i: usize, d: &str| a.get(i).cloned().unwrap_or_else(|| d.into());
    let approach = load(&s(0, "models/approach.f32.safetensors"), Role::Approach);
    let scoop_toss = load(&s(1, "models/scoop_toss.f32.safetensors"), Role::ScoopToss);
    let episodes: u64 = s(2, "100").parse().expect("episodes");
    let radius: f32 = s(3, "1.5").parse().expect("radius");
    let limit: f32 = s(4, "3").parse().expect("limit");
    let settle: usize = s(5, "0").parse().expect("settle");
    let mut cfg = SceneConfig { placement: Placement::AroundBase { radius, min: 0.3 }, ..SceneConfig::default() };
    cfg.episode.load_time_limit = 60.0;
    cfg.episode.timeout = 60.0;
    let runs: Vec<Option<Arrival>> = (0..episodes)
        .into_par_iter()
        .map_init(
            || (approach.clone(), scoop_toss.clone()),
            |(ap, st), seed| {
                let mut w = World::new(cfg.clone(), 1000 + seed);
                let mut info = w.current_info();
                let mut act = [0.0; NUM_JOINTS];
                // Approach: at most 20 s, as `eval approach`.
                let mut arrived = false;
                for _ in 0..(20.0 / CONTROL_DT) as usize {
                    if info.scoop_distance < 0.10 {
                        arrived = true;
                        break;
                    }
                    ap.run(&info.observation, &mut act);
                    info = w.step(&act);
                    if info.fallen {
                        return None;
                    }
                }
                if !arrived {
                    return None;
                }
                let (ahead, lateral) = object_from_scoop_tip(&w, 0);
                let p0 = w.trunk_pose().translation;
                info = w.step(&act);
                let speed = (w.trunk_pose().translation - p0).truncate().length() / CONTROL_DT;
                for _ in 0..settle {
                    info = w.step(&[0.0; NUM_JOINTS]);
                }
                let (mut loaded, mut fell) = (false, info.fallen);
                for _ in 0..(limit / CONTROL_DT) as usize {
                    if loaded || fell {
                        break;
                    }
                    st.run(&info.observation, &mut act);
                    info = w.step(&act);
                    loaded |= info.loaded;
                    fell |= info.fallen;
                }
                Some(Arrival { ahead, lateral, speed, loaded, fell })
            },
        )
        .collect();
    let arr: Vec<&Arrival> = runs.iter().flatten().collect();
    let n = arr.len();
    println!("{n} of {episodes} cubes within {radius} m reached by approach");
    let med = |mut v: Vec<f32>| -> (f32, f32, f32) {
        v.sort_by(f32::total_cmp);
        if v.is_empty() {
            return (f32::NAN, f32::NAN, f32::NAN);
        }
        (v[v.len() / 10], v[v.len() / 2], v[v.len() * 9 / 10])
    };
    let (a10, a50, a90) = med(arr.iter().map(|x| x.ahead).collect());
    let (l10, l50, l90) = med(arr.iter().map(|x| x.lateral).collect());
    let (s10, s50, s90) = med(arr.iter().map(|x| x.speed).collect());
    println!(
        "cube from the scoop tip at hand-over, 10/50/90%: ahead {a10:.3} {a50:.3} {a90:.3} m, left {l10:.3} {l50:.3} {l90:.3} m"
    );
    println!("trunk speed at hand-over, 10/50/90%: {s10:.2} {s50:.2} {s90:.2} m/s");
    let loads = arr.iter().filter(|x| x.loaded).count();
    let falls = arr.iter().filter(|x| x.fell).count();
    println!("scoop_toss after the hand-over (settle {settle} steps, {limit} s): {loads} of {n} loaded, {falls} fell");
}
