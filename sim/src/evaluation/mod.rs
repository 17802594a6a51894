//! `scoop-sim eval <task>`: the evaluations, one module per task
//! ([`approach`]: success by sector, gait, robustness; [`scoop_toss`]: the
//! paper's Tables 1 and 2; [`meta`]: Table 4 and its ablations), every
//! policy run through the runtime's kernels (f32 and int8 side by side).
//! This module holds the command line and the dispatch.

use ::scoop_toss::model::Model;

use crate::physics::dynamics::Dynamics;

pub mod approach;
pub mod meta;
pub mod scoop_toss;

/// `scoop-sim eval <task>`.
#[derive(Clone, Debug, clap::Args)]
pub struct EvalCli {
    /// The task.
    #[arg(value_enum)]
    pub task: crate::training::policy_task::TaskName,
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
    /// Where the tables and plots go. The shipped card (`models/README.md`
    /// and its eval tables) changes only when this is `models`, so another
    /// seed or model never rewrites it by accident.
    #[arg(long, default_value = "runs/eval")]
    pub out: std::path::PathBuf,
    /// Checkpoint directory (its run.json and CSV feed the model card;
    /// default `models/checkpoints/<task>`).
    #[arg(long)]
    pub dir: Option<std::path::PathBuf>,
    /// The world to evaluate in (approach; default nominal). A changed
    /// world prints its tables and writes nothing.
    #[command(flatten)]
    pub dynamics: DynamicsArgs,
    /// Approach: the robustness table (nominal, foot friction 0.6 and 1.2,
    /// trunk mass x0.8 and x1.2, 20 ms latency, sensor noise), f32 and
    /// int8, printed and written to `<out>/approach_robustness.md`.
    #[arg(long)]
    pub robustness: bool,
}

/// A changed world from the command line (`scoop-sim eval approach
/// --friction 0.6`).
#[derive(Clone, Debug, Default, clap::Args)]
pub struct DynamicsArgs {
    /// Effective foot-ground friction coefficient (nominal 1.0).
    #[arg(long)]
    pub friction: Option<f32>,
    /// Factor on the trunk's mass and inertia.
    #[arg(long, default_value_t = 1.0)]
    pub mass_scale: f32,
    /// Extra mass at the trunk's centre of mass, kg.
    #[arg(long, default_value_t = 0.0)]
    pub payload_kg: f32,
    /// Factor on every joint torque.
    #[arg(long, default_value_t = 1.0)]
    pub motor_strength: f32,
    /// Factor on the proportional gains.
    #[arg(long, default_value_t = 1.0)]
    pub kp_scale: f32,
    /// Factor on the derivative gains.
    #[arg(long, default_value_t = 1.0)]
    pub kd_scale: f32,
    /// Action latency, ms (rounded to the 5 ms physics step, at most 20).
    #[arg(long, default_value_t = 0.0)]
    pub latency_ms: f32,
    /// Sensor noise level (1: `dynamics::NOISE_SCALES`).
    #[arg(long, default_value_t = 0.0)]
    pub obs_noise: f32,
    /// Kicks to the trunk: largest velocity change (m/s) and interval (s).
    #[arg(long, value_names = ["SPEED", "INTERVAL"], num_args = 2)]
    pub push: Option<Vec<f32>>,
}

impl DynamicsArgs {
    /// The world these arguments describe; an error for a value out of range.
    pub fn dynamics(&self) -> crate::Result<Dynamics> {
        let positive = |name: &str, v: f32| {
            if v.is_finite() && v > 0.0 {
                Ok(v)
            } else {
                Err(crate::Error::Options(format!("--{name} must be a positive number, got {v}")))
            }
        };
        if let Some(f) = self.friction {
            positive("friction", f)?;
        }
        if !(0.0..=20.0).contains(&self.latency_ms) {
            return Err(crate::Error::Options(format!(
                "--latency-ms must be within 0-20 ms (one policy period), got {}",
                self.latency_ms
            )));
        }
        if !(self.obs_noise.is_finite()
            && self.obs_noise >= 0.0
            && self.payload_kg.is_finite()
            && self.payload_kg >= 0.0)
        {
            return Err(crate::Error::options("--obs-noise and --payload-kg must be finite and not negative"));
        }
        Ok(Dynamics {
            foot_friction: self.friction,
            mass_scale: positive("mass-scale", self.mass_scale)?,
            payload_kg: self.payload_kg,
            motor_strength: positive("motor-strength", self.motor_strength)?,
            kp_scale: positive("kp-scale", self.kp_scale)?,
            kd_scale: positive("kd-scale", self.kd_scale)?,
            latency_substeps: Dynamics::substeps_for_ms(self.latency_ms),
            obs_noise: self.obs_noise,
            push: match self.push.as_deref() {
                Some([speed, interval]) => Some(crate::physics::dynamics::Push {
                    max_speed: positive("push speed", *speed)?,
                    interval_s: positive("push interval", *interval)?,
                }),
                _ => None,
            },
        })
    }
}

