//! How far the int8 and bf16 networks are from the f32 one on the
//! observations scoop_toss meets on the job: the f32 expert runs from the
//! approach expert's hand-over states (`sti::arrival_states`), and every
//! observation of those rollouts goes through all three precisions. Prints
//! the mean and the largest |output - f32 output|, and the share of steps
//! where some joint's action differs by more than 0.1 (0.025 rad).
//!
//! `cargo run -p scoop-sim --release --example precision_error -- [--models models/handover] [--episodes 200]`

use clap::Parser;
use scoop_toss::model::Role;
use scoop_toss::observation::Observation;
use scoop_toss::policy::{PolicyNetwork, Precision};
use scoop_toss::robot::NUM_JOINTS;

#[derive(Parser)]
struct Args {
    /// Directory with approach and scoop_toss model files (f32 and int8).
    #[arg(long, default_value = "models/handover")]
    models: String,
    /// Approach episodes run for hand-over states (cubes within 1.5 m).
    #[arg(long, default_value_t = 200)]
    episodes: u64,
    /// Steps of scoop_toss recorded from each hand-over.
    #[arg(long, default_value_t = 150)]
    steps: usize,
}

fn load(dir: &str, p: Precision, role: Role) -> PolicyNetwork {
    scoop_sim::load_network(std::path::Path::new(dir).join(p.file_name(role)), role, p).unwrap_or_else(|e| {
        eprintln!("{e}");
        std::process::exit(1)
    })
}

fn main() {
    let a = Args::parse();
    let approach = load(&a.models, Precision::F32, Role::Approach);
    let mut f32_net = load(&a.models, Precision::F32, Role::ScoopToss);
    let states = scoop_sim::sti::arrival_states(&approach, (0.045, 0.2, 0.33), 1.5, a.episodes, 20.0, 7000);
    let mut seen: Vec<Observation> = Vec::new();
    for s in &states {
        let mut w = scoop_sim::World::new(scoop_sim::SceneConfig::default(), 0);
        w.restore(s);
        w.start_fresh_episode();
        let mut info = w.current_info();
        let mut act = [0.0; NUM_JOINTS];
        for _ in 0..a.steps {
            seen.push(info.observation);
            f32_net.run(&info.observation, &mut act);
            info = w.step(&act);
            if info.fallen {
                break;
            }
        }
    }
    println!("{} observations from {} hand-overs", seen.len(), states.len());
    for p in [Precision::Bf16, Precision::Int8] {
        let mut net = load(&a.models, p, Role::ScoopToss);
        let (mut sum, mut max, mut off) = (0.0f64, 0.0f32, 0usize);
        let (mut x, mut y) = ([0.0; NUM_JOINTS], [0.0; NUM_JOINTS]);
        for o in &seen {
            f32_net.run(o, &mut x);
            net.run(o, &mut y);
            let d: Vec<f32> = x.iter().zip(&y).map(|(a, b)| (a - b).abs()).collect();
            sum += d.iter().sum::<f32>() as f64 / NUM_JOINTS as f64;
            max = d.iter().fold(max, |m, v| m.max(*v));
            off += d.iter().any(|v| *v > 0.1) as usize;
        }
        println!(
            "{}: mean |action - f32| {:.4}, largest {:.3}, steps with a joint off by > 0.1: {:.1}%",
            p.name(),
            sum / seen.len().max(1) as f64,
            max,
            100.0 * off as f32 / seen.len().max(1) as f32
        );
    }
}
