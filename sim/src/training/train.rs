//! `scoop-sim train|export <task>`: PPO ([`scoop_ppo`]) on an expert's task
//! ([`PolicyTask`]: approach or scoop_toss), with a progress bar, a CSV log, SVG learning curves, resumable
//! checkpoints (Ctrl-C saves one), and the export of the actor into the
//! runtime's model files plus the model card.
//!
//! Files (the checkpoint directory is committed so the next work session
//! resumes; only the latest checkpoint is kept):
//!
//! | path | what |
//! |---|---|
//! | `<dir>/checkpoint.bin` | trainer state + environment state (scoop-ppo checkpoint, ~1.5 MB) |
//! | `<dir>/run.json` | the run's settings (task options, PPO settings); `--resume` uses them |
//! | `<dir>/progress.csv` | one row per iteration |
//! | `<models>/<task>.{f32,int8}.safetensors` | the exported actor |
//! | `<models>/<task>_learning_curve.svg`, `<task>_reward.svg` | plots |
//! | `<models>/README.md` | the model card (the task's section) |
//!
//! Exact resume: a checkpoint is written right after every world has been
//! restarted ([`scoop_ppo::Trainer::restart_episodes`]; the running episodes
//! are cut as time-outs, bootstrapped), because a world at an episode start
//! is fully described by its episode counter. Every `--checkpoint-every`
//! iterations a run does this whether or not it stops, so a run resumed from
//! a periodic checkpoint continues bit for bit like the uninterrupted run
//! (tested). A Ctrl-C checkpoint adds one such cut at the iteration it
//! stops at.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use scoop_ppo::Trainer;
use scoop_toss::model::Model;

use super::{card::*, log::*, policy_task::*, settings::*};
use crate::tasks::approach::Approach;
use crate::tasks::meta::Meta;
use crate::tasks::scoop_toss::ScoopToss;
use crate::training::rl::TaskEnv;

/// Puts the run's imitation loss (if any) on a new or resumed trainer.
pub(crate) fn apply_imitation<T: PolicyTask>(t: &mut Trainer<TaskEnv<T>>, settings: &RunSettings) -> crate::Result<()> {
    let Some(coef) = settings.imitation_coef else { return Ok(()) };
    let decay = settings.imitation_decay.unwrap_or(0.998);
    if !(coef.is_finite() && coef >= 0.0 && (0.0..=1.0).contains(&decay)) {
        return Err(crate::Error::Options(format!(
            "--imitation-coef {coef} / --imitation-decay {decay}: a weight >= 0 and a factor in [0, 1]"
        )));
    }
    let (obs, actions) = T::demonstration()?;
    Ok(t.set_imitation(scoop_ppo::Imitation { obs, actions, coef, decay })?)
}

/// How to drive a training run (not part of what defines it).
#[derive(Clone, Debug)]
pub struct Drive {
    /// Train until this many iterations in total.
    pub iterations: u64,
    /// Checkpoint (and export) every this many iterations.
    pub checkpoint_every: u64,
    /// Threads of the matmuls in the update.
    pub update_threads: usize,
    /// Show the progress bar.
    pub progress: bool,
    /// Print a log line every this many iterations (0: never).
    pub log_every: u64,
    /// Resume from the checkpoint in the directory.
    pub resume: bool,
    /// On resume: change the entropy bonus weight (recorded in run.json).
    pub set_entropy_coef: Option<f32>,
    /// On resume: change the curriculum's episode pool.
    pub set_curriculum_episodes: Option<u64>,
    /// On resume: move the curriculum to this level (scoop_toss).
    pub set_curriculum_level: Option<u32>,
    /// On resume: change the reward added at a fall.
    pub set_fall_penalty: Option<f32>,
    /// On resume: change the fraction of targets behind the robot (approach).
    pub set_rear_fraction: Option<f32>,
    /// On resume: a change made outside the run's settings (the scene, the
    /// robot), recorded in run.json, the provenance and the card.
    pub record_change: Option<String>,
}

