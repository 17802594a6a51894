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
    /// Solver iterations per physics step (default: the model's, 4).
    #[arg(long)]
    pub solver_iterations: Option<usize>,
    /// Warm-start the joint constraints (`SceneConfig::warmstart_joints`).
    #[arg(long)]
    pub warmstart_joints: bool,
    /// Also time this many PPO iterations of approach and of scoop_toss at
    /// the training defaults (512 worlds x 24 steps), after one warm-up
    /// iteration each, and print the collection / update split.
    #[arg(long, default_value_t = 0)]
    pub train: u64,
}

/// Runs the subcommand.
pub fn run(a: Args) {
    let Args { worlds, steps, noise, threads, robot_only, solver_iterations, warmstart_joints, train } = a;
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
            let mut cfg = if robot_only { SceneConfig::robot_only() } else { SceneConfig::default() };
            if let Some(n) = solver_iterations {
                cfg.solver_iterations = n;
            }
            cfg.warmstart_joints = warmstart_joints;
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
        if train > 0 {
            println!("\n| task | env steps/s | collect s | update s | collect share | collect steps/s |");
            println!("|---|---:|---:|---:|---:|---:|");
            train_row::<scoop_sim::tasks::approach::Approach>("approach", train);
            train_row::<scoop_sim::tasks::scoop_toss::ScoopToss>("scoop_toss", train);
        }
    });
}

/// Median over `iterations` PPO iterations of `T` at the training defaults
/// (in memory: no files written).
fn train_row<T: scoop_sim::training::policy_task::PolicyTask>(name: &str, iterations: u64) {
    use clap::Parser;
    #[derive(Parser)]
    struct Cmd {
        #[command(flatten)]
        train: scoop_sim::training::train::TrainCli,
    }
    let cli = Cmd::parse_from(["train", name]).train;
    let settings = &cli.settings;
    let env = match scoop_sim::training::policy_task::task_env::<T>(settings) {
        Ok(env) => env,
        Err(e) => return println!("| {name} | {e} | | | | |"),
    };
    let mut trainer = match scoop_ppo::Trainer::new(env, settings.ppo(rayon::current_num_threads())) {
        Ok(t) => t,
        Err(e) => return println!("| {name} | {e} | | | | |"),
    };
    trainer.iterate();
    let steps = (settings.num_envs * settings.steps_per_env) as f64;
    let mut runs: Vec<(f64, f64)> = (0..iterations)
        .map(|_| {
            let s = trainer.iterate();
            (f64::from(s.collect_s), f64::from(s.update_s))
        })
        .collect();
    runs.sort_by(|a, b| (a.0 + a.1).total_cmp(&(b.0 + b.1)));
    let (c, u) = runs[runs.len() / 2];
    println!("| {name} | {:.0} | {c:.3} | {u:.3} | {:.0}% | {:.0} |", steps / (c + u), 100.0 * c / (c + u), steps / c);
}
