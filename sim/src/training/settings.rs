//! A training run's settings (`run.json`: the task's options and the PPO
//! settings, every flag of `scoop-sim train`), its paths, and the task names.

use std::path::PathBuf;

use scoop_ppo::PpoConfig;
use serde::{Deserialize, Serialize};

use crate::tasks::approach::{ApproachOptions, Arrival, RadiusCurriculum};
use crate::tasks::meta::MetaOptions;
use crate::tasks::scoop_toss::{Ablation, Curriculum, ScoopTossOptions};

/// The run's settings: everything that defines it, saved as `run.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, clap::Args)]
pub struct RunSettings {
    /// Parallel worlds.
    #[arg(long, default_value_t = 512)]
    pub num_envs: usize,
    /// Rollout length per world per iteration.
    #[arg(long, default_value_t = 24)]
    pub steps_per_env: usize,
    /// Seed (worlds and trainer).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Initial learning rate (KL-adaptive).
    #[arg(long, default_value_t = 1e-3)]
    pub learning_rate: f32,
    /// PPO epochs per iteration.
    #[arg(long, default_value_t = 5)]
    pub epochs: usize,
    /// Mini-batches per epoch.
    #[arg(long, default_value_t = 4)]
    pub mini_batches: usize,
    /// Entropy bonus weight.
    #[arg(long, default_value_t = 0.01)]
    pub entropy_coef: f32,
    /// Initial action std.
    #[arg(long, default_value_t = 1.0)]
    pub init_noise_std: f32,
    /// Option: end episodes when the robot falls (paper: no).
    #[arg(long)]
    pub terminate_on_fall: bool,
    /// Option (approach): a trunk tilted over 30 degrees for this long, s,
    /// is a fall too (paper: not said; default never).
    #[arg(long)]
    #[serde(default)]
    pub down_limit: Option<f32>,
    /// Option: reward added on a fall step (paper: 0).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub fall_penalty: f32,
    /// Option (approach): reward added on the successful step (paper: 0).
    #[arg(long, default_value_t = 0.0)]
    #[serde(default)]
    pub success_bonus: f32,
    /// Option: factor on r_reg (paper: 1).
    #[arg(long, default_value_t = 1.0)]
    pub reg_scale: f32,
    /// Option: multiply rewards by the policy period 0.02 s (legged_gym).
    #[arg(long)]
    pub dt_scale: bool,
    /// Option (approach): target-radius curriculum starting at this radius,
    /// m (scoop_toss always runs the paper's curriculum from 0).
    #[arg(long)]
    pub curriculum_start: Option<f32>,
    /// Curriculum increment, m (approach 0.5, scoop_toss the paper's 0.05).
    #[arg(long)]
    pub curriculum_step: Option<f32>,
    /// Curriculum: success rate that widens the radius (0.8).
    #[arg(long)]
    pub curriculum_threshold: Option<f32>,
    /// Curriculum: episodes pooled before each decision (approach 500,
    /// scoop_toss the paper's 10).
    #[arg(long)]
    pub curriculum_episodes: Option<u64>,
    /// Option (scoop_toss): fraction of episodes that start with the cube in
    /// the scoop (paper: 0).
    #[arg(long, default_value_t = 0.0)]
    #[serde(default)]
    pub in_scoop_fraction: f32,
    /// Option (scoop_toss): fraction of episodes that start mid-way through
    /// the scripted ground scoop (paper: 0).
    #[arg(long, default_value_t = 0.0)]
    #[serde(default)]
    pub ground_scoop_fraction: f32,
    /// PPO: the KL divergence per update the adaptive learning rate aims at
    /// (rsl_rl's 0.01 when absent). Lower keeps a warm-started actor's
    /// updates smaller.
    #[arg(long)]
    #[serde(default)]
    pub desired_kl: Option<f32>,
    /// Option: start each world's first episode at a random point of its
    /// time limit, so the worlds do not stay in phase (legged_gym does;
    /// rsl_rl's default here: all start together).
    #[arg(long)]
    #[serde(default)]
    pub desync_starts: bool,
    /// PPO option: the adaptive learning rate's floor (rsl_rl: 1e-5). A
    /// low KL target needs a lower floor, or the rate sits on it and the
    /// KL stays above the target.
    #[arg(long)]
    #[serde(default)]
    pub lr_min: Option<f32>,
    /// PPO option: clip the actor's and the critic's gradients each to the
    /// norm limit, not together (rsl_rl: together).
    #[arg(long)]
    #[serde(default)]
    pub separate_grad_clip: bool,
    /// PPO option: a fixed critic learning rate (rsl_rl: the actor's
    /// adaptive one).
    #[arg(long)]
    #[serde(default)]
    pub critic_lr: Option<f32>,
    /// Iterations at the start of the run whose updates train the critic
    /// alone (for a warm start: the actor waits for a critic that knows the
    /// task; default 0).
    #[arg(long)]
    #[serde(default)]
    pub critic_warmup: Option<u64>,
    /// Option (scoop_toss): weight of an auxiliary imitation loss on the
    /// scripted demonstration (DAPG-style: the squared error of the actor's
    /// mean to the demonstrated action, on DART-noised recordings), decaying
    /// by `--imitation-decay` per iteration (paper: none; off when absent).
    #[arg(long)]
    #[serde(default)]
    pub imitation_coef: Option<f32>,
    /// Factor per iteration on the imitation weight (default 0.998).
    #[arg(long)]
    #[serde(default)]
    pub imitation_decay: Option<f32>,
    /// Option (scoop_toss): load time limit at curriculum level 0, s
    /// (paper: 1; it grows by the curriculum's 0.5 s per level).
    #[arg(long)]
    #[serde(default)]
    pub load_time_limit: Option<f32>,
    /// Option (scoop_toss): how long the cube must stay in the tray to end
    /// the episode as a success, s (paper: 5). Shorter spends fewer samples
    /// standing with a loaded cube, more on loading.
    #[arg(long)]
    #[serde(default)]
    pub retain: Option<f32>,
    /// Option (scoop_toss): ground starts from the settled robot with the
    /// cube placed relative to the settled scoop tip, at a random yaw
    /// (default: the robot dropped from the start height, the cube placed
    /// from the default pose's kinematics).
    #[arg(long)]
    #[serde(default)]
    pub settled_start: bool,
    /// Option (scoop_toss): an episode cut by the load time limit ends as a
    /// failure (no bootstrap; default: a time-out, bootstrapped).
    #[arg(long)]
    #[serde(default)]
    pub load_limit_terminal: bool,
    /// Option (scoop_toss): backplay over the demonstration's states: the
    /// window of states ground-scoop starts draw grows back towards the cube
    /// on the ground once its newest states load above this rate (paper:
    /// no demonstrations; off when absent).
    #[arg(long)]
    #[serde(default)]
    pub backplay_threshold: Option<f32>,
    /// Option (scoop_toss): episodes from the newest backplay states pooled
    /// per decision (default 256).
    #[arg(long)]
    #[serde(default)]
    pub backplay_episodes: Option<u64>,
    /// Option (scoop_toss): demonstration states added per backplay
    /// decision (default 2).
    #[arg(long)]
    #[serde(default)]
    pub backplay_step: Option<usize>,
    /// Option (approach): fraction of targets drawn behind the robot, within
    /// 30 deg of straight back (paper: 0, uniform).
    #[arg(long, default_value_t = 0.0)]
    #[serde(default)]
    pub rear_fraction: f32,
    /// Option (approach): the arrival rule for the hand-over to scoop_toss
    /// (paper: none): success needs the cube within RADIUS m of the point
    /// scoop_toss starts from and the trunk slower than SPEED m/s.
    #[arg(long, value_names = ["RADIUS", "SPEED"], num_args = 2)]
    #[serde(default)]
    pub arrival: Option<Vec<f32>>,
    /// Option (approach): the arrival rule's limits at its first level
    /// (default the final ones); they tighten linearly over
    /// `--arrival-levels` levels.
    #[arg(long, value_names = ["RADIUS", "SPEED"], num_args = 2)]
    #[serde(default)]
    pub arrival_from: Option<Vec<f32>>,
    /// Option (approach): the arrival rule also needs the joints within
    /// FINAL rad (mean absolute) of the default pose, from START at the
    /// first level (default FINAL).
    #[arg(long, value_names = ["FINAL", "START"], num_args = 1..=2)]
    #[serde(default)]
    pub arrival_pose: Option<Vec<f32>>,
    /// Option (approach): levels from `--arrival-from` to `--arrival`.
    #[arg(long, default_value_t = 4)]
    #[serde(default)]
    pub arrival_levels: u32,
    /// Option (approach): weight of the arrival rule's penalty near the
    /// object (pose error plus trunk speed, see
    /// `tasks::approach::Arrival::shaping`; 0: none).
    #[arg(long, default_value_t = 0.0)]
    #[serde(default)]
    pub arrival_shaping: f32,
    /// Option (approach): the arrival rule's cube place, from the ready
    /// point (ahead, left; m; default the ready point itself).
    #[arg(long, value_names = ["AHEAD", "LEFT"], num_args = 2, allow_hyphen_values = true)]
    #[serde(default)]
    pub arrival_offset: Option<Vec<f32>>,
    /// Option (approach): success rate that tightens the arrival limits.
    #[arg(long, default_value_t = 0.7)]
    #[serde(default)]
    pub arrival_threshold: f32,
    /// Option: solver iterations (sim default 4).
    #[arg(long, default_value_t = crate::physics::model::SOLVER_ITERATIONS)]
    pub solver_iterations: usize,
    /// Option: warm start the actor from this f32 model file.
    #[arg(long)]
    pub warm_start: Option<PathBuf>,
    /// Meta: episode time limit, s (default 100, the evaluation's).
    #[arg(long)]
    #[serde(default)]
    pub meta_timeout: Option<f32>,
    /// Meta: pay the load bonus once per load (the paper's "No Extra Bonus"
    /// ablation) instead of 100 x objects loaded every step.
    #[arg(long)]
    #[serde(default)]
    pub single_load_bonus: bool,
    /// Meta: directory of the experts' int8 model files (default `models`).
    #[arg(long)]
    #[serde(default)]
    pub experts: Option<PathBuf>,
    /// Meta: the expert files the run started over (content hashes and
    /// training), recorded when it starts, so an export names the experts
    /// it was trained with even after the files in `models/` change.
    #[arg(skip)]
    #[serde(default)]
    pub experts_provenance: Option<String>,
    /// STI fine-tuning: the other expert's f32 model; its rollouts' robot
    /// states start every episode (paper, appendix D). Copied into the
    /// checkpoint directory so a resumed run rebuilds the same buffer.
    #[arg(long)]
    #[serde(default)]
    pub sti_from: Option<PathBuf>,
    /// STI buffer size (default 10 000, the paper's).
    #[arg(long)]
    #[serde(default)]
    pub sti_states: Option<usize>,
    /// Option (approach): reward subtracted per step with all four feet off
    /// the ground (before the dt scale; paper: 0).
    #[arg(long, default_value_t = 0.0)]
    #[serde(default)]
    pub airborne_penalty: f32,
    /// Option (approach): trunk height limit (m) and the reward subtracted
    /// per step per cm above it (paper: none).
    #[arg(long, value_names = ["HEIGHT", "PER_CM"], num_args = 2)]
    #[serde(default)]
    pub height_limit: Option<Vec<f32>>,
    /// Option (approach): reward subtracted per step times sin^2 of the
    /// trunk's tilt (before the dt scale; paper: 0).
    #[arg(long, default_value_t = 0.0)]
    #[serde(default)]
    pub tilt_penalty: f32,
    /// Option: domain randomisation with the standard ranges
    /// (`dynamics::Randomization::standard`: foot friction 0.4-1.25, trunk
    /// mass x0.8-1.2, payload 0-0.5 kg, motor strength and gains x0.9-1.1,
    /// latency 0-20 ms, sensor noise level 1, kicks of 0.5 m/s every 8 s;
    /// paper: none). The `--dr-*` options override single ranges.
    #[arg(long)]
    #[serde(default)]
    pub domain_randomization: bool,
    /// Domain randomisation: foot-ground friction range.
    #[arg(long, value_names = ["LO", "HI"], num_args = 2)]
    #[serde(default)]
    pub dr_friction: Option<Vec<f32>>,
    /// Domain randomisation: trunk mass factor range.
    #[arg(long, value_names = ["LO", "HI"], num_args = 2)]
    #[serde(default)]
    pub dr_mass: Option<Vec<f32>>,
    /// Domain randomisation: payload range, kg.
    #[arg(long, value_names = ["LO", "HI"], num_args = 2)]
    #[serde(default)]
    pub dr_payload: Option<Vec<f32>>,
    /// Domain randomisation: motor strength factor range.
    #[arg(long, value_names = ["LO", "HI"], num_args = 2)]
    #[serde(default)]
    pub dr_motor: Option<Vec<f32>>,
    /// Domain randomisation: PD gain factor range.
    #[arg(long, value_names = ["LO", "HI"], num_args = 2)]
    #[serde(default)]
    pub dr_gains: Option<Vec<f32>>,
    /// Domain randomisation: action latency range, ms (at most 20).
    #[arg(long, value_names = ["LO", "HI"], num_args = 2)]
    #[serde(default)]
    pub dr_latency_ms: Option<Vec<f32>>,
    /// Domain randomisation: sensor noise level (1: `dynamics::NOISE_SCALES`).
    #[arg(long)]
    #[serde(default)]
    pub dr_obs_noise: Option<f32>,
    /// Domain randomisation: kicks to the trunk, largest velocity change
    /// (m/s) and interval (s).
    #[arg(long, value_names = ["SPEED", "INTERVAL"], num_args = 2)]
    #[serde(default)]
    pub dr_push: Option<Vec<f32>>,
    /// Option (scoop_toss STI): the buffer holds whole worlds where the
    /// approach expert hands over under this arrival rule (cube within
    /// RADIUS m of the ready point, trunk slower than SPEED m/s, joints
    /// within POSE rad of the default pose), the target kept where approach
    /// left it (paper: robot states only, objects placed anew).
    #[arg(long, value_names = ["RADIUS", "SPEED", "POSE"], num_args = 3)]
    #[serde(default)]
    pub sti_arrival: Option<Vec<f32>>,
    /// Option (approach STI): the buffer holds the states where approach
    /// takes over in the main job (its start and each hand-back from the
    /// `--sti-from` scoop_toss), run with this approach model (f32), each
    /// with the place of the object approach then walks to (paper: robot
    /// states at random time points of scoop_toss's rollouts, objects
    /// placed anew). Copied into the checkpoint directory.
    #[arg(long, value_name = "APPROACH")]
    #[serde(default)]
    pub sti_takeover: Option<PathBuf>,
    /// Changes made to a run when it was resumed (`--set-entropy-coef`),
    /// in order: "iteration N: what".
    #[arg(skip)]
    #[serde(default)]
    pub changes: Vec<String>,
    /// scoop_toss: a reward ablation of the paper's Table 3.
    #[arg(long, value_enum, default_value_t = Ablation::None)]
    #[serde(default)]
    pub ablation: Ablation,
}

