//! `scoop-sim eval approach`: the approach policy on 100 targets within
//! 5 m (fixed seed), run through `scoop_toss::policy::PolicyNetwork` (the
//! runtime's kernels, what deploys), f32 and int8 side by side: success
//! rate within 20 s, time to reach, mean speed, falls, by angular sector of
//! the target relative to the robot's heading at the start.

use scoop_toss::model::{Model, Role};
use scoop_toss::policy::PolicyNetwork;
use scoop_toss::robot::{CONTROL_DT, NUM_JOINTS};

use crate::tasks::approach::{Approach, ApproachOptions, TIME_LIMIT};
use crate::vec_env::VecEnv;
use crate::world::DoneReason;

/// One evaluation episode.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EpisodeResult {
    /// Target direction at the start relative to the heading, degrees
    /// (-180, 180], counter-clockwise positive (left).
    pub angle_deg: f32,
    /// Target distance from the base at the start, m.
    pub distance: f32,
    /// Scoop within 10 cm of the object within 20 s without a fall.
    pub success: bool,
    /// Time to reach, s (successes).
    pub time_s: Option<f32>,
    /// Mean horizontal speed of the base over the episode, m/s.
    pub mean_speed: f32,
    /// The robot fell.
    pub fell: bool,
}

/// Runs `model` on `episodes` targets within `radius` m, seeds from `seed`.
/// The episode ends at success, a fall, or 20 s.
pub fn evaluate(model: &Model, episodes: usize, radius: f32, seed: u64) -> Result<Vec<EpisodeResult>, String> {
    let task = Approach::new(ApproachOptions { terminate_on_fall: true, ..ApproachOptions::default() });
    let mut env = VecEnv::new(task.scene_with_radius(radius), episodes, seed);
    env.auto_reset = false;
    let net = PolicyNetwork::new(model, Role::Approach).map_err(|e| e.to_string())?;
    let mut nets = vec![net; episodes];
    // Episode 0 of every world (what VecEnv::new built), with its infos.
    let infos = env.reset_all_to(&vec![0; episodes]);
    let mut observations: Vec<_> = infos.iter().map(|i| i.observation).collect();
    let mut last_pos: Vec<_> = env.worlds().iter().map(|w| w.trunk_pose().translation).collect();
    let mut results: Vec<EpisodeResult> = infos
        .iter()
        .map(|info| {
            let b = info.target_in_base;
            EpisodeResult {
                angle_deg: b[1].atan2(b[0]).to_degrees(),
                distance: (b[0] * b[0] + b[1] * b[1]).sqrt(),
                success: false,
                time_s: None,
                mean_speed: 0.0,
                fell: false,
            }
        })
        .collect();
    let mut path = vec![0.0f32; episodes];
    let mut active = vec![true; episodes];
    let mut actions = vec![[0.0f32; NUM_JOINTS]; episodes];
    let steps = (TIME_LIMIT / CONTROL_DT).round() as usize;
    for k in 1..=steps {
        for i in 0..episodes {
            if active[i] {
                nets[i].run(&observations[i], &mut actions[i]);
            }
        }
        let infos = env.step(&actions);
        let t = k as f32 * CONTROL_DT;
        for i in 0..episodes {
            if !active[i] {
                continue;
            }
            let info = &infos[i];
            observations[i] = info.observation;
            let p = env.worlds()[i].trunk_pose().translation;
            path[i] += ((p.x - last_pos[i].x).powi(2) + (p.y - last_pos[i].y).powi(2)).sqrt();
            last_pos[i] = p;
            let r = &mut results[i];
            r.mean_speed = path[i] / t;
            if info.metrics.fell {
                r.fell = true;
                active[i] = false;
            } else if info.approach {
                r.success = true;
                r.time_s = Some(t);
                active[i] = false;
            } else if matches!(info.done, Some(DoneReason::Timeout | DoneReason::LoadTimeLimit | DoneReason::Fell)) {
                active[i] = false;
            }
        }
        if !active.iter().any(|&a| a) {
            break;
        }
    }
    Ok(results)
}

/// The paper's eight 45-degree sectors, centred on 0 (front), 45 (front
/// left), ... -45 (front right).
pub fn sector8(angle_deg: f32) -> usize {
    (((angle_deg / 45.0).round() as i32).rem_euclid(8)) as usize
}

/// Labels of [`sector8`].
pub const SECTOR8: [&str; 8] = ["0", "45", "90", "135", "180", "-135", "-90", "-45"];

/// Front (|angle| <= 45), side (45..135), rear (>= 135).
pub fn sector3(angle_deg: f32) -> usize {
    let a = angle_deg.abs();
    if a <= 45.0 {
        0
    } else if a < 135.0 {
        1
    } else {
        2
    }
}

/// Aggregates of a set of episodes.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Aggregate {
    /// Episodes.
    pub n: usize,
    /// Successes.
    pub successes: usize,
    /// Falls.
    pub falls: usize,
    /// Mean time to reach over the successes, s.
    pub mean_time: Option<f32>,
    /// Mean speed over all episodes, m/s.
    pub mean_speed: f32,
}

