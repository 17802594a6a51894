//! A [`Task`] on the vectorized simulator as a `scoop_ppo::VecEnv`.
//!
//! - Observations: the contract's observation ([`World`] builds it with
//!   `scoop_toss::observation::build_observation`) scaled and clipped by
//!   [`ObservationScales::default`], exactly what
//!   `scoop_toss::policy::PolicyNetwork` applies on the robot, so an
//!   exported actor runs unchanged (tested).
//! - Actions: the policy samples, clipped to the contract's
//!   [`ACTION_CLIP`], then the contract's mapping to joint targets.
//! - Episodes end on the task's success (terminal), on the world's done
//!   (a fall when the scene terminates on falls: terminal; the time limit:
//!   a time-out, its last observation reported for the bootstrap); the
//!   world is then reset and the new episode's first observation returned.
//! - State for checkpoints: every world's episode counter and the task's
//!   curriculum. A world right after a reset depends on nothing else, so
//!   the state can be saved only when every world has just been reset
//!   ([`scoop_ppo::Trainer::restart_episodes`] before the save; otherwise
//!   [`scoop_ppo::VecEnv::save_state`] returns `None`).

use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};
use rayon::prelude::*;
use scoop_toss::model::{Model, Role};
use scoop_toss::observation::{OBS_DIM, Observation, ObservationScales};
use scoop_toss::policy::{Expert, PolicyNetwork};
use scoop_toss::robot::{ACTION_CLIP, CONTROL_DT, NUM_JOINTS};

use crate::physics::vec_env::VecEnv;
use crate::physics::world::{DoneReason, StepInfo, World};
use crate::tasks::counts::EpisodeCounts;
use crate::tasks::{Outcome, StepContext, Task, training_scales};

/// The two experts a meta-policy chooses between, run through the runtime's
/// kernels as on the robot. Each rayon job works on its own copy (a network
/// owns its scratch buffers); outputs depend on the inputs alone.
struct Experts {
    nets: [PolicyNetwork; 2],
    /// The walk network beside approach (`HierarchicalPolicy::set_walk`).
    walk: Option<PolicyNetwork>,
    /// Each world's latest raw (unscaled) observation: the experts' input.
    raw: Vec<Observation>,
}

/// A task on `N` simulated worlds.
pub struct TaskEnv<T: Task> {
    task: T,
    vec: VecEnv,
    scales: ObservationScales,
    applied: Vec<[f32; NUM_JOINTS]>,
    prev_action: Vec<[f32; NUM_JOINTS]>,
    prev_dq: Vec<[f32; NUM_JOINTS]>,
    prev_loaded: Vec<u32>,
    experts: Option<Experts>,
    sti: Option<std::sync::Arc<crate::starts::sti::StiBuffer>>,
    randomization: Option<crate::physics::dynamics::Randomization>,
    fresh: bool,
    counts: EpisodeCounts,
    cohort: Cohort,
    desync: bool,
}

/// The episodes the curriculum decides on: one per world, each started
/// after the cohort opened, counted only once all of them have ended.
/// Episodes that end within any shorter window are mostly the quick ones
/// (a load ends an episode early, a failure runs to the time limit), so a
/// gate fed "episodes that ended this iteration" just after a level change
/// sees a success rate far above the true one: a scoop_toss run passed four
/// levels in 20 iterations that way while its policy loaded 4% at the
/// radius reached.
#[derive(Clone, Debug, Default)]
struct Cohort {
    /// Per world: its current episode belongs to the cohort.
    running: Vec<bool>,
    /// Per world: its cohort episode has ended.
    ended: Vec<bool>,
    /// Worlds whose cohort episode has not ended yet.
    pending: usize,
    /// The cohort episodes that ended.
    counts: EpisodeCounts,
    /// A complete cohort not yet handed to the curriculum.
    complete: Option<EpisodeCounts>,
}

impl Cohort {
    /// A cohort of the episodes that start next (`started`: the worlds'
    /// current episodes start now, and belong to it).
    fn open(n: usize, started: bool) -> Self {
        Self { running: vec![started; n], ended: vec![false; n], pending: n, ..Self::default() }
    }