impl Drive {
    /// The resume-only changes asked for, by flag.
    fn resume_changes(&self) -> Vec<&'static str> {
        [
            ("--set-entropy-coef", self.set_entropy_coef.is_some()),
            ("--set-curriculum-episodes", self.set_curriculum_episodes.is_some()),
            ("--set-curriculum-level", self.set_curriculum_level.is_some()),
            ("--set-fall-penalty", self.set_fall_penalty.is_some()),
            ("--set-rear-fraction", self.set_rear_fraction.is_some()),
            ("--record-change", self.record_change.is_some()),
        ]
        .into_iter()
        .filter_map(|(flag, asked)| asked.then_some(flag))
        .collect()
    }
}

/// Saves a checkpoint at an iteration boundary (restarting every world
/// first, see the module docs), then exports, plots and updates the card.
pub(crate) fn checkpoint<T: PolicyTask>(
    trainer: &mut Trainer<TaskEnv<T>>,
    settings: &RunSettings,
    paths: &RunPaths,
) -> crate::Result<()> {
    trainer.restart_episodes();
    trainer.save(paths.checkpoint())?;
    let summary = summarize(&paths.csv());
    std::fs::create_dir_all(&paths.models).map_err(crate::Error::io(&paths.models))?;
    let prov = provenance(settings, trainer.env().task(), &summary);
    export_models(T::ROLE, &trainer.actor_dense(), trainer.env().scales(), &prov, &paths.models)?;
    write_plots(T::NAME, &paths.csv(), &paths.models).map_err(crate::Error::io(&paths.models))?;
    write_card(&paths.models, settings, trainer.env().task(), &summary).map_err(crate::Error::io(&paths.models))
}

/// Builds a trainer: fresh (saving `run.json`) or resumed from the
/// directory's checkpoint with its `run.json`.
pub fn open_trainer<T: PolicyTask>(
    settings: &RunSettings,
    paths: &RunPaths,
    resume: bool,
    update_threads: usize,
) -> crate::Result<(Trainer<TaskEnv<T>>, RunSettings)> {
    std::fs::create_dir_all(&paths.dir).map_err(crate::Error::io(&paths.dir))?;
    if resume {
        let saved = load_settings(paths)?;
        let mut t = Trainer::load(paths.checkpoint(), task_env::<T>(&saved)?)?;
        t.freeze_actor_until(saved.critic_warmup.unwrap_or(0));
        apply_imitation(&mut t, &saved)?;
        t.set_num_threads(update_threads);
        Ok((t, saved))
    } else {
        let mut settings = settings.clone();
        if let Some(src) = &settings.sti_from {
            let copy = paths.dir.join("sti_source.f32.safetensors");
            if src != &copy {
                std::fs::copy(src, &copy).map_err(crate::Error::io(&src))?;
            }
            settings.sti_from = Some(copy);
        }
        if let Some(src) = &settings.sti_takeover {
            let copy = paths.dir.join("sti_approach.f32.safetensors");
            if src != &copy {
                std::fs::copy(src, &copy).map_err(crate::Error::io(&src))?;
            }
            settings.sti_takeover = Some(copy);
        }
        let mut t = Trainer::new(task_env::<T>(&settings)?, settings.ppo(update_threads))?;
        t.freeze_actor_until(settings.critic_warmup.unwrap_or(0));
        apply_imitation(&mut t, &settings)?;
        if let Some(p) = &settings.warm_start {
            let m = Model::load(p).map_err(crate::Error::model_file("--warm-start", p))?;
            t.warm_start_from_model(&m)?;
        }
        settings.experts_provenance = t.env().task().recorded_provenance();
        let json = serde_json::to_string_pretty(&settings).expect("plain data");
        std::fs::write(paths.settings(), json).map_err(crate::Error::io(&paths.settings()))?;
        std::fs::write(paths.csv(), format!("{CSV_HEADER}\n")).map_err(crate::Error::io(&paths.csv()))?;
        Ok((t, settings.clone()))
    }
}