impl Aggregate {
    /// Of the episodes `pick` selects.
    pub fn of(results: &[EpisodeResult], pick: impl Fn(&EpisodeResult) -> bool) -> Self {
        let sel: Vec<&EpisodeResult> = results.iter().filter(|r| pick(r)).collect();
        let times: Vec<f32> = sel.iter().filter_map(|r| r.time_s).collect();
        Self {
            n: sel.len(),
            successes: sel.iter().filter(|r| r.success).count(),
            falls: sel.iter().filter(|r| r.fell).count(),
            mean_time: (!times.is_empty()).then(|| times.iter().sum::<f32>() / times.len() as f32),
            mean_speed: if sel.is_empty() {
                0.0
            } else {
                sel.iter().map(|r| r.mean_speed).sum::<f32>() / sel.len() as f32
            },
        }
    }

    /// Success rate (0 without episodes).
    pub fn rate(&self) -> f64 {
        if self.n == 0 { 0.0 } else { self.successes as f64 / self.n as f64 }
    }

    fn cells(&self) -> String {
        format!(
            "{:5.1}% | {} | {:.2} | {}",
            100.0 * self.rate(),
            self.mean_time.map_or("-".into(), |t| format!("{t:.1}")),
            self.mean_speed,
            self.falls
        )
    }
}

/// The markdown table of f32 and int8 results by sector (and overall).
pub fn table(f32r: &[EpisodeResult], int8r: &[EpisodeResult]) -> String {
    let mut s = String::from(
        "| targets | n | f32 success | f32 time (s) | f32 speed (m/s) | f32 falls | int8 success | int8 time (s) | int8 speed (m/s) | int8 falls |\n|---|---|---|---|---|---|---|---|---|---|\n",
    );
    let mut row = |name: &str, pick: &dyn Fn(&EpisodeResult) -> bool| {
        let (a, b) = (Aggregate::of(f32r, pick), Aggregate::of(int8r, pick));
        s.push_str(&format!("| {name} | {} | {} | {} |\n", a.n, a.cells(), b.cells()));
    };
    row("all", &|_| true);
    for (k, name) in ["front (within 45 deg)", "side (45..135 deg)", "rear (135..180 deg)"].iter().enumerate() {
        row(name, &|r| sector3(r.angle_deg) == k);
    }
    for (k, name) in SECTOR8.iter().enumerate() {
        row(&format!("sector {name} deg"), &|r| sector8(r.angle_deg) == k);
    }
    s
}