    /// World `i` started an episode.
    fn started(&mut self, i: usize) {
        if !self.ended[i] {
            self.running[i] = true;
        }
    }

    /// World `i`'s episode ended; `add` tallies it into the cohort's counts.
    fn ended(&mut self, i: usize, add: impl FnOnce(&mut EpisodeCounts)) {
        if !core::mem::take(&mut self.running[i]) {
            return;
        }
        add(&mut self.counts);
        self.ended[i] = true;
        self.pending -= 1;
        if self.pending == 0 {
            let done = core::mem::take(&mut self.counts);
            // Episodes in flight now started before the new cohort: out.
            *self = Self { complete: Some(done), ..Self::open(self.running.len(), false) };
        }
    }
}

/// First bytes of a saved state.
const STATE_MAGIC: &[u8; 8] = b"TASKENV1";

impl<T: Task> TaskEnv<T> {
    /// `num_envs` worlds of `task`'s scene, seeds derived from `seed`.
    pub fn new(task: T, num_envs: usize, seed: u64) -> Self {
        let mut vec = VecEnv::with_starts(task.scene(), task.start_states(), num_envs, seed);
        vec.auto_reset = false;
        Self {
            task,
            vec,
            scales: training_scales(),
            applied: vec![[0.0; NUM_JOINTS]; num_envs],
            prev_action: vec![[0.0; NUM_JOINTS]; num_envs],
            prev_dq: vec![[0.0; NUM_JOINTS]; num_envs],
            prev_loaded: vec![0; num_envs],
            experts: None,
            sti: None,
            randomization: None,
            fresh: false,
            counts: EpisodeCounts::default(),
            cohort: Cohort::open(num_envs, false),
            desync: false,
        }
    }

    /// With `on`, every reset of all worlds (the run's start, a resume)
    /// moves each world's clock on by a random part of the episode's time
    /// limit, so the worlds do not stay in phase: started together, they
    /// end together, and every rollout then holds one phase of the task.
    pub fn set_desync_starts(&mut self, on: bool) {
        self.desync = on;
    }

    fn desync_clocks(&mut self) {
        if !self.desync {
            return;
        }
        let e = self.task.scene().episode;
        let limit = (e.load_time_limit.min(e.timeout) / CONTROL_DT) as u32;
        for i in 0..self.vec.len() {
            let mut rng = Xoshiro256PlusPlus::seed_from_u64(0x6465_7379_6e63 ^ i as u64);
            self.vec.world_mut(i).set_steps(rng.random_range(0..limit.max(1)));
        }
    }

    /// After every world was reset at once: their clocks spread (with
    /// [`TaskEnv::set_desync_starts`]), a cohort of the episodes just
    /// started, and a state that may be saved.
    fn all_started(&mut self) {
        self.desync_clocks();
        self.cohort = Cohort::open(self.vec.len(), true);
        self.fresh = true;
    }

    /// The meta-policy's environment: the learner's action is two values
    /// per world, the larger picks the expert ([`Expert::choose`], as the
    /// runtime's hierarchy does: 0 approach, 1 scoop_toss), and that
    /// expert's joint action is what the world receives (and what the
    /// task's regularization sees).
    pub fn with_experts(
        task: T,
        num_envs: usize,
        seed: u64,
        approach: &Model,
        scoop_toss: &Model,
    ) -> crate::Result<Self> {
        let a = PolicyNetwork::new(approach, Role::Approach).map_err(crate::Error::model("approach model"))?;
        let s = PolicyNetwork::new(scoop_toss, Role::ScoopToss).map_err(crate::Error::model("scoop_toss model"))?;
        let mut env = Self::new(task, num_envs, seed);
        env.experts = Some(Experts { nets: [a, s], walk: None, raw: vec![Observation([0.0; OBS_DIM]); num_envs] });
        Ok(env)
    }

