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

use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use scoop_ppo::{IterationStats, PpoConfig, Trainer};
use scoop_toss::model::quantize::quantize_model;
use scoop_toss::model::{Model, ModelMeta, Role};
use serde::{Deserialize, Serialize};

use crate::tasks::Task;
use crate::tasks::approach::{Approach, ApproachOptions, Arrival, RadiusCurriculum};
use crate::tasks::counts::EpisodeCounts;
use crate::tasks::meta::{Meta, MetaOptions};
use crate::tasks::scoop_toss::{Ablation, Curriculum, ScoopToss, ScoopTossOptions};
use crate::training::rl::TaskEnv;

/// A task that `scoop-sim train` trains into one policy's model files (an
/// expert, or the meta-policy over the two trained experts).
pub trait PolicyTask: Task + Sized {
    /// The exported network's role.
    const ROLE: Role;
    /// Name used for file names and the card (`approach`).
    const NAME: &'static str;
    /// The task the run settings define.
    fn from_settings(settings: &RunSettings) -> Self;
    /// The expert whose rollouts feed this task's STI buffer, and the scene
    /// they run in (`None`: no STI for this task).
    fn sti_source() -> Option<(Role, crate::physics::config::SceneConfig)> {
        None
    }
    /// The training environment (the meta-policy's loads the experts; STI
    /// fine-tuning collects its buffer first).
    fn make_env(settings: &RunSettings) -> Result<TaskEnv<Self>, String> {
        let env = TaskEnv::new(Self::from_settings(settings), settings.num_envs, settings.seed);
        let Some(path) = &settings.sti_from else { return Ok(env) };
        let (role, scene) = Self::sti_source().ok_or_else(|| format!("{}: no STI for this task", Self::NAME))?;
        let model = Model::load(path).map_err(|e| format!("STI source {}: {e}", path.display()))?;
        let n = settings.sti_states.unwrap_or(crate::starts::sti::STI_STATES);
        let buffer = match (settings.sti_arrival_rule(), &settings.sti_takeover) {
            (Some(_), Some(_)) => return Err("--sti-arrival and --sti-takeover: one at a time".into()),
            (Some(rule), None) if role == Role::Approach => {
                crate::starts::sti::collect_arrivals(&model, rule, n, settings.seed)?
            }
            (Some(_), None) => return Err(format!("{}: --sti-arrival needs approach as the STI source", Self::NAME)),
            (None, Some(a)) if role == Role::ScoopToss => {
                let approach = Model::load(a).map_err(|e| format!("--sti-takeover {}: {e}", a.display()))?;
                crate::starts::sti::collect_takeovers(&approach, &model, n, settings.seed, settings.solver_iterations)?
            }
            (None, Some(_)) => {
                return Err(format!("{}: --sti-takeover needs scoop_toss as the STI source", Self::NAME));
            }
            (None, None) => crate::starts::sti::collect(&model, role, scene, n, 128, 0.05, settings.seed)?,
        };
        Ok(env.with_sti(buffer))
    }
    /// The card's "What" paragraph.
    fn card_what(&self) -> String;
    /// Applies curriculum settings changed on resume (pool size, level);
    /// `Err` if this task has no such curriculum.
    fn change_curriculum(&mut self, _min_episodes: Option<u64>, _level: Option<u32>) -> Result<(), String> {
        Err(format!("{}: no curriculum to change", Self::NAME))
    }
    /// Applies a fall penalty changed on resume.
    fn set_fall_penalty(&mut self, penalty: f32);
    /// Fills in what [`PolicyTask::make_env`] records for the provenance
    /// (the meta-policy's expert files) when the task is rebuilt from a
    /// checkpoint without its environment.
    fn restore_provenance(&mut self, _settings: &RunSettings) -> Result<(), String> {
        Ok(())
    }
    /// What [`PolicyTask::restore_provenance`] needs, recorded in run.json
    /// when a run starts.
    fn recorded_provenance(&self) -> Option<String> {
        None
    }
    /// Applies a rear-target fraction changed on resume; `Err` if the task
    /// has no such option.
    fn set_rear_fraction(&mut self, _fraction: f32) -> Result<(), String> {
        Err(format!("{}: no rear-target option (approach only)", Self::NAME))
    }
    /// The card's task and options part.
    fn card_task(&self, settings: &RunSettings) -> String;
    /// Demonstration pairs (network inputs, actions) for the auxiliary
    /// imitation loss; `Err` if the task has none.
    fn demonstration() -> Result<(Vec<f32>, Vec<f32>), String> {
        Err(format!("{}: no demonstration to imitate", Self::NAME))
    }
}