/// Success rate by eight sectors as an SVG bar chart.
pub fn sector_plot(f32r: &[EpisodeResult], int8r: &[EpisodeResult]) -> String {
    let cats: Vec<String> = SECTOR8.iter().map(|s| format!("{s} deg")).collect();
    let rates = |r: &[EpisodeResult]| -> Vec<f64> {
        (0..8).map(|k| Aggregate::of(r, |e| sector8(e.angle_deg) == k).rate()).collect()
    };
    crate::plot::bar_chart(
        "approach: success rate by target direction (eight 45-degree sectors)",
        "success rate",
        &cats,
        &[("f32", rates(f32r)), ("int8", rates(int8r))],
        1.0,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sectors() {
        assert_eq!(sector8(0.0), 0);
        assert_eq!(sector8(22.0), 0);
        assert_eq!(sector8(23.0), 1);
        assert_eq!(sector8(180.0), 4);
        assert_eq!(sector8(-179.0), 4);
        assert_eq!(sector8(-50.0), 7);
        assert_eq!(sector3(-30.0), 0);
        assert_eq!(sector3(100.0), 1);
        assert_eq!(sector3(-170.0), 2);
    }

    #[test]
    fn aggregates() {
        let e = |success, fell, t| EpisodeResult {
            angle_deg: 0.0,
            distance: 1.0,
            success,
            time_s: t,
            mean_speed: 0.2,
            fell,
        };
        let r = [e(true, false, Some(4.0)), e(false, true, None), e(true, false, Some(6.0)), e(false, false, None)];
        let a = Aggregate::of(&r, |_| true);
        assert_eq!((a.n, a.successes, a.falls), (4, 2, 1));
        assert_eq!(a.mean_time, Some(5.0));
        assert_eq!(a.rate(), 0.5);
        assert!(table(&r, &r).contains("| all | 4 |"));
    }
}

/// `scoop-sim eval <task>`.
#[derive(Clone, Debug, clap::Args)]
pub struct EvalCli {
    /// The task.
    #[arg(value_enum)]
    pub task: crate::train::TaskName,
    /// The f32 model (default `models/<task>.f32.safetensors`).
    #[arg(long)]
    pub model: Option<std::path::PathBuf>,
    /// The int8 model (default: the f32 path with `f32` -> `int8`).
    #[arg(long)]
    pub int8: Option<std::path::PathBuf>,
    /// Targets (approach) or episodes (meta).
    #[arg(long, default_value_t = 100)]
    pub episodes: usize,
    /// Target radius, m (approach).
    #[arg(long, default_value_t = 5.0)]
    pub radius: f32,
    /// Cubes per episode (meta, Table 4; paper: 10).
    #[arg(long, default_value_t = 10)]
    pub objects: usize,
    /// Another meta-policy to evaluate beside the trained one (meta,
    /// Table 4 ablations), `NAME=PATH` to its f32 file; repeatable.
    #[arg(long)]
    pub ablation: Vec<String>,
    /// Trials per angular sector (scoop_toss, Table 1; paper: 100).
    #[arg(long, default_value_t = 100)]
    pub per_sector: usize,
    /// Trials per object type (scoop_toss, Table 2; paper: 100; 0 skips).
    #[arg(long, default_value_t = 100)]
    pub per_object: usize,
    /// Seed of the targets (fixed: every evaluation sees the same ones).
    #[arg(long, default_value_t = 20_240_601)]
    pub seed: u64,
    /// Rayon threads.
    #[arg(long, default_value_t = 2)]
    pub threads: usize,
    /// Where the table, plot and card go.
    #[arg(long, default_value = "models")]
    pub out: std::path::PathBuf,
    /// Checkpoint directory (its run.json and CSV feed the model card;
    /// default `models/checkpoints/<task>`).
    #[arg(long)]
    pub dir: Option<std::path::PathBuf>,
}

impl EvalCli {
    /// The f32 model's path.
    pub fn model_path(&self) -> std::path::PathBuf {
        self.model.clone().unwrap_or_else(|| format!("models/{}.f32.safetensors", self.task.name()).into())
    }

    /// The f32 and int8 models.
    pub fn models(&self) -> Result<(Model, Model), String> {
        let f = self.model_path();
        let q = self.int8.clone().unwrap_or_else(|| f.to_string_lossy().replace("f32", "int8").into());
        let load = |p: &std::path::Path| Model::load(p).map_err(|e| format!("{}: {e}", p.display()));
        Ok((load(&f)?, load(&q)?))
    }
}

/// The "N iterations, M env steps" part of a provenance string.
pub fn trained_for(provenance: &str) -> String {
    provenance
        .split(';')
        .find(|p| p.contains("iterations,") && p.contains("env steps"))
        .map_or_else(|| "unknown".into(), |p| p.trim().to_string())
}

/// Runs `scoop-sim eval`: prints the table, writes `approach_eval.md`,
/// `approach_eval_sectors.svg` and updates the card.
pub fn run_eval(cli: &EvalCli) -> Result<(), String> {
    crate::train::init_threads(cli.threads);
    let (mf, mq) = cli.models()?;
    match cli.task {
        crate::train::TaskName::ScoopToss => return crate::eval_scoop_toss::run_eval(cli, &mf, &mq),
        crate::train::TaskName::Meta => return crate::eval_meta::run_eval(cli, &mf, &mq),
        crate::train::TaskName::Approach => {}
    }
    let model_path = cli.model_path();
    let t0 = std::time::Instant::now();
    let rf = evaluate(&mf, cli.episodes, cli.radius, cli.seed)?;
    let rq = evaluate(&mq, cli.episodes, cli.radius, cli.seed)?;
    let tab = table(&rf, &rq);
    println!("{tab}");
    println!(
        "({} targets within {} m, seed {}, {:.1} s)",
        cli.episodes,
        cli.radius,
        cli.seed,
        t0.elapsed().as_secs_f32()
    );
    std::fs::create_dir_all(&cli.out).map_err(|e| e.to_string())?;
    let md = format!(
        "`scoop-sim eval approach`: {} targets uniformly within {} m (seed {}), success = scoop centre within 10 cm \
         within 20 s without a fall (an episode ends at a fall), policies run through \
         `scoop_toss::policy::PolicyNetwork` (the runtime's kernels). Time = mean time to reach over the successes; \
         speed = mean horizontal base speed; sectors = direction of the target from the heading at the start \
         (positive = left).\n\nEvaluated model: `{}` (content hash {}), trained: {}.\n\n{tab}\n![sectors](approach_eval_sectors.svg)\n",
        cli.episodes,
        cli.radius,
        cli.seed,
        model_path.display(),
        mf.content_hash().unwrap_or_default(),
        trained_for(&mf.meta.provenance),
    );
    std::fs::write(cli.out.join("approach_eval.md"), md).map_err(|e| e.to_string())?;
    std::fs::write(cli.out.join("approach_eval_sectors.svg"), sector_plot(&rf, &rq)).map_err(|e| e.to_string())?;
    let paths = crate::train::RunPaths { dir: cli.task.dir_or_default(&cli.dir), models: cli.out.clone() };
    if let Ok(settings) = crate::train::load_settings(&paths) {
        let task = Approach::new(settings.approach_options());
        let summary = crate::train::summarize(&paths.csv());
        crate::train::write_card::<Approach>(&cli.out, &settings, &task, &summary).map_err(|e| e.to_string())?;
    }
    Ok(())
}
