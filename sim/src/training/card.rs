//! The model card: a run's provenance, the exported model files (f32 and
//! int8) and the task's section of `models/README.md`.

use std::path::{Path, PathBuf};

use scoop_ppo::PpoConfig;
use scoop_toss::model::{Model, ModelMeta, Role};
use scoop_toss::quantize::quantize_model;

use super::{log::*, policy_task::*, settings::*};
use crate::tasks::Task;

/// The provenance string of an exported model.
pub fn provenance<T: Task>(settings: &RunSettings, task: &T, s: &RunSummary) -> String {
    format!(
        "scoop-ppo PPO (rsl_rl semantics) in scoop-sim (rapier3d 0.36); {}; {} iterations, {} env steps, {:.0} s training wall time on 2 CPU cores; seed {}, {} envs x {} steps, lr {} (adaptive, KL 0.01), {} epochs x {} mini-batches, entropy {}, init std {}{}{}{}{}",
        task.describe(),
        s.iterations,
        s.env_steps,
        s.wall_s,
        settings.seed,
        settings.num_envs,
        settings.steps_per_env,
        settings.learning_rate,
        settings.epochs,
        settings.mini_batches,
        settings.entropy_coef,
        settings.init_noise_std,
        settings.warm_start.as_ref().map_or(String::new(), |p| format!(", warm start {}", p.display())),
        if settings.changes.is_empty() {
            String::new()
        } else {
            format!(", changed on resume: {}", settings.changes.join("; "))
        },
        settings.sti_from.as_ref().map_or(String::new(), |p| match settings.sti_arrival_rule() {
            Some((r, v, q)) => format!(
                ", STI fine-tuning: every episode starts from one of {} worlds where the other expert ({}) handed over under the arrival rule (cube within {r} m of the ready point, trunk below {v} m/s, pose within {q} rad; cubes within {} m), the target kept",
                settings.sti_states.unwrap_or(crate::starts::sti::STI_STATES),
                p.display(),
                crate::starts::sti::ARRIVAL_PLACEMENT_RADIUS
            ),
            None => match &settings.sti_takeover {
                Some(a) => format!(
                    ", STI fine-tuning: every episode starts from one of {} states where approach takes over in the main job (start and hand-backs; approach {}, scoop_toss {}, {} s episodes), the next target kept",
                    settings.sti_states.unwrap_or(crate::starts::sti::STI_STATES),
                    a.display(),
                    p.display(),
                    crate::starts::sti::TAKEOVER_EPISODE_S
                ),
                None => format!(
                    ", STI fine-tuning: every episode starts from one of {} robot states of the other expert's rollouts ({})",
                    settings.sti_states.unwrap_or(crate::starts::sti::STI_STATES),
                    p.display()
                ),
            },
        }),
        settings
            .randomization()
            .ok()
            .flatten()
            .map_or(String::new(), |r| format!(", domain randomisation per episode: {}", r.describe()))
    )
}

/// Writes `<role>.f32.safetensors` and `<role>.int8.safetensors`.
pub fn export_models(
    role: Role,
    actor: &scoop_toss::mlp::DenseMlp,
    scales: &scoop_toss::observation::ObservationScales,
    provenance: &str,
    models: &Path,
) -> crate::Result<(PathBuf, PathBuf)> {
    let mut meta = ModelMeta::contract(role, provenance);
    meta.obs = scales.clone();
    let model = Model { meta, weights: scoop_toss::model::Weights::F32(actor.clone()) };
    // Before anything is written: a checkpoint of another task (a wrong
    // --dir) must not overwrite this role's good files.
    model.check_compatible(role).map_err(crate::Error::model(format!("the checkpoint's actor for {}", role.name())))?;
    let name = role.name();
    let f = models.join(format!("{name}.f32.safetensors"));
    let q = models.join(format!("{name}.int8.safetensors"));
    model.save(&f).map_err(crate::Error::model_file("", &f))?;
    let calibration = scoop_toss::quantize::synthetic_observations(2000, 0);
    quantize_model(&model, &calibration).and_then(|m| m.save(&q)).map_err(crate::Error::model_file("", &q))?;
    Ok((f, q))
}