/// Puts the run's imitation loss (if any) on a new or resumed trainer.
fn apply_imitation<T: PolicyTask>(t: &mut Trainer<TaskEnv<T>>, settings: &RunSettings) -> Result<(), String> {
    let Some(coef) = settings.imitation_coef else { return Ok(()) };
    let decay = settings.imitation_decay.unwrap_or(0.998);
    if !(coef.is_finite() && coef >= 0.0 && (0.0..=1.0).contains(&decay)) {
        return Err(format!(
            "--imitation-coef {coef} / --imitation-decay {decay}: a weight >= 0 and a factor in [0, 1]"
        ));
    }
    let (obs, actions) = T::demonstration()?;
    t.set_imitation(scoop_ppo::Imitation { obs, actions, coef, decay }).map_err(|e| e.to_string())
}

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

    /// The environment of task `T`.
    pub fn env<T: PolicyTask>(&self) -> Result<TaskEnv<T>, String> {
        let mut env = T::make_env(self)?;
        env.set_desync_starts(self.desync_starts);
        match self.randomization()? {
            Some(r) => Ok(env.with_randomization(r)),
            None => Ok(env),
        }
    }

    /// The domain randomisation these settings ask for (`None`: none, the
    /// paper's), `--domain-randomization` as the base that the single
    /// ranges override.
    pub fn randomization(&self) -> Result<Option<crate::physics::dynamics::Randomization>, String> {
        use crate::physics::dynamics::{Push, Randomization};
        let mut r = if self.domain_randomization { Randomization::standard() } else { Randomization::default() };
        // Factors must stay positive; the payload and the latency may be 0.
        let range = |name: &str, v: &Option<Vec<f32>>, zero_ok: bool| -> Result<Option<(f32, f32)>, String> {
            match v.as_deref() {
                None => Ok(None),
                Some([lo, hi])
                    if lo.is_finite() && hi.is_finite() && lo <= hi && (*lo > 0.0 || zero_ok && *lo == 0.0) =>
                {
                    Ok(Some((*lo, *hi)))
                }
                Some(x) => Err(format!(
                    "--dr-{name}: want LO HI with {} LO <= HI, got {x:?}",
                    if zero_ok { "0 <=" } else { "0 <" }
                )),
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
            return Err("--dr-latency-ms: at most 20 ms (one policy period)".into());
        }
        set(&mut r.latency_ms, latency);
        if let Some(n) = self.dr_obs_noise {
            if !(n.is_finite() && n >= 0.0) {
                return Err(format!("--dr-obs-noise: want a level >= 0, got {n}"));
            }
            r.obs_noise = n;
        }
        if let Some(p) = self.dr_push.as_deref() {
            r.push = match p {
                [speed, interval] if *speed > 0.0 && *interval > 0.0 => {
                    Some(Push { max_speed: *speed, interval_s: *interval })
                }
                _ => return Err(format!("--dr-push: want SPEED INTERVAL, both positive, got {p:?}")),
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

/// CSV columns.
pub const CSV_HEADER: &str = "iteration,env_steps,wall_s,steps_per_s,collect_s,update_s,mean_reward,mean_episode_return,mean_episode_length,episodes,success_rate,fall_rate,timeout_rate,mean_success_time_s,target_radius,value_loss,surrogate_loss,entropy,kl,learning_rate,action_std,grad_norm,scoop_rate,load_rate,loaded_per_episode,scoop_toss_share,curriculum_level,load_time_limit_s,demo_first_state,ground_episodes,load_rate_ground,fall_rate_ground,load_rate_in_scoop,load_rate_demo,load_rate_sti,load_rate_by_demo_state";

fn opt(v: Option<f32>) -> String {
    v.map_or(String::new(), |x| format!("{x}"))
}

fn csv_row(s: &IterationStats, steps: u64, wall: f64, c: &EpisodeCounts, p: &crate::tasks::ProgressFields) -> String {
    let timeouts = (c.episodes > 0).then(|| c.time_outs as f32 / c.episodes as f32);
    let b = &c.by_start;
    // Per demonstration state: "loads/episodes", ';'-separated (one CSV cell).
    let by_demo = b.demo.iter().map(|t| format!("{}/{}", t.loads, t.episodes)).collect::<Vec<_>>().join(";");
    let by_demo = if b.demo.iter().all(|t| t.episodes == 0) { String::new() } else { by_demo };
    format!(
        "{},{steps},{wall:.1},{:.0},{:.3},{:.3},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
        s.iteration,
        s.steps_per_s,
        s.collect_s,
        s.update_s,
        s.mean_reward,
        opt(s.mean_episode_return),
        opt(s.mean_episode_length),
        c.episodes,
        opt(c.success_rate()),
        opt(c.fall_rate()),
        opt(timeouts),
        opt(c.mean_success_time()),
        p.radius,
        s.value_loss,
        s.surrogate_loss,
        s.entropy,
        s.kl,
        s.learning_rate,
        s.action_std,
        s.grad_norm,
        opt(c.scoop_rate()),
        opt(c.load_rate()),
        opt(c.loaded_per_episode()),
        opt(c.scoop_toss_share()),
        p.level,
        p.load_time_limit,
        p.demo_first_state.map_or(String::new(), |k| k.to_string()),
        b.ground.episodes,
        opt(b.ground.load_rate()),
        opt(b.ground.fall_rate()),
        opt(b.in_scoop.load_rate()),
        opt(b.demo_all().load_rate()),
        opt(b.sti.load_rate()),
        by_demo
    )
}

/// The CSV's rows as (header -> column index, rows of fields).
pub fn read_csv(path: &Path) -> Vec<Vec<String>> {
    std::fs::read_to_string(path)
        .map(|s| {
            s.lines().skip(1).filter(|l| !l.is_empty()).map(|l| l.split(',').map(str::to_owned).collect()).collect()
        })
        .unwrap_or_default()
}

fn col(name: &str) -> usize {
    CSV_HEADER.split(',').position(|c| c == name).expect("known column")
}

/// Keeps the CSV rows up to `iteration` (a resumed run rewrites the rows
/// after its checkpoint) and returns the last kept row's wall time.
fn truncate_csv(path: &Path, iteration: u64) -> std::io::Result<f64> {
    let rows = read_csv(path);
    let keep: Vec<&Vec<String>> = rows.iter().filter(|r| r[0].parse::<u64>().is_ok_and(|i| i <= iteration)).collect();
    let mut out = String::from(CSV_HEADER);
    out.push('\n');
    for r in &keep {
        out.push_str(&r.join(","));
        out.push('\n');
    }
    std::fs::write(path, out)?;
    Ok(keep.last().and_then(|r| r[col("wall_s")].parse().ok()).unwrap_or(0.0))
}

/// Summary of a run for provenance and the card.
#[derive(Clone, Debug)]
pub struct RunSummary {
    /// Iterations done.
    pub iterations: u64,
    /// Environment steps.
    pub env_steps: u64,
    /// Training wall time, s (over all sessions).
    pub wall_s: f64,
    /// Success rate of the last iterations' training episodes.
    pub recent_success: Option<f32>,
    /// Mean training steps/s over the last iterations.
    pub recent_steps_per_s: Option<f32>,
}

/// Summary from the CSV (last 20 rows for the recent numbers).
pub fn summarize(csv: &Path) -> RunSummary {
    summarize_upto(csv, u64::MAX)
}

/// Summary from the CSV rows up to `iteration` (a checkpoint's).
pub fn summarize_upto(csv: &Path, iteration: u64) -> RunSummary {
    let mut rows = read_csv(csv);
    rows.retain(|r| r[0].parse::<u64>().is_ok_and(|i| i <= iteration));
    let last = rows.last();
    let get = |r: &Vec<String>, c: &str| r.get(col(c)).and_then(|v| v.parse::<f64>().ok());
    let tail = &rows[rows.len().saturating_sub(20)..];
    let mean = |c: &str| {
        let v: Vec<f64> = tail.iter().filter_map(|r| get(r, c)).collect();
        (!v.is_empty()).then(|| (v.iter().sum::<f64>() / v.len() as f64) as f32)
    };
    RunSummary {
        iterations: last.and_then(|r| get(r, "iteration")).unwrap_or(0.0) as u64,
        env_steps: last.and_then(|r| get(r, "env_steps")).unwrap_or(0.0) as u64,
        wall_s: last.and_then(|r| get(r, "wall_s")).unwrap_or(0.0),
        recent_success: mean("success_rate"),
        recent_steps_per_s: mean("steps_per_s"),
    }
}

/// Writes `<name>`'s learning-curve SVGs from the CSV into `models`.
pub fn write_plots(name: &str, csv: &Path, models: &Path) -> std::io::Result<()> {
    let rows = read_csv(csv);
    let series = |c: &str| -> Vec<(f64, f64)> {
        rows.iter()
            .filter_map(|r| Some((r[col("env_steps")].parse::<f64>().ok()? / 1e6, r.get(col(c))?.parse::<f64>().ok()?)))
            .collect()
    };
    let title = format!("{name}: training episodes");
    let svg = crate::plot::line_chart(
        &title,
        "environment steps (millions)",
        "fraction of episodes",
        &[
            ("success", series("success_rate")),
            ("fall", series("fall_rate")),
            ("time-out", series("timeout_rate")),
            ("scoop", series("scoop_rate")),
            ("load", series("load_rate")),
        ],
    );
    std::fs::write(models.join(format!("{name}_learning_curve.svg")), svg)?;
    // Where the episodes started: load rate by start kind and how far back
    // the demonstration's starts reach (20-iteration moving means).
    let smooth = |v: Vec<(f64, f64)>| -> Vec<(f64, f64)> {
        (0..v.len())
            .map(|i| {
                let w = &v[i.saturating_sub(19)..=i];
                (v[i].0, w.iter().map(|p| p.1).sum::<f64>() / w.len() as f64)
            })
            .collect()
    };
    let reach: Vec<(f64, f64)> = series("demo_first_state")
        .into_iter()
        .map(|(x, k)| (x, 1.0 - k / crate::starts::scripted::DEMO_STATES as f64))
        .collect();
    let ground = series("load_rate_ground");
    if !reach.is_empty() || !ground.is_empty() {
        let svg = crate::plot::line_chart(
            &format!("{name}: load rate by start (20-iteration means)"),
            "environment steps (millions)",
            "fraction",
            &[
                ("cube on the ground", smooth(ground)),
                ("demonstration states", smooth(series("load_rate_demo"))),
                ("cube in the scoop", smooth(series("load_rate_in_scoop"))),
                ("demonstration reached back (1 = all)", reach),
            ],
        );
        std::fs::write(models.join(format!("{name}_starts.svg")), svg)?;
    }
    let title = format!("{name}: mean reward per step");
    let svg = crate::plot::line_chart(
        &title,
        "environment steps (millions)",
        "reward",
        &[("mean reward", series("mean_reward"))],
    );
    std::fs::write(models.join(format!("{name}_reward.svg")), svg)
}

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
) -> Result<(PathBuf, PathBuf), String> {
    let mut meta = ModelMeta::contract(role, provenance);
    meta.obs = scales.clone();
    let model = Model { meta, weights: scoop_toss::model::Weights::F32(actor.clone()) };
    // Before anything is written: a checkpoint of another task (a wrong
    // --dir) must not overwrite this role's good files.
    model.check_compatible(role).map_err(|e| format!("the checkpoint's actor does not fit {}: {e}", role.name()))?;
    let name = role.name();
    let f = models.join(format!("{name}.f32.safetensors"));
    let q = models.join(format!("{name}.int8.safetensors"));
    model.save(&f).map_err(|e| e.to_string())?;
    let calibration = scoop_toss::model::quantize::synthetic_observations(2000, 0);
    quantize_model(&model, &calibration).and_then(|m| m.save(&q)).map_err(|e| e.to_string())?;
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

impl PolicyTask for Approach {
    fn set_fall_penalty(&mut self, penalty: f32) {
        self.options.fall_penalty = penalty;
    }

    fn set_rear_fraction(&mut self, fraction: f32) -> Result<(), String> {
        self.options.rear_fraction = fraction;
        Ok(())
    }

    const ROLE: Role = Role::Approach;
    const NAME: &'static str = "approach";

    fn sti_source() -> Option<(Role, crate::physics::config::SceneConfig)> {
        let st = ScoopToss::new(ScoopTossOptions::default());
        Some((Role::ScoopToss, st.scene_with(st.options.curriculum.radius_max, st.options.timeout, 0.0)))
    }

    fn from_settings(settings: &RunSettings) -> Self {
        Approach::new(settings.approach_options())
    }

    fn card_what(&self) -> String {
        "`pi_approach` of the paper (section 3.2): walks the scoop to the
target object. MLP 49 -> 256 -> 128 -> 64 -> 12, ELU; input = the contract
observation scaled by `ObservationScales::default()` (stored in the file);
output = 12 joint actions (target = default pose + 0.25 * action). The
int8 file is the same network quantized per output channel."
            .into()
    }

    fn card_task(&self, settings: &RunSettings) -> String {
        let o = self.options;
        format!(
            r#"Task: targets uniformly (by area) within {radius} m of the base; reward
`3.5 min(<v, d_obj>, 0.3) + exp(-|yaw_obj - yaw|) + r_reg`, r_reg weights
-1e-2 (joint acc), -3e-3 (action rate), -1e-5 (torque); success when the
scoop centre is within 10 cm of the object; 20 s limit (bootstrapped).

Options in force (the paper's value in brackets). They were chosen from
the reward probe below and not A/B-tested (one run fits the budget); the
effect column says what each is for.

| option | value | why / effect |
|---|---|---|
| terminate on fall | {tof} [no] | a fallen robot does not get up; ends hopeless episodes instead of spending up to 20 s of samples on them |
| fall penalty | {fp} [0] | with termination and a negative r_reg, ending the episode by falling would otherwise be a way out of the penalties |
| success bonus | {sb} [0] | measured in the first run (no bonus, 500 iterations): the reward per step rose from -0.012 to 0.028 while the success rate at 1 m fell from 0.64 to 0.06 and time-outs rose to 0.83: the success termination forfeits the positive per-step rewards, consistent with the agent staying near the object rather than finishing. The bonus exceeds the value of staying (about 0.04 per step / (1 - 0.99)) |
| r_reg scale | {rs} [1] | measured (`examples/approach_reward_probe.rs`, per step, before any scaling): the paper's joint-acceleration term on 0.02 s finite differences is -7.6 standing still, -377 under N(0, 0.3) actions, -9194 under N(0, 1) (the rsl_rl initial std), against at most +2.05 from the two task terms; unscaled, the only thing worth learning would be to stay still. Scaled, a walking gait costs a fraction of what it earns |
| reward x 0.02 s | {dts} [not stated] | legged_gym's convention (reward scales times dt); keeps values O(1) so the critic's gradient does not dominate the global gradient-norm clip shared with the actor |
| target-radius curriculum | {cur} [none] | short walks first: early successes to learn from; the evaluation always uses the full 5 m |
| solver iterations | {si} [n/a; sim default 4] | 4 is the sim's default (`model::SOLVER_ITERATIONS`, measured with `scoop-sim sweep`) |
| warm start | {ws} [none] | |
| rear-target fraction | {rear} [0, uniform] | extra targets within 30 deg of straight back: the evaluation's falls were all turn-arounds to targets behind |

"#,
            radius = o.radius,
            tof = o.terminate_on_fall,
            fp = o.fall_penalty,
            sb = o.success_bonus,
            rs = o.reg_scale,
            dts = o.dt_scale,
            cur = o.curriculum.map_or("off".into(), |c| format!(
                "from {} m, +{} m when the success rate over >= {} episodes is >= {}",
                c.start, c.step, c.min_episodes, c.threshold
            )),
            si = o.solver_iterations,
            ws = settings.warm_start.as_ref().map_or("none".into(), |p| p.display().to_string()),
            rear = o.rear_fraction,
        )
    }
}

/// The int8 expert files the meta-policy trains over (`--experts`, default
/// `models`).
/// The experts' int8 files and, where the directory has one, its walk
/// network (run beside approach as the controller runs it).
fn meta_experts(settings: &RunSettings) -> Result<(Model, Model, Option<Model>), String> {
    let dir = settings.experts.clone().unwrap_or_else(|| PathBuf::from("models"));
    let int8 = scoop_toss::policy::Precision::Int8;
    let load = |role: Role| {
        let p = dir.join(int8.file_name(role));
        Model::load(&p).map_err(|e| format!("{}: {e} (train and export the experts first)", p.display()))
    };
    let walk = int8.load_walk(&dir).map_err(|e| format!("{}: {e}", dir.join(int8.walk_file_name()).display()))?;
    Ok((load(Role::Approach)?, load(Role::ScoopToss)?, walk))
}

/// Names the experts by content hash and training, for the provenance.
fn experts_provenance(approach: &Model, scoop_toss: &Model) -> String {
    let hash = |m: &Model| m.content_hash().unwrap_or_default();
    format!(
        "approach {} ({}), scoop_toss {} ({})",
        hash(approach),
        trained_for(&approach.meta.provenance),
        hash(scoop_toss),
        trained_for(&scoop_toss.meta.provenance)
    )
}

impl PolicyTask for Meta {
    fn set_fall_penalty(&mut self, penalty: f32) {
        self.options.fall_penalty = penalty;
    }

    const ROLE: Role = Role::Meta;
    const NAME: &'static str = "meta";

    fn from_settings(settings: &RunSettings) -> Self {
        Meta::new(settings.meta_options())
    }

    fn make_env(settings: &RunSettings) -> Result<TaskEnv<Self>, String> {
        let (a, s, walk) = meta_experts(settings)?;
        let mut task = Self::from_settings(settings);
        task.experts = experts_provenance(&a, &s);
        if let Some(w) = &walk {
            task.experts += &format!(", walk network {}", w.content_hash().unwrap_or_default());
        }
        TaskEnv::with_experts(task, settings.num_envs, settings.seed, &a, &s)?.with_walk(walk.as_ref())
    }

    fn restore_provenance(&mut self, settings: &RunSettings) -> Result<(), String> {
        self.experts = settings
            .experts_provenance
            .clone()
            .unwrap_or_else(|| "not recorded (the run started before run.json kept them)".into());
        Ok(())
    }

    fn recorded_provenance(&self) -> Option<String> {
        Some(self.experts.clone())
    }

    fn card_what(&self) -> String {
        "`pi_meta` of the paper (section 3.3): every 20 ms picks the expert
(output 0 approach, 1 scoop_toss; the larger wins) that acts on the
contract's observation of the nearest uncollected object. MLP 49 -> 256 ->
128 -> 64 -> 2, ELU. Trained over the shipped int8 experts, which run
through the runtime's kernels inside the training environment. The learner
samples the two outputs from a Gaussian around the network's output and the
larger sample picks the expert: with two experts, the expert whose mean is
larger is exactly the more probable one, so the deployed argmax is the
paper's \"expert with the highest probability\"."
            .into()
    }

    fn card_task(&self, _settings: &RunSettings) -> String {
        let o = self.options;
        format!(
            r#"Task: {n} cubes within {r} m of the base, the target is the nearest uncollected
one; reward `r_toss + 100 N_loaded + r_reg` (scoop_toss weights), the load bonus
{bonus}; episode limit {t} s (bootstrapped), ends when all are collected or at
a fall.

| option | value |
|---|---|
| r_reg scale | {rs} [1] |
| reward x 0.02 s | {dts} [not stated] |
| fall penalty | {fp} [0] |
"#,
            n = o.objects,
            r = o.radius,
            bonus = if o.single_load_bonus {
                "paid once per load (\"No Extra Bonus\" ablation)"
            } else {
                "paid every step"
            },
            t = o.timeout,
            rs = o.reg_scale,
            dts = o.dt_scale,
            fp = o.fall_penalty,
        )
    }
}

impl PolicyTask for ScoopToss {
    fn set_fall_penalty(&mut self, penalty: f32) {
        self.options.fall_penalty = penalty;
    }

    const ROLE: Role = Role::ScoopToss;
    const NAME: &'static str = "scoop_toss";

    fn sti_source() -> Option<(Role, crate::physics::config::SceneConfig)> {
        Some((Role::Approach, Approach::new(ApproachOptions::default()).scene_with_radius(5.0)))
    }

    fn change_curriculum(&mut self, min_episodes: Option<u64>, level: Option<u32>) -> Result<(), String> {
        if let Some(e) = min_episodes {
            self.options.curriculum.min_episodes = e;
        }
        if let Some(l) = level {
            if l > self.options.curriculum.max_level() {
                return Err(format!("level {l} above the last, {}", self.options.curriculum.max_level()));
            }
            self.level = l;
        }
        self.pooled = (0, 0);
        Ok(())
    }

    fn from_settings(settings: &RunSettings) -> Self {
        ScoopToss::new(settings.scoop_toss_options())
    }

    /// The scripted demonstration, recorded with DART noise 0.3 (256
    /// rollouts, the same on every start of the run).
    fn demonstration() -> Result<(Vec<f32>, Vec<f32>), String> {
        let d = crate::starts::imitation::record(0.3, 256, 100, 11);
        Ok((d.obs, d.actions))
    }

    fn card_what(&self) -> String {
        "`pi_scoop_toss` of the paper (section 3.2): scoops the target cube
with the passive scoop on the front-right calf and tosses it into the tray on
the back. Same network shape, input and output as `approach` (the contract's
49-float observation, 12 joint actions); int8 quantized per output channel."
            .into()
    }

    fn card_task(&self, settings: &RunSettings) -> String {
        let o = self.options;
        let c = o.curriculum;
        format!(
            r#"Task: one 4 cm cube sampled in a disc around the point 5 cm in front of
the scoop tip; reward `30 h_obj exp(-4 d_obj) + 100 [loaded] + r_reg`, r_reg
weights -1e-3 (joint acc), -1e-4 (action rate), -3e-5 (torque); success when
the cube has stayed in the tray for {retain} s; the episode also ends at a
fall, when the cube is not loaded within the load time limit, or at {timeout} s.
Curriculum (the paper's): the disc radius grows by {rstep} m and the load time
limit by {tstep} s (from {tstart} s [1]) whenever the fraction of >= {mine}
episodes with a load exceeds {thr}, up to {rmax} m; only episodes that start
as the paper's do (the cube on the ground) count; reached: level {level},
radius {radius:.2} m, load time limit {tl:.1} s.

Options in force (the paper's value in brackets):

| option | value | why |
|---|---|---|
| fall penalty | {fp} [0] | with termination and a negative r_reg, falling would otherwise be a way out of the penalties |
| r_reg scale | {rs} [1] | the paper's joint-acceleration term on 0.02 s finite differences dwarfs the task terms under exploration noise (see the approach card) |
| reward x 0.02 s | {dts} [not stated] | legged_gym's convention; keeps values O(1) for the shared gradient-norm clip |
| episodes starting in the scoop | {isf} [0] | the toss earns reward from the first iteration instead of only after a scoop was found |
| episodes starting along the scripted demonstration | {gsf} [0] | states of `scripted::demo_targets` (ground scoop of a cube 5 cm ahead, then the toss): the scoop and the toss are seen before the policy finds them |
| backplay over the demonstration's states | {bp} [none] | a reverse curriculum: the demonstration starts first come from its end (the fling), then move back towards the cube on the ground as the newest states load; now from state {first} of {nstates} |
| load retained for success | {retain} s [5] | fewer samples spent standing with the cube in the tray |
| ground starts from the settled robot | {ss} [not said] | the demonstration starts there; dropped from 0.33 m with the cube placed from the default pose's kinematics, the behaviour clone loaded 0 of 50 ground cubes (it loads from the demonstration's own first state) |
| load time limit ends as a failure | {llt} [not said] | bootstrapped as a time-out, holding the cube in the scoop until the limit was worth as much as tossing it (backplay states 21-22 fell from ~60% to 0% loads, measured) |
| auxiliary imitation loss on the demonstration | {im} [none] | DAPG-style: keeps the actor near the demonstrated scoop and toss while PPO corrects it |
| first episodes desynchronised | {dss} [no] | worlds started together stayed in phase: each rollout held one phase of the task |
| adaptive learning rate floor | {lrm} [1e-5] | with a low KL target the rate sat on the floor and the KL stayed 3-5x above the target |
| actor / critic gradient clip | {sgc} [together] | separate: a value loss in the thousands no longer scales the actor's step |
| critic learning rate | {clr} [the actor's adaptive rate] | a fixed rate keeps the critic learning while the KL target holds the actor's rate at its floor |
| critic-only updates at the start | {cw} iterations [0] | a warm-started actor meets a random critic: its first updates undid the warm start (KL 631 on the first actor update, measured) |
| solver iterations | {si} [n/a] | the sim's default |
| warm start | {ws} [none] | |
| reward ablation | {abl:?} [none] | Table 3 |
"#,
            retain = o.retain,
            timeout = o.timeout,
            rstep = c.radius_step,
            tstep = c.time_limit_step,
            tstart = c.time_limit_start,
            mine = c.min_episodes,
            thr = c.threshold,
            rmax = c.radius_max,
            level = self.level,
            radius = self.radius(),
            tl = self.load_time_limit(),
            fp = o.fall_penalty,
            rs = o.reg_scale,
            dts = o.dt_scale,
            isf = o.in_scoop_fraction,
            gsf = o.ground_scoop_fraction,
            bp = o.backplay.map_or("off".into(), |b| format!(
                "grow by {} states when their load rate > {} over >= {} episodes",
                b.step, b.threshold, b.min_episodes
            )),
            first = self.demo_first,
            nstates = crate::starts::scripted::DEMO_STATES,
            cw = settings.critic_warmup.unwrap_or(0),
            dss = if settings.desync_starts { "yes" } else { "no" },
            lrm = settings.lr_min.unwrap_or(PpoConfig::default().lr_min),
            sgc = if settings.separate_grad_clip { "separate" } else { "together" },
            clr = settings.critic_lr.map_or("the actor's".into(), |v| v.to_string()),
            im = settings.imitation_coef.map_or("off".into(), |c| format!(
                "weight {c} x {}^iteration",
                settings.imitation_decay.unwrap_or(0.998)
            )),
            llt = o.load_limit_terminal,
            ss = o.settled_start,
            abl = o.ablation,
            si = o.solver_iterations,
            ws = settings.warm_start.as_ref().map_or("none".into(), |p| p.display().to_string()),
        )
    }
}

/// Loads `run.json`.
pub fn load_settings(paths: &RunPaths) -> Result<RunSettings, String> {
    let p = paths.settings();
    let s = std::fs::read_to_string(&p).map_err(|e| format!("{}: {e}", p.display()))?;
    serde_json::from_str(&s).map_err(|e| format!("{}: {e}", p.display()))
}

/// Saves a checkpoint at an iteration boundary (restarting every world
/// first, see the module docs), then exports, plots and updates the card.
fn checkpoint<T: PolicyTask>(
    trainer: &mut Trainer<TaskEnv<T>>,
    settings: &RunSettings,
    paths: &RunPaths,
) -> Result<(), String> {
    trainer.restart_episodes();
    trainer.save(paths.checkpoint()).map_err(|e| e.to_string())?;
    let summary = summarize(&paths.csv());
    std::fs::create_dir_all(&paths.models).map_err(|e| e.to_string())?;
    let prov = provenance(settings, trainer.env().task(), &summary);
    export_models(T::ROLE, &trainer.actor_dense(), trainer.env().scales(), &prov, &paths.models)?;
    write_plots(T::NAME, &paths.csv(), &paths.models).map_err(|e| e.to_string())?;
    write_card(&paths.models, settings, trainer.env().task(), &summary).map_err(|e| e.to_string())
}

/// Builds a trainer: fresh (saving `run.json`) or resumed from the
/// directory's checkpoint with its `run.json`.
pub fn open_trainer<T: PolicyTask>(
    settings: &RunSettings,
    paths: &RunPaths,
    resume: bool,
    update_threads: usize,
) -> Result<(Trainer<TaskEnv<T>>, RunSettings), String> {
    std::fs::create_dir_all(&paths.dir).map_err(|e| format!("{}: {e}", paths.dir.display()))?;
    if resume {
        let saved = load_settings(paths)?;
        let mut t = Trainer::load(paths.checkpoint(), saved.env::<T>()?).map_err(|e| e.to_string())?;
        t.freeze_actor_until(saved.critic_warmup.unwrap_or(0));
        apply_imitation(&mut t, &saved)?;
        t.set_num_threads(update_threads);
        Ok((t, saved))
    } else {
        let mut settings = settings.clone();
        if let Some(src) = &settings.sti_from {
            let copy = paths.dir.join("sti_source.f32.safetensors");
            if src != &copy {
                std::fs::copy(src, &copy).map_err(|e| format!("STI source {}: {e}", src.display()))?;
            }
            settings.sti_from = Some(copy);
        }
        if let Some(src) = &settings.sti_takeover {
            let copy = paths.dir.join("sti_approach.f32.safetensors");
            if src != &copy {
                std::fs::copy(src, &copy).map_err(|e| format!("--sti-takeover {}: {e}", src.display()))?;
            }
            settings.sti_takeover = Some(copy);
        }
        let mut t = Trainer::new(settings.env::<T>()?, settings.ppo(update_threads)).map_err(|e| e.to_string())?;
        t.freeze_actor_until(settings.critic_warmup.unwrap_or(0));
        apply_imitation(&mut t, &settings)?;
        if let Some(p) = &settings.warm_start {
            let m = Model::load(p).map_err(|e| e.to_string())?;
            t.warm_start_from_model(&m).map_err(|e| e.to_string())?;
        }
        settings.experts_provenance = t.env().task().recorded_provenance();
        let json = serde_json::to_string_pretty(&settings).expect("plain data");
        std::fs::write(paths.settings(), json).map_err(|e| e.to_string())?;
        std::fs::write(paths.csv(), format!("{CSV_HEADER}\n")).map_err(|e| e.to_string())?;
        Ok((t, settings.clone()))
    }
}

/// The training loop of task `T`. Returns the trainer at the end (tests).
pub fn train<T: PolicyTask>(
    settings: &RunSettings,
    paths: &RunPaths,
    drive: &Drive,
) -> Result<Trainer<TaskEnv<T>>, String> {
    if !drive.resume && paths.checkpoint().exists() {
        return Err(format!(
            "{} exists: pass --resume to continue it, or remove the directory to start over",
            paths.checkpoint().display()
        ));
    }
    // Every check before `open_trainer`, which writes run.json and the CSV.
    let asked = drive.resume_changes();
    if !drive.resume && !asked.is_empty() {
        return Err(format!(
            "{} change a resumed run (pass --resume); a new run takes the plain options",
            asked.join(", ")
        ));
    }
    if let Some(p) = drive.set_fall_penalty
        && !p.is_finite()
    {
        return Err(format!("--set-fall-penalty {p}: a finite number"));
    }
    let fraction = |flag: &str, f: f32| {
        if (0.0..=1.0).contains(&f) { Ok(()) } else { Err(format!("{flag} {f}: a fraction in [0, 1]")) }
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
        std::fs::write(paths.settings(), json).map_err(|e| e.to_string())?;
    }
    let base_wall = truncate_csv(&paths.csv(), trainer.iteration()).map_err(|e| e.to_string())?;
    let stop = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(sig, Arc::clone(&stop)).map_err(|e| e.to_string())?;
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
    let mut csv = std::fs::OpenOptions::new().append(true).open(paths.csv()).map_err(|e| e.to_string())?;
    while trainer.iteration() < drive.iterations {
        let stats = trainer.iterate();
        let counts = trainer.env_mut().take_stats();
        let fields = trainer.env().task().progress_fields();
        let radius = fields.radius;
        let wall = base_wall + t0.elapsed().as_secs_f64();
        let steps = trainer.state().total_steps;
        writeln!(csv, "{}", csv_row(&stats, steps, wall, &counts, &fields)).map_err(|e| e.to_string())?;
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
            csv.flush().map_err(|e| e.to_string())?;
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
pub fn export_from_checkpoint<T: PolicyTask>(paths: &RunPaths) -> Result<(PathBuf, PathBuf), String> {
    let settings = load_settings(paths)?;
    let (saved, task) = read_checkpoint::<T>(&settings, paths)?;
    let summary = summarize_upto(&paths.csv(), saved.state.iteration);
    std::fs::create_dir_all(&paths.models).map_err(|e| e.to_string())?;
    let prov = provenance(&settings, &task, &summary);
    let scales = crate::tasks::training_scales();
    let out = export_models(T::ROLE, &saved.actor_dense(), &scales, &prov, &paths.models)?;
    write_plots(T::NAME, &paths.csv(), &paths.models).map_err(|e| e.to_string())?;
    write_card(&paths.models, &settings, &task, &summary).map_err(|e| e.to_string())?;
    Ok(out)
}

/// A run's checkpoint and its task as saved (curriculum included), read
/// without building the training environment: no worlds, no expert
/// networks, no STI collection.
pub fn read_checkpoint<T: PolicyTask>(
    settings: &RunSettings,
    paths: &RunPaths,
) -> Result<(scoop_ppo::SavedRun, T), String> {
    let saved = scoop_ppo::SavedRun::read(paths.checkpoint()).map_err(|e| e.to_string())?;
    let mut task = T::from_settings(settings);
    if let Some(state) = &saved.env_state {
        let (_, curriculum) = crate::training::rl::parse_env_state(state)?;
        task.set_curriculum_state(&curriculum)?;
    }
    task.restore_provenance(settings)?;
    Ok((saved, task))
}

/// Tasks with a trainer.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum TaskName {
    /// pi_approach.
    Approach,
    /// pi_scoop_toss.
    #[value(name = "scoop_toss")]
    ScoopToss,
    /// pi_meta (needs the two experts' models).
    Meta,
}

impl TaskName {
    /// The name used in paths.
    pub fn name(self) -> &'static str {
        match self {
            TaskName::Approach => Approach::NAME,
            TaskName::ScoopToss => ScoopToss::NAME,
            TaskName::Meta => Meta::NAME,
        }
    }

    /// `dir`, or the task's default checkpoint directory
    /// `models/checkpoints/<task>`.
    pub fn dir_or_default(self, dir: &Option<PathBuf>) -> PathBuf {
        dir.clone().unwrap_or_else(|| PathBuf::from("models/checkpoints").join(self.name()))
    }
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
    /// Where the models, plots and card go.
    #[arg(long, default_value = "models")]
    pub models: PathBuf,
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
pub fn run_train(cli: &TrainCli) -> Result<(), String> {
    init_threads(cli.threads);
    let paths = RunPaths { dir: cli.task.dir_or_default(&cli.dir), models: cli.models.clone() };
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
pub fn run_export(cli: &ExportCli) -> Result<(), String> {
    let paths = RunPaths { dir: cli.task.dir_or_default(&cli.dir), models: cli.models.clone() };
    let (f, q) = match cli.task {
        TaskName::Approach => export_from_checkpoint::<Approach>(&paths)?,
        TaskName::ScoopToss => export_from_checkpoint::<ScoopToss>(&paths)?,
        TaskName::Meta => export_from_checkpoint::<Meta>(&paths)?,
    };
    println!("wrote {} and {}", f.display(), q.display());
    Ok(())
}

/// The "N iterations, M env steps" part of a provenance string.
pub fn trained_for(provenance: &str) -> String {
    provenance
        .split(';')
        .find(|p| p.contains("iterations,") && p.contains("env steps"))
        .map_or_else(|| "unknown".into(), |p| p.trim().to_string())
}