/// The training loop of task `T`. Returns the trainer at the end (tests).
pub fn train<T: PolicyTask>(
    settings: &RunSettings,
    paths: &RunPaths,
    drive: &Drive,
) -> crate::Result<Trainer<TaskEnv<T>>> {
    if !drive.resume && paths.checkpoint().exists() {
        return Err(crate::Error::Options(format!(
            "{} exists: pass --resume to continue it, or remove the directory to start over",
            paths.checkpoint().display()
        )));
    }
    // Every check before `open_trainer`, which writes run.json and the CSV.
    let asked = drive.resume_changes();
    if !drive.resume && !asked.is_empty() {
        return Err(crate::Error::Options(format!(
            "{} change a resumed run (pass --resume); a new run takes the plain options",
            asked.join(", ")
        )));
    }
    if let Some(p) = drive.set_fall_penalty
        && !p.is_finite()
    {
        return Err(crate::Error::Options(format!("--set-fall-penalty {p}: a finite number")));
    }
    let fraction = |flag: &str, f: f32| {
        if (0.0..=1.0).contains(&f) {
            Ok(())
        } else {
            Err(crate::Error::Options(format!("{flag} {f}: a fraction in [0, 1]")))
        }
    };
    if let Some(f) = drive.set_rear_fraction {
        fraction("--set-rear-fraction", f)?;
    }
    if !drive.resume && settings.rear_fraction != 0.0 {
        fraction("--rear-fraction", settings.rear_fraction)?;
        // Refused by tasks without the option, rather than recorded unused.
        T::from_settings(settings).set_rear_fraction(settings.rear_fraction)?;
    }
    let (mut trainer, mut settings) = open_trainer::<T>(settings, paths, drive.resume, drive.update_threads)?;
    let changes_before = settings.changes.len();
    if let Some(c) = drive.set_entropy_coef {
        trainer.set_entropy_coef(c);
        settings.changes.push(format!(
            "iteration {}: entropy coef {} -> {c}",
            trainer.iteration(),
            settings.entropy_coef
        ));
        settings.entropy_coef = c;
    }
    if drive.set_curriculum_episodes.is_some() || drive.set_curriculum_level.is_some() {
        let (e, l) = (drive.set_curriculum_episodes, drive.set_curriculum_level);
        let mut result = Ok(());
        trainer.env_mut().update_task(|t| result = t.change_curriculum(e, l));
        result?;
        if let Some(e) = e {
            settings.changes.push(format!("iteration {}: curriculum pool {e} episodes", trainer.iteration()));
            settings.curriculum_episodes = Some(e);
        }
        if let Some(l) = l {
            settings.changes.push(format!("iteration {}: curriculum set to level {l}", trainer.iteration()));
        }
    }
    if let Some(p) = drive.set_fall_penalty {
        trainer.env_mut().update_task(|t| t.set_fall_penalty(p));
        settings.changes.push(format!(
            "iteration {}: fall penalty {} -> {p}",
            trainer.iteration(),
            settings.fall_penalty
        ));
        settings.fall_penalty = p;
    }
    if let Some(f) = drive.set_rear_fraction {
        let mut result = Ok(());
        trainer.env_mut().update_task(|t| result = t.set_rear_fraction(f));
        result?;
        settings.changes.push(format!(
            "iteration {}: rear-target fraction {} -> {f}",
            trainer.iteration(),
            settings.rear_fraction
        ));
        settings.rear_fraction = f;
    }
    if let Some(what) = &drive.record_change {
        settings.changes.push(format!("iteration {}: {what}", trainer.iteration()));
    }
    // A resumed meta run trains over the expert files as they are now: if
    // they changed since the run started, say so and record the new ones.
    let now = trainer.env().task().recorded_provenance();
    if drive.resume && now.is_some() && now != settings.experts_provenance {
        settings.changes.push(format!(
            "iteration {}: experts now {}",
            trainer.iteration(),
            now.as_deref().unwrap_or_default()
        ));
        settings.experts_provenance = now;
    }
    if settings.changes.len() != changes_before {
        let json = serde_json::to_string_pretty(&settings).expect("plain data");
        std::fs::write(paths.settings(), json).map_err(crate::Error::io(&paths.settings()))?;
    }
    let base_wall = truncate_csv(&paths.csv(), trainer.iteration())?;
    let stop = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(sig, Arc::clone(&stop))
            .map_err(|e| crate::Error::State(format!("signal handler: {e}")))?;
    }
    let bar =
        if drive.progress { indicatif::ProgressBar::new(drive.iterations) } else { indicatif::ProgressBar::hidden() };
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:30} {pos}/{len} it {elapsed_precise} eta {eta} | {msg}")
            .expect("template"),
    );
    bar.set_position(trainer.iteration());
    println!(
        "{} {} from iteration {}: {} envs x {} steps, seed {}; {}",
        if drive.resume { "resuming" } else { "training" },
        T::NAME,
        trainer.iteration(),
        settings.num_envs,
        settings.steps_per_env,
        settings.seed,
        trainer.env().task().describe()
    );
    // Adam's first steps move every weight by about the rate: a trained
    // actor at 1e-3 lost its gait in one update (approach under domain
    // randomisation: KL 76.8 at its first update, successes 93% -> 0%).
    if settings.warm_start.is_some() && settings.learning_rate > 1e-4 && trainer.iteration() == 0 {
        println!(
            "warning: a warm start at learning rate {}: its first update can undo the trained actor (the rate adapts \
             only after it); start at 1e-5 (--learning-rate 0.00001) and let the KL-adaptive rate grow",
            settings.learning_rate
        );
    }
    // A checkpoint restarts every episode (resumes are bit-identical only
    // from episode starts) and with them the curriculum's cohort, which
    // completes only when its slowest episode ends: after a level change
    // the episodes running then end first, so up to two time limits.
    let between = drive.checkpoint_every as f32 * settings.steps_per_env as f32 * scoop_toss::robot::CONTROL_DT;
    let limit = 2.0 * trainer.env().task().scene().episode.timeout;
    if between < limit {
        println!(
            "warning: checkpoints every {between:.1} s of episode time restart every episode, sooner than twice the \
             episode time limit ({limit} s): curriculum decisions need every episode of a cohort to end, so a curriculum may never move; \
             use --checkpoint-every {} or more",
            (limit / (settings.steps_per_env as f32 * scoop_toss::robot::CONTROL_DT)).ceil()
        );
    }
    let t0 = Instant::now();
    while trainer.iteration() < drive.iterations {
        let stats = trainer.iterate();
        let counts = trainer.env_mut().take_stats();
        let fields = trainer.env().task().progress_fields();
        let radius = fields.radius;
        let wall = base_wall + t0.elapsed().as_secs_f64();
        let steps = trainer.state().total_steps;
        append_progress(&paths.csv(), &ProgressRow::new(&stats, steps, wall, &counts, &fields))?;
        trainer.env_mut().update_curriculum();
        let pct = |v: Option<f32>| v.map_or("-".into(), |s| format!("{:.1}%", 100.0 * s));
        let b = &counts.by_start;
        // Load rate by start kind, where a kind ran this iteration.
        let mut by_start = String::new();
        for (name, t) in [("ground", b.ground), ("in-scoop", b.in_scoop), ("demo", b.demo_all()), ("sti", b.sti)] {
            if t.episodes > 0 && t.episodes != counts.episodes {
                by_start.push_str(&format!(", {name} {}", pct(t.load_rate())));
            }
        }
        let demo_first = fields.demo_first_state.map_or(String::new(), |k| format!(", demo from {k}"));
        let msg = format!(
            "{:.0} steps/s, reward {:.3}, success {}, falls {}, scoop {}, load {}{by_start}, radius {radius:.2}, level {}{demo_first}",
            stats.steps_per_s,
            stats.mean_reward,
            pct(counts.success_rate()),
            pct(counts.fall_rate()),
            pct(counts.scoop_rate()),
            pct(counts.load_rate()),
            fields.level,
        );
        bar.set_position(trainer.iteration());
        bar.set_message(msg.clone());
        if drive.log_every > 0 && trainer.iteration() % drive.log_every == 0 {
            bar.suspend(|| println!("it {} | {} env steps | {wall:.0} s | {msg}", trainer.iteration(), steps));
        }
        let stopping = stop.load(Ordering::Relaxed);
        if stopping || trainer.iteration() % drive.checkpoint_every == 0 || trainer.iteration() == drive.iterations {
            checkpoint(&mut trainer, &settings, paths)?;
            bar.suspend(|| println!("checkpoint at iteration {} -> {}", trainer.iteration(), paths.dir.display()));
        }
        if stopping {
            bar.abandon_with_message("stopped by signal; checkpoint saved");
            return Ok(trainer);
        }
    }
    bar.finish();
    Ok(trainer)
}