/// Writes (or updates) task `T`'s section of `models/README.md`.
pub fn write_card<T: PolicyTask>(
    models: &Path,
    settings: &RunSettings,
    task: &T,
    s: &RunSummary,
) -> std::io::Result<()> {
    let name = T::NAME;
    let (begin, end) = (format!("<!-- {name}:begin -->"), format!("<!-- {name}:end -->"));
    let mut eval = std::fs::read_to_string(models.join(format!("{name}_eval.md")))
        .unwrap_or_else(|_| format!("Not evaluated yet: `cargo run -p scoop-sim --release -- eval {name}`.\n"));
    // The robustness table (`eval approach --robustness`), where measured.
    if let Ok(r) = std::fs::read_to_string(models.join(format!("{name}_robustness.md"))) {
        eval = format!("{eval}\n#### Robustness\n\n{r}");
    }
    let hours = s.wall_s / 3600.0;
    // A warm start's own run (its CSV beside the actor file) counts toward
    // the cost of this model.
    let before = settings.warm_start.as_ref().and_then(|p| {
        let csv = p.parent()?.join("progress.csv");
        csv.exists().then(|| summarize(&csv))
    });
    let before = before.map_or(String::new(), |b| {
        format!(
            "| warm-start run (`{}`) | {} iterations, {} env steps, {:.0} s; in all {:.1} M env steps, {:.2} h |\n",
            settings.warm_start.as_ref().map(|p| p.display().to_string()).unwrap_or_default(),
            b.iterations,
            b.env_steps,
            b.wall_s,
            (b.env_steps + s.env_steps) as f64 / 1e6,
            (b.wall_s + s.wall_s) / 3600.0
        )
    });
    let section = format!(
        r#"{begin}
## {name} (`{name}.f32.safetensors`, `{name}.int8.safetensors`)

**What**: {what}

**How trained**: `scoop-sim train {name}` (scoop-ppo: PPO with rsl_rl
semantics, GAE 0.99/0.95, clip 0.2, adaptive lr) in scoop-sim (rapier3d,
200 Hz physics, 50 Hz policy) on this project's 2-core VM.

| | |
|---|---|
| iterations | {iters} |
| environment steps | {steps} ({msteps:.1} M) |
| training wall time | {wall:.0} s ({hours:.2} h) |
{before}| throughput (last 20 iterations) | {sps} env steps/s |
| training success rate (last 20 iterations) | {succ} |
| seed | {seed} |
| envs x steps per env | {ne} x {spe} |
| PPO | lr {lr} adaptive (KL {kl}), {ep} epochs x {mb} mini-batches, entropy {ent}, init std {std} |
{changes}
{task_part}
Learning curves (training episodes; CSV: `checkpoints/{name}/progress.csv`):

![success]({name}_learning_curve.svg) ![reward]({name}_reward.svg){starts}

### Evaluation

{eval}
Provenance string in the files: `{prov}`
{end}
"#,
        what = task.card_what(),
        iters = s.iterations,
        steps = s.env_steps,
        msteps = s.env_steps as f64 / 1e6,
        wall = s.wall_s,
        sps = s.recent_steps_per_s.map_or("-".into(), |v| format!("{v:.0}")),
        succ = s.recent_success.map_or("-".into(), |v| format!("{:.1}%", 100.0 * v)),
        seed = settings.seed,
        ne = settings.num_envs,
        spe = settings.steps_per_env,
        lr = settings.learning_rate,
        kl = settings.desired_kl.unwrap_or(PpoConfig::default().desired_kl),
        ep = settings.epochs,
        mb = settings.mini_batches,
        ent = settings.entropy_coef,
        std = settings.init_noise_std,
        task_part = task.card_task(settings),
        changes = if settings.changes.is_empty() {
            String::new()
        } else {
            format!("| changed when resumed | {} |\n", settings.changes.join("; "))
        },
        prov = provenance(settings, task, s),
        starts = if models.join(format!("{name}_starts.svg")).exists() {
            format!(" ![load rate by start]({name}_starts.svg)")
        } else {
            String::new()
        },
    );
    let path = models.join("README.md");
    let old = std::fs::read_to_string(&path)
        .unwrap_or_else(|_| "# Models\n\nTrained networks shipped with the runtime, one section per model.\n\n".into());
    let new = match (old.find(&begin), old.find(&end)) {
        (Some(a), Some(b)) if b > a => format!("{}{}{}", &old[..a], section.trim_end(), &old[b + end.len()..]),
        _ => format!("{}\n\n{}", old.trim_end(), section.trim_end()),
    };
    // Trimmed: the tail after the last section kept its newline, so each
    // write added one more.
    std::fs::write(path, format!("{}\n", new.trim_end()))
}