    /// With experts: a walk network that runs in approach's turn while the
    /// target lies farther than [`scoop_toss::handover::WALK_DISTANCE`]
    /// from the ready point, as the hierarchy runs it on the robot.
    pub fn with_walk(mut self, walk: Option<&Model>) -> crate::Result<Self> {
        let net = walk
            .map(|m| PolicyNetwork::new(m, Role::Approach))
            .transpose()
            .map_err(crate::Error::model("walk model"))?;
        if let Some(e) = &mut self.experts {
            e.walk = net;
        }
        Ok(self)
    }

    /// STI fine-tuning: from the next reset on, every episode starts from a
    /// robot state of `buffer` (the other expert's rollouts).
    pub fn with_sti(mut self, buffer: crate::starts::sti::StiBuffer) -> Self {
        self.sti = Some(std::sync::Arc::new(buffer));
        self.apply_scene();
        self
    }

    /// Domain randomisation: from the next reset on, every episode draws
    /// its dynamics from `ranges` (by its seed).
    pub fn with_randomization(mut self, ranges: crate::physics::dynamics::Randomization) -> Self {
        self.randomization = Some(ranges);
        self.apply_scene();
        self
    }

    /// The STI buffer in use.
    pub fn sti(&self) -> Option<&crate::starts::sti::StiBuffer> {
        self.sti.as_deref()
    }

    /// Gives every world the task's current scene and start states (from
    /// each world's next reset on).
    fn apply_scene(&mut self) {
        let scene = self.scene();
        self.vec.set_config(&scene);
        self.vec.set_starts(&self.starts());
    }

    /// The task's start states with the STI buffer attached.
    fn starts(&self) -> crate::physics::world::StartStates {
        crate::physics::world::StartStates { sti: self.sti.clone(), ..self.task.start_states() }
    }

    /// The task's current scene with the domain randomisation attached (and
    /// room for the cubes that take-over starts carry in their tray).
    fn scene(&self) -> crate::physics::config::SceneConfig {
        let mut s = crate::physics::config::SceneConfig { randomization: self.randomization, ..self.task.scene() };
        // Take-over starts bring the cubes in their tray along.
        let carried = self.sti.as_ref().map_or(0, |b| b.tray_capacity());
        s.objects.extend(std::iter::repeat_n(crate::physics::objects::ObjectKind::Cube, carried));
        s
    }

    /// The task.
    pub fn task(&self) -> &T {
        &self.task
    }

    /// Changes the task (a resumed run's curriculum settings); the scene
    /// it then defines applies from each world's next reset.
    pub fn update_task(&mut self, f: impl FnOnce(&mut T)) {
        f(&mut self.task);
        self.apply_scene();
    }

    /// The worlds.
    pub fn vec_env(&self) -> &VecEnv {
        &self.vec
    }

    /// The worlds, mutable (tests, scripted cases).
    pub fn vec_env_mut(&mut self) -> &mut VecEnv {
        &mut self.vec
    }

    /// The observation scales applied (those the exported model must carry).
    pub fn scales(&self) -> &ObservationScales {
        &self.scales
    }

    /// Curriculum update between iterations (the task's curriculum, then
    /// its start states), decided on the last complete [`Cohort`] (none
    /// since the last call: no decision); applies a changed scene to every
    /// world (from its next reset) and then opens a new cohort, so no
    /// episode of the old scene is counted for the new one.
    pub fn update_curriculum(&mut self) -> bool {
        let Some(counts) = self.cohort.complete.take() else { return false };
        let successes = self.task.curriculum_successes(&counts);
        let episodes = self.task.curriculum_episodes(&counts);
        let level = self.task.update_curriculum(episodes, successes);
        let changed = self.task.update_starts(&counts) || level;
        if changed {
            self.apply_scene();
            self.cohort = Cohort::open(self.vec.len(), false);
        }
        changed
    }

    /// The episode counts since the last call, and resets them.
    pub fn take_stats(&mut self) -> EpisodeCounts {
        core::mem::take(&mut self.counts)
    }

    /// Writes the network input of `obs` into `out` (`OBS_DIM` values).
    pub fn scale_into(&self, obs: &Observation, out: &mut [f32]) {
        let mut x = [0.0; OBS_DIM];
        self.scales.apply(obs, &mut x);
        out.copy_from_slice(&x);
    }

