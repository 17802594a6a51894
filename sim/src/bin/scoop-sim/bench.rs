//! `scoop-sim bench`.

use std::time::Instant;

use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};
use scoop_sim::{SceneConfig, VecEnv, World};
use scoop_toss::robot::{DECIMATION, NUM_JOINTS};

/// Physics / policy steps per second.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// World counts to measure.
    #[arg(long, value_delimiter = ',', default_value = "1,16,64")]
    pub worlds: Vec<usize>,
    /// Policy steps per world.
    #[arg(long, default_value_t = 500)]
    pub steps: usize,
    /// Action noise (uniform +-); 0 = zero actions.
    #[arg(long, default_value_t = 0.0)]
    pub noise: f32,
    /// Rayon threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Bench the robot alone (no objects).
    #[arg(long)]
    pub robot_only: bool,
}

/// Runs the subcommand.
pub fn run(a: Args) {
    let Args { worlds, steps, noise, threads, robot_only } = a;
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads.unwrap_or(0)).build().expect("rayon pool");
    pool.install(|| {
        println!("rayon threads: {}", rayon::current_num_threads());
        let mut w = World::new(SceneConfig::default(), 0);
        let t0 = Instant::now();
        for s in 0..200 {
            w.reset(s);
        }
        println!("reset (rebuild of the full scene): {:.1} us", t0.elapsed().as_secs_f64() * 1e6 / 200.0);
        for n in worlds {
            let cfg = if robot_only { SceneConfig::robot_only() } else { SceneConfig::default() };
            let mut env = VecEnv::new(cfg, n, 1);
            let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
            let mut actions = vec![[0.0f32; NUM_JOINTS]; n];
            // Warm up (settle, allocate contact caches).
            for _ in 0..20 {
                env.step(&actions);
            }
            let t0 = Instant::now();
            for _ in 0..steps {
                if noise > 0.0 {
                    for a in actions.iter_mut().flatten() {
                        *a = rng.random_range(-noise..noise);
                    }
                }
                env.step(&actions);
            }
            let dt = t0.elapsed().as_secs_f64();
            let policy = (n * steps) as f64 / dt;
            println!(
                "worlds {n:3}: {policy:9.0} policy steps/s, {:9.0} physics steps/s ({:.1} us per world physics step per core)",
                policy * DECIMATION as f64,
                1e6 / (policy * DECIMATION as f64) * rayon::current_num_threads().min(n) as f64
            );
        }
    });
}