/// `scoop-sim export <task>`: the checkpoint's actor into the model files
/// and the card (no training).
pub fn export_from_checkpoint<T: PolicyTask>(paths: &RunPaths) -> crate::Result<(PathBuf, PathBuf)> {
    let settings = load_settings(paths)?;
    let (saved, task) = read_checkpoint::<T>(&settings, paths)?;
    let summary = summarize_upto(&paths.csv(), saved.state.iteration);
    std::fs::create_dir_all(&paths.models).map_err(crate::Error::io(&paths.models))?;
    let prov = provenance(&settings, &task, &summary);
    let scales = crate::tasks::training_scales();
    let out = export_models(T::ROLE, &saved.actor_dense(), &scales, &prov, &paths.models)?;
    write_plots(T::NAME, &paths.csv(), &paths.models).map_err(crate::Error::io(&paths.models))?;
    write_card(&paths.models, &settings, &task, &summary).map_err(crate::Error::io(&paths.models))?;
    Ok(out)
}

/// A run's checkpoint and its task as saved (curriculum included), read
/// without building the training environment: no worlds, no expert
/// networks, no STI collection.
pub fn read_checkpoint<T: PolicyTask>(
    settings: &RunSettings,
    paths: &RunPaths,
) -> crate::Result<(scoop_ppo::SavedRun, T)> {
    let saved = scoop_ppo::SavedRun::read(paths.checkpoint())?;
    let mut task = T::from_settings(settings);
    if let Some(state) = &saved.env_state {
        let (_, curriculum) = crate::training::rl::parse_env_state(state)?;
        task.set_curriculum_state(&curriculum)?;
    }
    task.restore_provenance(settings)?;
    Ok((saved, task))
}