    fn start(&mut self, i: usize, info: &StepInfo, obs: &mut [f32]) {
        self.prev_action[i] = [0.0; NUM_JOINTS];
        self.prev_dq[i] = info.state.dq;
        self.prev_loaded[i] = 0;
        if let Some(e) = &mut self.experts {
            e.raw[i] = info.observation;
        }
        self.scale_into(&info.observation, &mut obs[i * OBS_DIM..(i + 1) * OBS_DIM]);
    }
}

impl<T: Task> scoop_ppo::VecEnv for TaskEnv<T> {
    fn num_envs(&self) -> usize {
        self.vec.len()
    }

    fn obs_dim(&self) -> usize {
        OBS_DIM
    }

    fn act_dim(&self) -> usize {
        if self.experts.is_some() { 2 } else { NUM_JOINTS }
    }

    fn provides_terminal_obs(&self) -> bool {
        true
    }

    fn reset_all(&mut self, obs: &mut [f32]) {
        let counts: Vec<u64> = self.vec.episode_counts().iter().map(|c| c + 1).collect();
        let infos = self.vec.reset_all_to(&counts);
        for (i, info) in infos.iter().enumerate() {
            self.start(i, info, obs);
        }
        self.all_started();
    }

    fn step(&mut self, actions: &[f32], out: &mut scoop_ppo::StepOut) {
        let n = self.vec.len();
        if let Some(e) = &mut self.experts {
            assert_eq!(actions.len(), n * 2, "meta actions are [N][2]");
            let chosen: Vec<Expert> = actions.chunks_exact(2).map(|c| Expert::choose(&[c[0], c[1]])).collect();
            self.counts.steps += n as u64;
            self.counts.scoop_toss_steps += chosen.iter().filter(|&&c| c == Expert::ScoopToss).count() as u64;
            self.applied.par_iter_mut().zip(&e.raw).zip(&chosen).for_each_init(
                || (e.nets.clone(), e.walk.clone()),
                |(nets, walk), ((out, raw), c)| match walk {
                    Some(w) if *c == Expert::Approach && scoop_toss::handover::walk_turn(raw) => w.run(raw, out),
                    _ => nets[*c as usize].run(raw, out),
                },
            );
        } else {
            assert_eq!(actions.len(), n * NUM_JOINTS, "actions are [N][12]");
            self.applied.iter_mut().zip(actions.chunks_exact(NUM_JOINTS)).for_each(|(a, row)| a.copy_from_slice(row));
            self.counts.steps += n as u64;
        }
        for a in &mut self.applied {
            for x in a.iter_mut() {
                *x = x.clamp(-ACTION_CLIP, ACTION_CLIP);
            }
        }
        let infos = self.vec.step(&self.applied);
        let worlds: &[World] = self.vec.worlds();
        let task = &self.task;
        let (applied, prev_action, prev_dq, prev_loaded) =
            (&self.applied, &self.prev_action, &self.prev_dq, &self.prev_loaded);
        let outcomes: Vec<Outcome> = (0..n)
            .into_par_iter()
            .map(|i| {
                task.evaluate(&StepContext {
                    info: &infos[i],
                    world: &worlds[i],
                    action: &applied[i],
                    prev_action: &prev_action[i],
                    prev_dq: &prev_dq[i],
                    prev_loaded_objects: prev_loaded[i],
                })
            })
            .collect();
        self.fresh = false;
        for i in 0..n {
            let (info, o) = (&infos[i], outcomes[i]);
            out.rewards[i] = o.reward;
            let time_out = !o.success
                && match info.done {
                    Some(DoneReason::Timeout) => true,
                    Some(DoneReason::LoadTimeLimit) => !self.task.load_limit_terminal(),
                    _ => false,
                };
            let done = o.success || info.done.is_some();
            out.dones[i] = done;
            out.time_outs[i] = time_out;
            if !done {
                self.prev_action[i] = self.applied[i];
                self.prev_dq[i] = info.state.dq;
                self.prev_loaded[i] = info.metrics.loaded_objects;
                if let Some(e) = &mut self.experts {
                    e.raw[i] = info.observation;
                }
                self.scale_into(&info.observation, &mut out.obs[i * OBS_DIM..(i + 1) * OBS_DIM]);
                continue;
            }
            if time_out {
                self.scale_into(&info.observation, &mut out.terminal_obs[i * OBS_DIM..(i + 1) * OBS_DIM]);
            }
            let t = self.vec.worlds()[i].steps() as f32 * CONTROL_DT;
            let fell = info.metrics.fell;
            let kind = self.vec.worlds()[i].start_kind();
            let add = |c: &mut EpisodeCounts| {
                c.episodes += 1;
                c.successes += o.success as u64;
                c.falls += fell as u64;
                c.time_outs += time_out as u64;
                c.scoops += info.metrics.scoop.is_some() as u64;
                c.loads += info.metrics.load.is_some() as u64;
                c.loaded_objects += info.metrics.loaded_objects as u64;
                c.by_start.get_mut(kind).add(info.metrics.load.is_some(), fell);
                if o.success {
                    c.success_time_s += t as f64;
                }
            };
            add(&mut self.counts);
            self.cohort.ended(i, add);
            out.episodes.push(scoop_ppo::EpisodeEnd {
                env: i,
                success: Some(o.success),
                metrics: vec![("fell", fell as u8 as f32), ("time_s", t), ("scoop_distance", info.scoop_distance)],
            });
            let fresh = self.vec.reset(i);
            self.start(i, &fresh, &mut out.obs);
            self.cohort.started(i);
        }
    }