/// Worlds drawn per episode from the command line (`--latency-ms-range 0
/// 20`): each episode's action latency and foot-ground friction from a
/// range ([`crate::physics::dynamics::Randomization`], the rest nominal),
/// for the main job's searches and recordings.
#[derive(Clone, Debug, Default, clap::Args)]
pub struct RandomizationArgs {
    /// Each episode's action latency drawn from this range, ms (0-20).
    #[arg(long, value_names = ["LO", "HI"], num_args = 2)]
    pub latency_ms_range: Option<Vec<f32>>,
    /// Each episode's effective foot-ground friction drawn from this range
    /// (nominal 1.0).
    #[arg(long, value_names = ["LO", "HI"], num_args = 2)]
    pub friction_range: Option<Vec<f32>>,
}

impl RandomizationArgs {
    /// The randomization these arguments ask for (`None`: the nominal
    /// world); an error for a range out of bounds.
    pub fn randomization(&self) -> crate::Result<Option<crate::physics::dynamics::Randomization>> {
        let range = |r: &Option<Vec<f32>>, name: &str, min: f32, max: f32| match r.as_deref() {
            None => Ok(None),
            Some(&[lo, hi]) if lo.is_finite() && hi.is_finite() && min <= lo && lo <= hi && hi <= max => {
                Ok(Some((lo, hi)))
            }
            Some(v) => Err(crate::Error::Options(format!("--{name}: want {min} <= LO <= HI <= {max}, got {v:?}"))),
        };
        let latency_ms = range(&self.latency_ms_range, "latency-ms-range", 0.0, 20.0)?;
        let friction = range(&self.friction_range, "friction-range", 0.05, 2.0)?;
        Ok((latency_ms.is_some() || friction.is_some()).then_some(crate::physics::dynamics::Randomization {
            latency_ms,
            friction,
            ..Default::default()
        }))
    }
}

impl RandomizationArgs {
    /// `scene` with its worlds drawn as these arguments ask.
    pub fn applied_to(&self, mut scene: crate::SceneConfig) -> crate::Result<crate::SceneConfig> {
        scene.randomization = self.randomization()?;
        Ok(scene)
    }
}

impl EvalCli {
    /// The f32 model's path.
    pub fn model_path(&self) -> std::path::PathBuf {
        self.model.clone().unwrap_or_else(|| format!("models/{}.f32.safetensors", self.task.name()).into())
    }

    /// The f32 and int8 models.
    pub fn models(&self) -> crate::Result<(Model, Model)> {
        let f = self.model_path();
        let q = self.int8.clone().unwrap_or_else(|| f.to_string_lossy().replace("f32", "int8").into());
        let load = |p: &std::path::Path| Model::load(p).map_err(crate::Error::model_file("", p));
        Ok((load(&f)?, load(&q)?))
    }
}

/// Runs `scoop-sim eval`: the task's evaluation, its tables printed and
/// written under `--out`.
pub fn run_eval(cli: &EvalCli) -> crate::Result<()> {
    crate::training::train::init_threads(cli.threads);
    let (mf, mq) = cli.models()?;
    match cli.task {
        crate::training::policy_task::TaskName::ScoopToss => scoop_toss::run_eval(cli, &mf, &mq),
        crate::training::policy_task::TaskName::Meta => meta::run_eval(cli, &mf, &mq),
        crate::training::policy_task::TaskName::Approach => approach::run_eval(cli, &mf, &mq),
    }
}

#[cfg(test)]
mod tests {
    use super::RandomizationArgs;

    #[test]
    fn randomization_args_give_the_ranges_asked_and_refuse_bad_ones() {
        assert!(RandomizationArgs::default().randomization().unwrap().is_none(), "nothing asked: the nominal world");
        let r = RandomizationArgs { latency_ms_range: Some(vec![0.0, 10.0]), friction_range: Some(vec![0.6, 1.2]) }
            .randomization()
            .unwrap()
            .expect("ranges asked");
        assert_eq!((r.latency_ms, r.friction), (Some((0.0, 10.0)), Some((0.6, 1.2))));
        assert_eq!((r.mass_scale, r.obs_noise, r.push), (None, 0.0, None), "the rest stays nominal");
        // Draws stay inside the ranges and differ between episodes.
        let draws: Vec<_> = (0..32).map(|seed| r.draw(seed)).collect();
        assert!(
            draws.iter().all(|d| d.latency_substeps <= 2 && d.foot_friction.is_some_and(|f| (0.6..=1.2).contains(&f)))
        );
        assert!(draws.iter().any(|d| d.latency_substeps != draws[0].latency_substeps));
        for bad in [
            RandomizationArgs { latency_ms_range: Some(vec![5.0, 30.0]), ..Default::default() },
            RandomizationArgs { latency_ms_range: Some(vec![10.0, 5.0]), ..Default::default() },
            RandomizationArgs { friction_range: Some(vec![0.0, 1.0]), ..Default::default() },
            RandomizationArgs { friction_range: Some(vec![f32::NAN, 1.0]), ..Default::default() },
        ] {
            let e = bad.randomization().unwrap_err().to_string();
            assert!(e.contains("-range: want"), "{e}");
        }
    }
}