/// `scoop-sim train <task>`.
#[derive(Clone, Debug, clap::Args)]
pub struct TrainCli {
    /// The task.
    #[arg(value_enum)]
    pub task: TaskName,
    /// The run's settings (ignored with --resume: the directory's run.json
    /// holds them).
    #[command(flatten)]
    pub settings: RunSettings,
    /// Train until this many iterations in total.
    #[arg(long, default_value_t = 1_000_000)]
    pub iterations: u64,
    /// Rayon threads (worlds in parallel, and the update's matmuls).
    #[arg(long, default_value_t = 2)]
    pub threads: usize,
    /// Matmul threads in the PPO update.
    #[arg(long, default_value_t = 2)]
    pub update_threads: usize,
    /// Checkpoint, export and plot every this many iterations.
    #[arg(long, default_value_t = 50)]
    pub checkpoint_every: u64,
    /// Print a log line every this many iterations.
    #[arg(long, default_value_t = 10)]
    pub log_every: u64,
    /// No progress bar (logs).
    #[arg(long)]
    pub no_progress: bool,
    /// Continue from the directory's checkpoint.
    #[arg(long)]
    pub resume: bool,
    /// With --resume: change the entropy bonus weight from now on.
    #[arg(long, requires = "resume")]
    pub set_entropy_coef: Option<f32>,
    /// With --resume: pool at least this many episodes per curriculum
    /// decision from now on.
    #[arg(long, requires = "resume")]
    pub set_curriculum_episodes: Option<u64>,
    /// With --resume: move the curriculum to this level (scoop_toss: radius
    /// level x 5 cm, load time limit 1 s + level x 0.5 s).
    #[arg(long, requires = "resume")]
    pub set_curriculum_level: Option<u32>,
    /// With --resume: change the reward added at a fall from now on.
    #[arg(long, requires = "resume", allow_hyphen_values = true)]
    pub set_fall_penalty: Option<f32>,
    /// With --resume: change the fraction of targets drawn behind the robot
    /// (approach) from now on.
    #[arg(long, requires = "resume")]
    pub set_rear_fraction: Option<f32>,
    /// With --resume: record a change made outside the run's settings (the
    /// scene or the robot changed in code) in run.json and the card.
    #[arg(long, requires = "resume")]
    pub record_change: Option<String>,
    /// Checkpoint directory (default `models/checkpoints/<task>`).
    #[arg(long)]
    pub dir: Option<PathBuf>,
    /// Where the models, plots and card go at each checkpoint (default
    /// `runs/train/<checkpoint directory name>`). The shipped models and
    /// card change only when this is `models`, so a fine-tune or a
    /// stopped experiment never overwrites them by accident; `scoop-sim
    /// export` puts a checkpoint into `models/` when it is to ship.
    #[arg(long)]
    pub models: Option<PathBuf>,
}