    fn save_state(&self) -> Option<Vec<u8>> {
        if !self.fresh {
            return None;
        }
        let counts = self.vec.episode_counts();
        let cur = self.task.curriculum_state();
        let mut b = Vec::with_capacity(16 + 8 * counts.len() + 4 * cur.len());
        b.extend_from_slice(STATE_MAGIC);
        b.extend_from_slice(&(counts.len() as u32).to_le_bytes());
        for c in counts {
            b.extend_from_slice(&c.to_le_bytes());
        }
        b.extend_from_slice(&(cur.len() as u32).to_le_bytes());
        for x in cur {
            b.extend_from_slice(&x.to_le_bytes());
        }
        Some(b)
    }

    // The trainer's environment interface speaks strings: its errors end
    // up in `TrainerError::Env`.
    fn load_state(&mut self, state: &[u8]) -> Result<(), String> {
        let (counts, cur) = parse_env_state(state).map_err(|e| e.to_string())?;
        if counts.len() != self.vec.len() {
            return Err(format!("state of {} worlds, the environment has {}", counts.len(), self.vec.len()));
        }
        self.task.set_curriculum_state(&cur).map_err(|e| e.to_string())?;
        self.apply_scene();
        let infos = self.vec.reset_all_to(&counts);
        let mut scratch = vec![0.0; counts.len() * OBS_DIM];
        for (i, info) in infos.iter().enumerate() {
            self.start(i, info, &mut scratch);
        }
        self.all_started();
        Ok(())
    }
}