impl RunSettings {
    /// `--sti-arrival` as (radius, speed, pose).
    pub fn sti_arrival_rule(&self) -> Option<(f32, f32, f32)> {
        match self.sti_arrival.as_deref() {
            Some(&[r, s, p]) => Some((r, s, p)),
            _ => None,
        }
    }

    /// The approach options these settings define.
    pub fn approach_options(&self) -> ApproachOptions {
        ApproachOptions {
            terminate_on_fall: self.terminate_on_fall,
            down_limit: self.down_limit.unwrap_or(f32::INFINITY),
            fall_penalty: self.fall_penalty,
            success_bonus: self.success_bonus,
            reg_scale: self.reg_scale,
            dt_scale: self.dt_scale,
            curriculum: self.curriculum_start.map(|start| RadiusCurriculum {
                start,
                step: self.curriculum_step.unwrap_or(0.5),
                threshold: self.curriculum_threshold.unwrap_or(0.8),
                min_episodes: self.curriculum_episodes.unwrap_or(500),
            }),
            solver_iterations: self.solver_iterations,
            rear_fraction: self.rear_fraction,
            arrival: self.arrival.as_deref().map(|f| {
                let from = self.arrival_from.as_deref().unwrap_or(f);
                let pose = self.arrival_pose.as_deref().unwrap_or(&[f32::INFINITY]);
                let staged = self.arrival_from.is_some() || pose.len() > 1;
                Arrival {
                    radius: f[0],
                    speed: f[1],
                    start_radius: from[0],
                    start_speed: from[1],
                    pose: pose[0],
                    start_pose: *pose.last().expect("one value at least"),
                    levels: if staged { self.arrival_levels } else { 0 },
                    threshold: self.arrival_threshold,
                    min_episodes: self.curriculum_episodes.unwrap_or(500),
                    shaping: self.arrival_shaping,
                    offset: match self.arrival_offset.as_deref() {
                        Some(&[a, l]) => [a, l],
                        _ => [0.0; 2],
                    },
                }
            }),
            gait: crate::tasks::approach::GaitPenalty {
                airborne: self.airborne_penalty,
                max_height: self.height_limit.as_deref().and_then(|h| h.first().copied()),
                per_cm: self.height_limit.as_deref().and_then(|h| h.get(1).copied()).unwrap_or(0.0),
                tilt: self.tilt_penalty,
            },
            ..ApproachOptions::default()
        }
    }