impl TrainCli {
    /// The run's checkpoint and export directories.
    pub fn paths(&self) -> RunPaths {
        let dir = self.task.dir_or_default(&self.dir);
        let models = self.models.clone().unwrap_or_else(|| {
            PathBuf::from("runs/train").join(dir.file_name().unwrap_or(std::ffi::OsStr::new(self.task.name())))
        });
        RunPaths { dir, models }
    }
}

/// `scoop-sim export <task>`.
#[derive(Clone, Debug, clap::Args)]
pub struct ExportCli {
    /// The task.
    #[arg(value_enum)]
    pub task: TaskName,
    /// Checkpoint directory (default `models/checkpoints/<task>`).
    #[arg(long)]
    pub dir: Option<PathBuf>,
    /// Where the models, plots and card go.
    #[arg(long, default_value = "models")]
    pub models: PathBuf,
}

/// Sets the global rayon pool's size (once per process).
pub fn init_threads(threads: usize) {
    // A second call (tests) keeps the first pool.
    let _ = rayon::ThreadPoolBuilder::new().num_threads(threads).build_global();
}

/// Runs `scoop-sim train`.
pub fn run_train(cli: &TrainCli) -> crate::Result<()> {
    init_threads(cli.threads);
    let paths = cli.paths();
    println!("exports at each checkpoint go to {}", paths.models.display());
    let drive = Drive {
        iterations: cli.iterations,
        checkpoint_every: cli.checkpoint_every.max(1),
        update_threads: cli.update_threads,
        progress: !cli.no_progress,
        log_every: cli.log_every,
        resume: cli.resume,
        set_entropy_coef: cli.set_entropy_coef,
        set_curriculum_episodes: cli.set_curriculum_episodes,
        set_curriculum_level: cli.set_curriculum_level,
        set_fall_penalty: cli.set_fall_penalty,
        set_rear_fraction: cli.set_rear_fraction,
        record_change: cli.record_change.clone(),
    };
    let (iteration, steps) = match cli.task {
        TaskName::Approach => {
            let t = train::<Approach>(&cli.settings, &paths, &drive)?;
            (t.iteration(), t.state().total_steps)
        }
        TaskName::ScoopToss => {
            let t = train::<ScoopToss>(&cli.settings, &paths, &drive)?;
            (t.iteration(), t.state().total_steps)
        }
        TaskName::Meta => {
            let t = train::<Meta>(&cli.settings, &paths, &drive)?;
            (t.iteration(), t.state().total_steps)
        }
    };
    println!("stopped at iteration {iteration} ({steps} env steps)");
    Ok(())
}

/// Runs `scoop-sim export`.
pub fn run_export(cli: &ExportCli) -> crate::Result<()> {
    let paths = RunPaths { dir: cli.task.dir_or_default(&cli.dir), models: cli.models.clone() };
    let (f, q) = match cli.task {
        TaskName::Approach => export_from_checkpoint::<Approach>(&paths)?,
        TaskName::ScoopToss => export_from_checkpoint::<ScoopToss>(&paths)?,
        TaskName::Meta => export_from_checkpoint::<Meta>(&paths)?,
    };
    println!("wrote {} and {}", f.display(), q.display());
    Ok(())
}