/// Splits a [`TaskEnv`] state (from `save_state`) into each world's episode
/// count and the task's curriculum state, without an environment.
pub fn parse_env_state(state: &[u8]) -> crate::Result<(Vec<u64>, Vec<f32>)> {
    let mut r = state
        .strip_prefix(STATE_MAGIC.as_slice())
        .ok_or_else(|| crate::Error::State("not a task environment state".into()))?;
    let mut take = |k: usize| -> crate::Result<&[u8]> {
        if r.len() < k {
            return Err(crate::Error::State("truncated task environment state".into()));
        }
        let (a, rest) = r.split_at(k);
        r = rest;
        Ok(a)
    };
    let u32_at = |b: &[u8]| u32::from_le_bytes(b.try_into().expect("4 bytes")) as usize;
    let n = u32_at(take(4)?);
    let mut counts = Vec::with_capacity(n.min(1 << 20));
    for _ in 0..n {
        counts.push(u64::from_le_bytes(take(8)?.try_into().expect("8 bytes")));
    }
    let m = u32_at(take(4)?);
    let mut cur = Vec::with_capacity(m.min(1 << 20));
    for _ in 0..m {
        cur.push(f32::from_le_bytes(take(4)?.try_into().expect("4 bytes")));
    }
    if !r.is_empty() {
        return Err(crate::Error::State("trailing bytes in task environment state".into()));
    }
    Ok((counts, cur))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn success(c: &mut EpisodeCounts) {
        c.episodes += 1;
        c.successes += 1;
    }

    fn failure(c: &mut EpisodeCounts) {
        c.episodes += 1;
    }

    /// The meta-policy's training worlds run the walk network in approach's
    /// turn while the target is far, approach near it, scoop_toss in its
    /// own: as the hierarchy runs them on the robot.
    #[test]
    fn meta_worlds_run_the_walk_network_far_from_the_target() {
        use scoop_ppo::VecEnv as _;
        use scoop_toss::mlp::DenseMlp;
        use scoop_toss::model::{ModelMeta, Weights};
        let model = |role: Role, seed| Model {
            meta: ModelMeta::contract(role, "test"),
            weights: Weights::F32(DenseMlp::random(&[OBS_DIM, 32, role.out_dim()], seed)),
        };
        let (a, st, w) = (model(Role::Approach, 1), model(Role::ScoopToss, 2), model(Role::Approach, 3));
        let task = crate::tasks::meta::Meta::new(Default::default());
        let mut env = TaskEnv::with_experts(task, 1, 5, &a, &st).unwrap().with_walk(Some(&w)).unwrap();
        let mut obs = vec![0.0; OBS_DIM];
        env.reset_all(&mut obs);
        let mut out = scoop_ppo::StepOut::new(1, OBS_DIM, true);
        let run = |m: &Model, o: &Observation| {
            let mut n = PolicyNetwork::new(m, Role::Approach).unwrap();
            let mut y = [0.0; NUM_JOINTS];
            n.run(o, &mut y);
            y.map(|x| x.clamp(-ACTION_CLIP, ACTION_CLIP))
        };
        let raw = env.experts.as_ref().unwrap().raw[0];
        assert!(scoop_toss::handover::walk_turn(&raw), "cubes start >= 0.5 m away");
        env.step(&[1.0, -1.0], &mut out);
        assert_eq!(env.applied[0], run(&w, &raw), "approach's turn, far: the walk network");
        let raw = env.experts.as_ref().unwrap().raw[0];
        env.step(&[-1.0, 1.0], &mut out);
        let mut n = PolicyNetwork::new(&st, Role::ScoopToss).unwrap();
        let mut y = [0.0; NUM_JOINTS];
        n.run(&raw, &mut y);
        assert_eq!(env.applied[0], y.map(|x| x.clamp(-ACTION_CLIP, ACTION_CLIP)), "scoop_toss's turn");
        // Without a walk network approach runs far away too.
        let task = crate::tasks::meta::Meta::new(Default::default());
        let mut env = TaskEnv::with_experts(task, 1, 5, &a, &st).unwrap().with_walk(None).unwrap();
        env.reset_all(&mut obs);
        let raw = env.experts.as_ref().unwrap().raw[0];
        env.step(&[1.0, -1.0], &mut out);
        assert_eq!(env.applied[0], run(&a, &raw), "no walk network: approach");
    }

    #[test]
    fn a_cohort_is_one_episode_per_world_counted_once_all_ended() {
        let mut c = Cohort::open(2, true);
        // World 0 succeeds quickly, twice; world 1 is still running.
        c.ended(0, success);
        c.started(0);
        c.ended(0, success);
        c.started(0);
        assert!(c.complete.is_none(), "world 1's episode has not ended");
        c.ended(1, failure);
        let done = c.complete.take().expect("complete");
        assert_eq!((done.episodes, done.successes), (2, 1), "one episode per world, not the quick ones twice");
        // The episode world 0 is running started before the new cohort.
        c.ended(0, success);
        c.started(0);
        c.started(1);
        c.ended(1, failure);
        assert!(c.complete.is_none());
        c.ended(0, failure);
        let done = c.complete.take().expect("complete");
        assert_eq!((done.episodes, done.successes), (2, 0));
    }
}