    /// The scoop_toss options these settings define (the paper's
    /// curriculum, its step, threshold and pool overridable).
    pub fn scoop_toss_options(&self) -> ScoopTossOptions {
        let p = Curriculum::PAPER;
        ScoopTossOptions {
            terminate_on_fall: true,
            fall_penalty: self.fall_penalty,
            reg_scale: self.reg_scale,
            dt_scale: self.dt_scale,
            in_scoop_fraction: self.in_scoop_fraction,
            ground_scoop_fraction: self.ground_scoop_fraction,
            ablation: self.ablation,
            retain: self.retain.unwrap_or(ScoopTossOptions::default().retain),
            load_limit_terminal: self.load_limit_terminal,
            settled_start: self.settled_start,
            backplay: self.backplay_threshold.map(|threshold| crate::tasks::scoop_toss::Backplay {
                threshold,
                min_episodes: self.backplay_episodes.unwrap_or(256),
                step: self.backplay_step.unwrap_or(2),
            }),
            curriculum: Curriculum {
                time_limit_start: self.load_time_limit.unwrap_or(p.time_limit_start),
                radius_step: self.curriculum_step.unwrap_or(p.radius_step),
                threshold: self.curriculum_threshold.unwrap_or(p.threshold),
                min_episodes: self.curriculum_episodes.unwrap_or(p.min_episodes),
                ..p
            },
            solver_iterations: self.solver_iterations,
            ..ScoopTossOptions::default()
        }
    }

