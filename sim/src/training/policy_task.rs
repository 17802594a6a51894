//! [`PolicyTask`]: what `scoop-sim train` needs of a task (its role,
//! environment, STI source, card text), and its implementations for
//! approach, scoop_toss and the meta-policy.

use std::path::PathBuf;

use scoop_ppo::PpoConfig;
use scoop_toss::model::{Model, Role};

use super::log::trained_for;
use super::settings::*;
use crate::tasks::Task;
use crate::tasks::approach::{Approach, ApproachOptions};
use crate::tasks::meta::Meta;
use crate::tasks::scoop_toss::{ScoopToss, ScoopTossOptions};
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
    fn make_env(settings: &RunSettings) -> crate::Result<TaskEnv<Self>> {
        let env = TaskEnv::new(Self::from_settings(settings), settings.num_envs, settings.seed);
        let Some(path) = &settings.sti_from else { return Ok(env) };
        let (role, scene) =
            Self::sti_source().ok_or_else(|| crate::Error::Options(format!("{}: no STI for this task", Self::NAME)))?;
        let model = Model::load(path).map_err(crate::Error::model_file("STI source", path))?;
        let n = settings.sti_states.unwrap_or(crate::starts::sti::STI_STATES);
        let buffer = match (settings.sti_arrival_rule(), &settings.sti_takeover) {
            (Some(_), Some(_)) => return Err(crate::Error::options("--sti-arrival and --sti-takeover: one at a time")),
            (Some(rule), None) if role == Role::Approach => {
                crate::starts::sti::collect_arrivals(&model, rule, n, settings.seed)?
            }
            (Some(_), None) => {
                return Err(crate::Error::Options(format!(
                    "{}: --sti-arrival needs approach as the STI source",
                    Self::NAME
                )));
            }
            (None, Some(a)) if role == Role::ScoopToss => {
                let approach = Model::load(a).map_err(crate::Error::model_file("--sti-takeover", a))?;
                crate::starts::sti::collect_takeovers(&approach, &model, n, settings.seed, settings.solver_iterations)?
            }
            (None, Some(_)) => {
                return Err(crate::Error::Options(format!(
                    "{}: --sti-takeover needs scoop_toss as the STI source",
                    Self::NAME
                )));
            }
            (None, None) => crate::starts::sti::collect(&model, role, scene, n, 128, 0.05, settings.seed)?,
        };
        Ok(env.with_sti(buffer))
    }
    /// The card's "What" paragraph.
    fn card_what(&self) -> String;
    /// Applies curriculum settings changed on resume (pool size, level);
    /// `Err` if this task has no such curriculum.
    fn change_curriculum(&mut self, _min_episodes: Option<u64>, _level: Option<u32>) -> crate::Result<()> {
        Err(crate::Error::Options(format!("{}: no curriculum to change", Self::NAME)))
    }
    /// Applies a fall penalty changed on resume.
    fn set_fall_penalty(&mut self, penalty: f32);
    /// Fills in what [`PolicyTask::make_env`] records for the provenance
    /// (the meta-policy's expert files) when the task is rebuilt from a
    /// checkpoint without its environment.
    fn restore_provenance(&mut self, _settings: &RunSettings) -> crate::Result<()> {
        Ok(())
    }
    /// What [`PolicyTask::restore_provenance`] needs, recorded in run.json
    /// when a run starts.
    fn recorded_provenance(&self) -> Option<String> {
        None
    }
    /// Applies a rear-target fraction changed on resume; `Err` if the task
    /// has no such option.
    fn set_rear_fraction(&mut self, _fraction: f32) -> crate::Result<()> {
        Err(crate::Error::Options(format!("{}: no rear-target option (approach only)", Self::NAME)))
    }
    /// The card's task and options part.
    fn card_task(&self, settings: &RunSettings) -> String;
    /// Demonstration pairs (network inputs, actions) for the auxiliary
    /// imitation loss; `Err` if the task has none.
    fn demonstration() -> crate::Result<(Vec<f32>, Vec<f32>)> {
        Err(crate::Error::Options(format!("{}: no demonstration to imitate", Self::NAME)))
    }
}

impl PolicyTask for Approach {
    fn set_fall_penalty(&mut self, penalty: f32) {
        self.options.fall_penalty = penalty;
    }

    fn set_rear_fraction(&mut self, fraction: f32) -> crate::Result<()> {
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
pub(crate) fn meta_experts(settings: &RunSettings) -> crate::Result<(Model, Model, Option<Model>)> {
    let dir = settings.experts.clone().unwrap_or_else(|| PathBuf::from("models"));
    let int8 = scoop_toss::policy::Precision::Int8;
    let load = |role: Role| {
        let p = dir.join(int8.file_name(role));
        Model::load(&p).map_err(crate::Error::model_file("an expert (train and export the experts first)", &p))
    };
    let walk = int8.load_walk(&dir).map_err(crate::Error::model_file("", dir.join(int8.walk_file_name())))?;
    Ok((load(Role::Approach)?, load(Role::ScoopToss)?, walk))
}

/// Names the experts by content hash and training, for the provenance.
pub(crate) fn experts_provenance(approach: &Model, scoop_toss: &Model) -> String {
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

    fn make_env(settings: &RunSettings) -> crate::Result<TaskEnv<Self>> {
        let (a, s, walk) = meta_experts(settings)?;
        let mut task = Self::from_settings(settings);
        task.experts = experts_provenance(&a, &s);
        if let Some(w) = &walk {
            task.experts += &format!(", walk network {}", w.content_hash().unwrap_or_default());
        }
        TaskEnv::with_experts(task, settings.num_envs, settings.seed, &a, &s)?.with_walk(walk.as_ref())
    }

    fn restore_provenance(&mut self, settings: &RunSettings) -> crate::Result<()> {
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

    fn change_curriculum(&mut self, min_episodes: Option<u64>, level: Option<u32>) -> crate::Result<()> {
        if let Some(e) = min_episodes {
            self.options.curriculum.min_episodes = e;
        }
        if let Some(l) = level {
            if l > self.options.curriculum.max_level() {
                return Err(crate::Error::Options(format!(
                    "level {l} above the last, {}",
                    self.options.curriculum.max_level()
                )));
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
    fn demonstration() -> crate::Result<(Vec<f32>, Vec<f32>)> {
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
            nstates = crate::tasks::scripted::DEMO_STATES,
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

/// The training environment of task `T` under `settings` (its STI buffer,
/// start desynchronisation and domain randomisation).
pub fn task_env<T: PolicyTask>(settings: &RunSettings) -> crate::Result<TaskEnv<T>> {
    let mut env = T::make_env(settings)?;
    env.set_desync_starts(settings.desync_starts);
    match settings.randomization()? {
        Some(r) => Ok(env.with_randomization(r)),
        None => Ok(env),
    }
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