    /// The PPO config.
    pub fn ppo(&self, update_threads: usize) -> PpoConfig {
        PpoConfig {
            seed: self.seed,
            num_steps_per_env: self.steps_per_env,
            learning_rate: self.learning_rate,
            num_learning_epochs: self.epochs,
            num_mini_batches: self.mini_batches,
            entropy_coef: self.entropy_coef,
            init_noise_std: self.init_noise_std,
            num_threads: update_threads,
            desired_kl: self.desired_kl.unwrap_or(PpoConfig::default().desired_kl),
            separate_grad_clip: self.separate_grad_clip,
            lr_min: self.lr_min.unwrap_or(PpoConfig::default().lr_min),
            critic_learning_rate: self.critic_lr,
            ..PpoConfig::default()
        }
    }

    /// The domain randomisation these settings ask for (`None`: none, the
    /// paper's), `--domain-randomization` as the base that the single
    /// ranges override.
    pub fn randomization(&self) -> crate::Result<Option<crate::physics::dynamics::Randomization>> {
        use crate::physics::dynamics::{Push, Randomization};
        let mut r = if self.domain_randomization { Randomization::standard() } else { Randomization::default() };
        // Factors must stay positive; the payload and the latency may be 0.
        let range = |name: &str, v: &Option<Vec<f32>>, zero_ok: bool| -> crate::Result<Option<(f32, f32)>> {
            match v.as_deref() {
                None => Ok(None),
                Some([lo, hi])
                    if lo.is_finite() && hi.is_finite() && lo <= hi && (*lo > 0.0 || zero_ok && *lo == 0.0) =>
                {
                    Ok(Some((*lo, *hi)))
                }
                Some(x) => Err(crate::Error::Options(format!(
                    "--dr-{name}: want LO HI with {} LO <= HI, got {x:?}",
                    if zero_ok { "0 <=" } else { "0 <" }
                ))),
            }
        };
        let set = |slot: &mut Option<(f32, f32)>, v: Option<(f32, f32)>| {
            if v.is_some() {
                *slot = v;
            }
        };
        set(&mut r.friction, range("friction", &self.dr_friction, false)?);
        set(&mut r.mass_scale, range("mass", &self.dr_mass, false)?);
        set(&mut r.payload_kg, range("payload", &self.dr_payload, true)?);
        set(&mut r.motor_strength, range("motor", &self.dr_motor, false)?);
        set(&mut r.gain_scale, range("gains", &self.dr_gains, false)?);
        let latency = range("latency-ms", &self.dr_latency_ms, true)?;
        if latency.is_some_and(|(_, hi)| hi > 20.0) {
            return Err(crate::Error::options("--dr-latency-ms: at most 20 ms (one policy period)"));
        }
        set(&mut r.latency_ms, latency);
        if let Some(n) = self.dr_obs_noise {
            if !(n.is_finite() && n >= 0.0) {
                return Err(crate::Error::Options(format!("--dr-obs-noise: want a level >= 0, got {n}")));
            }
            r.obs_noise = n;
        }
        if let Some(p) = self.dr_push.as_deref() {
            r.push = match p {
                [speed, interval] if *speed > 0.0 && *interval > 0.0 => {
                    Some(Push { max_speed: *speed, interval_s: *interval })
                }
                _ => {
                    return Err(crate::Error::Options(format!(
                        "--dr-push: want SPEED INTERVAL, both positive, got {p:?}"
                    )));
                }
            };
        }
        // No option asked for a range: no randomisation.
        Ok((self.domain_randomization || r != Randomization::default()).then_some(r))
    }

    /// The meta options these settings define.
    pub fn meta_options(&self) -> MetaOptions {
        MetaOptions {
            timeout: self.meta_timeout.unwrap_or(MetaOptions::default().timeout),
            reg_scale: self.reg_scale,
            dt_scale: self.dt_scale,
            fall_penalty: self.fall_penalty,
            single_load_bonus: self.single_load_bonus,
            solver_iterations: self.solver_iterations,
            ..MetaOptions::default()
        }
    }
}

/// Where a run keeps its files.
#[derive(Clone, Debug)]
pub struct RunPaths {
    /// Checkpoint directory.
    pub dir: PathBuf,
    /// Directory of the exported models and the card.
    pub models: PathBuf,
}

impl RunPaths {
    /// The checkpoint file.
    pub fn checkpoint(&self) -> PathBuf {
        self.dir.join("checkpoint.bin")
    }
    /// The settings file.
    pub fn settings(&self) -> PathBuf {
        self.dir.join("run.json")
    }
    /// The CSV log.
    pub fn csv(&self) -> PathBuf {
        self.dir.join("progress.csv")
    }
}

/// Loads `run.json`.
pub fn load_settings(paths: &RunPaths) -> crate::Result<RunSettings> {
    let p = paths.settings();
    let s = std::fs::read_to_string(&p).map_err(crate::Error::io(&p))?;
    serde_json::from_str(&s).map_err(crate::Error::json(&p))
}
