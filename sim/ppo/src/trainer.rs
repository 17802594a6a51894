//! The PPO trainer: rollout collection, GAE, the clipped-surrogate update
//! with KL-adaptive learning rate, statistics, checkpoints and export.
//!
//! Everything that carries from one iteration to the next lives in
//! [`TrainerState`], which is what a checkpoint stores (with the config and
//! the environment's own state); the rest of [`Trainer`] is scratch that is
//! fully rewritten before it is read. That is why a resumed run continues
//! bit for bit like an uninterrupted one.

use std::path::Path;
use std::time::Instant;

use rand::SeedableRng;
use rand::rngs::Xoshiro256PlusPlus;
use rand::seq::SliceRandom;
use rand_distr::{Distribution, StandardNormal};
use scoop_toss::mlp::DenseMlp;
use scoop_toss::model::{Model, ModelMeta, Weights};
use serde::{Deserialize, Serialize};

use crate::actor_critic::{ActorCritic, log_prob};
use crate::adam::{Adam, clip_grad_norm};
use crate::checkpoint::{self, CheckpointError};
use crate::config::{PpoConfig, Schedule};
use crate::env::{StepOut, VecEnv};
use crate::loss::{Batch, Grads, LossStats, LossWorkspace, ppo_loss};
use crate::mlp::{Mlp, MlpCache};
use crate::regression::{MseScratch, mse_gradient};
use crate::state::TrainerState;
use crate::storage::RolloutStorage;

/// Why a trainer could not be built or restored.
#[derive(Debug, thiserror::Error)]
pub enum TrainerError {
    /// The config failed [`PpoConfig::validate`].
    #[error("invalid config: {0}")]
    Config(String),
    /// The environment does not fit (widths, worlds) or refused its state.
    #[error("environment: {0}")]
    Env(String),
    /// A warm-start network does not fit the actor.
    #[error("warm start: {0}")]
    WarmStart(String),
    /// Reading or writing a checkpoint failed.
    #[error(transparent)]
    Checkpoint(#[from] CheckpointError),
}

/// What one iteration did.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct IterationStats {
    /// Iteration number (1 for the first).
    pub iteration: u64,
    /// Mean raw reward per step over the rollout.
    pub mean_reward: f32,
    /// Episodes that finished during the rollout.
    pub episodes: usize,
    /// Their mean return (raw rewards), if any finished.
    pub mean_episode_return: Option<f32>,
    /// Their mean length in steps, if any finished.
    pub mean_episode_length: Option<f32>,
    /// Fraction of them that reported success, among those that report it.
    pub success_rate: Option<f32>,
    /// Mean value loss over the mini-batch steps.
    pub value_loss: f32,
    /// Mean surrogate loss over the mini-batch steps.
    pub surrogate_loss: f32,
    /// Mean entropy over the mini-batch steps.
    pub entropy: f32,
    /// Mean KL over the mini-batch steps.
    pub kl: f32,
    /// Learning rate after the update.
    pub learning_rate: f32,
    /// Mean action std after the update.
    pub action_std: f32,
    /// Mean global gradient norm before clipping.
    pub grad_norm: f32,
    /// Environment steps per second over the whole iteration.
    pub steps_per_s: f32,
    /// Seconds collecting the rollout.
    pub collect_s: f32,
    /// Seconds in the update.
    pub update_s: f32,
    /// Seconds for the iteration.
    pub wall_s: f32,
}

/// Statistics the rollout gathers for [`IterationStats`].
#[derive(Default)]
struct RolloutStats {
    reward_sum: f64,
    returns: Vec<f32>,
    lengths: Vec<u32>,
    successes: (usize, usize),
}

/// A contiguous copy of the mini-batch rows (the loss reads slices).
#[derive(Default)]
struct MiniBatch {
    obs: Vec<f32>,
    actions: Vec<f32>,
    old_log_prob: Vec<f32>,
    old_mean: Vec<f32>,
    old_values: Vec<f32>,
    advantages: Vec<f32>,
    returns: Vec<f32>,
}

/// An auxiliary imitation loss (DAPG-style, Rajeswaran et al. 2018): each
/// mini-batch step adds `coef * decay^iteration` times the gradient of the
/// mean squared error between the actor's mean and demonstrated actions, on
/// as many demonstration rows as the PPO mini-batch has.
#[derive(Clone, Debug, Default)]
pub struct Imitation {
    /// Network inputs `[n][obs_dim]`.
    pub obs: Vec<f32>,
    /// Demonstrated actions `[n][act_dim]`.
    pub actions: Vec<f32>,
    /// Weight at iteration 0.
    pub coef: f32,
    /// Factor per iteration.
    pub decay: f32,
}

impl Imitation {
    /// The weight at `iteration`.
    pub fn coef_at(&self, iteration: u64) -> f32 {
        self.coef * self.decay.powf(iteration as f32)
    }
}

/// PPO over a [`VecEnv`].
pub struct Trainer<E: VecEnv> {
    env: E,
    cfg: PpoConfig,
    state: TrainerState,
    storage: RolloutStorage,
    out: StepOut,
    actions: Vec<f32>,
    actor_cache: MlpCache,
    critic_cache: MlpCache,
    boot_obs: Vec<f32>,
    ws: LossWorkspace,
    grads: Grads,
    mb: MiniBatch,
    perm: Vec<usize>,
    /// Updates before this iteration train the critic alone.
    actor_frozen_until: u64,
    /// The auxiliary imitation loss, if any, and its scratch.
    imitation: Option<Imitation>,
    im_scratch: MseScratch,
}

impl<E: VecEnv> Trainer<E> {
    /// A fresh trainer: networks initialised from `cfg.seed`, every world
    /// reset.
    pub fn new(mut env: E, cfg: PpoConfig) -> Result<Self, TrainerError> {
        cfg.validate().map_err(TrainerError::Config)?;
        check_env(&env)?;
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(cfg.seed);
        let ac = ActorCritic::new(
            env.obs_dim(),
            env.act_dim(),
            &cfg.actor_hidden,
            &cfg.critic_hidden,
            cfg.init_noise_std,
            &mut rng,
        );
        let adam = Adam::new(ac.num_params(), cfg.adam_beta1, cfg.adam_beta2, cfg.adam_eps);
        let n = env.num_envs();
        let mut obs = vec![0.0; n * env.obs_dim()];
        env.reset_all(&mut obs);
        let state = TrainerState {
            ac,
            adam,
            learning_rate: cfg.learning_rate,
            iteration: 0,
            total_steps: 0,
            rng,
            obs,
            episode_return: vec![0.0; n],
            episode_length: vec![0; n],
        };
        Ok(Self::assemble(env, cfg, state))
    }

    /// Builds the scratch around a state.
    fn assemble(env: E, cfg: PpoConfig, state: TrainerState) -> Self {
        let (n, od, ad) = (env.num_envs(), env.obs_dim(), env.act_dim());
        Self {
            storage: RolloutStorage::new(n, cfg.num_steps_per_env, od, ad),
            out: StepOut::new(n, od, env.provides_terminal_obs()),
            actions: vec![0.0; n * ad],
            actor_cache: MlpCache::with_threads(cfg.num_threads),
            critic_cache: MlpCache::with_threads(cfg.num_threads),
            boot_obs: Vec::new(),
            ws: LossWorkspace::with_threads(cfg.num_threads),
            grads: Grads::zeros(&state.ac),
            mb: MiniBatch::default(),
            perm: Vec::new(),
            actor_frozen_until: 0,
            imitation: None,
            im_scratch: MseScratch::with_threads(cfg.num_threads),
            env,
            cfg,
            state,
        }
    }

    /// Critic warm-up: the updates of iterations before `iteration` train
    /// the critic alone (actor, log-std and learning rate stay as they are).
    /// A warm-started actor meets a random critic whose advantages are
    /// noise; without this the first updates can undo what the actor knew.
    /// Not part of the checkpoint: the caller sets it on every start.
    pub fn freeze_actor_until(&mut self, iteration: u64) {
        self.actor_frozen_until = iteration;
    }

    /// Adds the auxiliary imitation loss to every update from now on (not
    /// part of the checkpoint: the caller sets it on every start; its
    /// mini-batches are drawn from a stream of their own, so the PPO stream
    /// is unchanged).
    ///
    /// # Errors
    /// If the rows do not match the actor's widths.
    pub fn set_imitation(&mut self, im: Imitation) -> Result<(), TrainerError> {
        let (od, ad) = (self.env.obs_dim(), self.env.act_dim());
        let n = im.actions.len() / ad.max(1);
        if n == 0
            || im.actions.len() != n * ad
            || im.obs.len() != n * od
            || !im.coef.is_finite()
            || !im.decay.is_finite()
        {
            return Err(TrainerError::WarmStart(format!(
                "imitation data: {} inputs and {} actions do not form rows of {od} and {ad}",
                im.obs.len(),
                im.actions.len()
            )));
        }
        self.imitation = Some(im);
        Ok(())
    }

    /// Changes the matmul thread count (e.g. after [`Trainer::load`] on
    /// another machine). Results do not depend on it.
    pub fn set_num_threads(&mut self, threads: usize) {
        self.cfg.num_threads = threads;
        self.actor_cache = MlpCache::with_threads(threads);
        self.critic_cache = MlpCache::with_threads(threads);
        self.ws = LossWorkspace::with_threads(threads);
    }

    /// Changes the entropy bonus weight from the next iteration on (a
    /// schedule decided while training; a resumed run that does this is no
    /// longer the uninterrupted one).
    pub fn set_entropy_coef(&mut self, coef: f32) {
        self.cfg.entropy_coef = coef;
    }

    /// The config.
    pub fn config(&self) -> &PpoConfig {
        &self.cfg
    }

    /// The state (networks, optimizer, counters).
    pub fn state(&self) -> &TrainerState {
        &self.state
    }

    /// The last rollout (inspection, tests).
    pub fn storage(&self) -> &RolloutStorage {
        &self.storage
    }

    /// The networks.
    pub fn actor_critic(&self) -> &ActorCritic {
        &self.state.ac
    }

    /// The environment.
    pub fn env(&self) -> &E {
        &self.env
    }

    /// The environment, mutable (curricula between iterations).
    pub fn env_mut(&mut self) -> &mut E {
        &mut self.env
    }

    /// Gives the environment back.
    pub fn into_env(self) -> E {
        self.env
    }

    /// Iterations completed.
    pub fn iteration(&self) -> u64 {
        self.state.iteration
    }

    /// Current learning rate.
    pub fn learning_rate(&self) -> f32 {
        self.state.learning_rate
    }

    /// The deterministic policy (actor mean) on `batch` observations
    /// `[batch][obs_dim]`, e.g. for evaluation.
    pub fn act_mean(&mut self, obs: &[f32], batch: usize) -> Vec<f32> {
        self.state.ac.actor.forward(obs, batch, &mut self.actor_cache).to_vec()
    }

    /// The actor in the runtime's form.
    pub fn actor_dense(&self) -> DenseMlp {
        self.state.ac.actor.to_dense()
    }

    /// The actor as a runtime model file with `meta` (set its observation
    /// scales to those the environment applied to its observations).
    pub fn export_model(&self, meta: ModelMeta) -> Model {
        Model { meta, weights: Weights::F32(self.actor_dense()) }
    }

    /// Replaces the actor by `net` (warm start from a runtime network or
    /// model file); the critic, log-std and optimizer are kept.
    pub fn warm_start_actor(&mut self, net: &DenseMlp) -> Result<(), TrainerError> {
        let mlp = Mlp::from_dense(net).map_err(|e| TrainerError::WarmStart(e.to_string()))?;
        let (want, got) = (self.state.ac.actor.num_params(), mlp.num_params());
        if want != got || mlp.dims() != self.state.ac.actor.dims() {
            // Same shape only: the optimizer's moments are laid out for it.
            return Err(TrainerError::WarmStart(format!(
                "dims {:?} differ from the actor's {:?}",
                mlp.dims(),
                self.state.ac.actor.dims()
            )));
        }
        self.state.ac.set_actor(mlp).map_err(|e| TrainerError::WarmStart(e.to_string()))
    }

    /// Warm start from a model file (f32 weights only: an int8 network has
    /// lost the precision training needs).
    pub fn warm_start_from_model(&mut self, model: &Model) -> Result<(), TrainerError> {
        match &model.weights {
            Weights::F32(net) => self.warm_start_actor(net),
            Weights::Int8(_) => Err(TrainerError::WarmStart("int8 weights cannot seed training".into())),
        }
    }

    /// Ends every running episode and starts new ones
    /// ([`VecEnv::reset_all`]), between iterations. The last rollout's
    /// returns were already bootstrapped with the values of the states the
    /// episodes were in, so for learning this is a time-out of every world.
    /// For environments that can save their state only at episode starts:
    /// call it before [`Trainer::save`], in the run that continues as well
    /// as the one that stops, and a resumed run is bit-identical.
    pub fn restart_episodes(&mut self) {
        self.env.reset_all(&mut self.state.obs);
        self.state.episode_return.fill(0.0);
        self.state.episode_length.fill(0);
    }

    /// Writes a checkpoint (config, full state, environment state)
    /// atomically.
    pub fn save(&self, path: impl AsRef<Path>) -> Result<(), TrainerError> {
        let env_state = self.env.save_state();
        checkpoint::save(path.as_ref(), &self.cfg, &self.state, env_state.as_deref())?;
        Ok(())
    }

    /// Resumes from a checkpoint with `env` (built like the one that was
    /// saved). The environment's state is restored when the checkpoint has
    /// one; otherwise every world is reset and running episodes start over.
    pub fn load(path: impl AsRef<Path>, mut env: E) -> Result<Self, TrainerError> {
        let SavedRun { config: cfg, mut state, env_state } = SavedRun::read(path)?;
        check_env(&env)?;
        let (n, od, ad) = (env.num_envs(), env.obs_dim(), env.act_dim());
        if state.ac.obs_dim() != od || state.ac.act_dim() != ad || state.obs.len() != n * od {
            return Err(TrainerError::Env(format!(
                "checkpoint is for {} worlds of {} -> {}, environment has {n} of {od} -> {ad}",
                state.obs.len() / state.ac.obs_dim().max(1),
                state.ac.obs_dim(),
                state.ac.act_dim()
            )));
        }
        match env_state {
            Some(s) => env.load_state(&s).map_err(TrainerError::Env)?,
            None => {
                env.reset_all(&mut state.obs);
                state.episode_return.fill(0.0);
                state.episode_length.fill(0);
            }
        }
        Ok(Self::assemble(env, cfg, state))
    }

    /// One PPO iteration: collect `num_steps_per_env` steps in every world,
    /// compute returns, update, report.
    pub fn iterate(&mut self) -> IterationStats {
        let t0 = Instant::now();
        let rollout = self.collect();
        let collect_s = t0.elapsed().as_secs_f32();
        let t1 = Instant::now();
        let (loss, grad_norm) = self.update();
        let update_s = t1.elapsed().as_secs_f32();
        self.state.iteration += 1;
        let wall_s = t0.elapsed().as_secs_f32();

        let mean = |v: &[f32]| (!v.is_empty()).then(|| v.iter().map(|&x| x as f64).sum::<f64>() / v.len() as f64);
        let lengths: Vec<f32> = rollout.lengths.iter().map(|&l| l as f32).collect();
        let std = self.state.ac.std();
        IterationStats {
            iteration: self.state.iteration,
            mean_reward: (rollout.reward_sum / self.storage.len() as f64) as f32,
            episodes: rollout.returns.len(),
            mean_episode_return: mean(&rollout.returns).map(|m| m as f32),
            mean_episode_length: mean(&lengths).map(|m| m as f32),
            success_rate: (rollout.successes.1 > 0).then(|| rollout.successes.0 as f32 / rollout.successes.1 as f32),
            value_loss: loss.value,
            surrogate_loss: loss.surrogate,
            entropy: loss.entropy,
            kl: loss.kl,
            learning_rate: self.state.learning_rate,
            action_std: std.iter().sum::<f32>() / std.len() as f32,
            grad_norm,
            steps_per_s: self.storage.len() as f32 / wall_s.max(1e-9),
            collect_s,
            update_s,
            wall_s,
        }
    }

    /// Runs the current stochastic policy for one rollout into the storage
    /// and computes returns and advantages.
    fn collect(&mut self) -> RolloutStats {
        let (ne, od, ad) = (self.env.num_envs(), self.env.obs_dim(), self.env.act_dim());
        let gamma = self.cfg.gamma;
        let st = &mut self.state;
        let std = st.ac.std();
        self.storage.std.copy_from_slice(&std);
        let mut stats = RolloutStats::default();
        for t in 0..self.cfg.num_steps_per_env {
            let k0 = t * ne;
            self.storage.obs[k0 * od..(k0 + ne) * od].copy_from_slice(&st.obs);
            let mean = st.ac.actor.forward(&st.obs, ne, &mut self.actor_cache);
            let values = st.ac.critic.forward(&st.obs, ne, &mut self.critic_cache);
            self.storage.means[k0 * ad..(k0 + ne) * ad].copy_from_slice(mean);
            self.storage.values[k0..k0 + ne].copy_from_slice(values);
            // a = mean + std * eps, the noise drawn in (world, action) order
            // from the one stream.
            for i in 0..ne {
                let row = i * ad..(i + 1) * ad;
                for ((a, m), s) in self.actions[row.clone()].iter_mut().zip(&mean[row.clone()]).zip(&std) {
                    let eps: f32 = StandardNormal.sample(&mut st.rng);
                    *a = m + s * eps;
                }
                self.storage.log_probs[k0 + i] = log_prob(&self.actions[row.clone()], &mean[row], &std, &st.ac.log_std);
            }
            self.storage.actions[k0 * ad..(k0 + ne) * ad].copy_from_slice(&self.actions);

            self.out.episodes.clear();
            self.env.step(&self.actions, &mut self.out);
            st.total_steps += ne as u64;

            // Time-out bootstrap: the return of a cut episode continues past
            // the cut, so add gamma * V(s_cut) to its last reward. V of the
            // cut state itself when the environment reports it, else V of
            // this step's start state (rsl_rl).
            let boot: Vec<f32> = if self.out.terminal_obs.is_empty() {
                self.storage.values[k0..k0 + ne].to_vec()
            } else {
                let rows: Vec<usize> = (0..ne).filter(|&i| self.out.time_outs[i]).collect();
                let mut v = vec![0.0; ne];
                if !rows.is_empty() {
                    self.boot_obs.clear();
                    for &i in &rows {
                        self.boot_obs.extend_from_slice(&self.out.terminal_obs[i * od..(i + 1) * od]);
                    }
                    let vb = st.ac.critic.forward(&self.boot_obs, rows.len(), &mut self.critic_cache);
                    for (&i, &x) in rows.iter().zip(vb) {
                        v[i] = x;
                    }
                }
                v
            };
            #[expect(clippy::needless_range_loop, reason = "one index into the step's parallel arrays")]
            for i in 0..ne {
                let r = self.out.rewards[i];
                let done = self.out.dones[i];
                let bonus = if self.out.time_outs[i] { gamma * boot[i] } else { 0.0 };
                self.storage.rewards[k0 + i] = r + bonus;
                self.storage.dones[k0 + i] = done;
                stats.reward_sum += r as f64;
                st.episode_return[i] += r;
                st.episode_length[i] += 1;
                if done {
                    stats.returns.push(st.episode_return[i]);
                    stats.lengths.push(st.episode_length[i]);
                    st.episode_return[i] = 0.0;
                    st.episode_length[i] = 0;
                }
            }
            for e in &self.out.episodes {
                if let Some(s) = e.success {
                    stats.successes.0 += s as usize;
                    stats.successes.1 += 1;
                }
            }
            st.obs.copy_from_slice(&self.out.obs);
        }
        let last = st.ac.critic.forward(&st.obs, ne, &mut self.critic_cache).to_vec();
        self.storage.compute_returns(&last, gamma, self.cfg.lam, self.cfg.normalize_advantage);
        stats
    }

    /// `num_learning_epochs` passes of `num_mini_batches` steps over the
    /// rollout; returns the mean loss terms and the mean gradient norm.
    fn update(&mut self) -> (LossStats, f32) {
        let cfg = &self.cfg;
        let st = &mut self.state;
        let s = &self.storage;
        let (od, ad) = (s.obs_dim, s.act_dim);
        // rsl_rl: one permutation per update, reused by every epoch; the
        // remainder of len / num_mini_batches is dropped.
        self.perm.clear();
        self.perm.extend(0..s.len());
        self.perm.shuffle(&mut st.rng);
        let mb_size = s.len() / cfg.num_mini_batches;
        assert!(mb_size > 0, "fewer transitions than mini-batches");
        let mut sum = [0.0f64; 5];
        let mut updates = 0usize;
        let frozen = st.iteration < self.actor_frozen_until;
        for _epoch in 0..cfg.num_learning_epochs {
            for b in 0..cfg.num_mini_batches {
                let idx = &self.perm[b * mb_size..(b + 1) * mb_size];
                let mb = &mut self.mb;
                gather(&mut mb.obs, &s.obs, od, idx);
                gather(&mut mb.actions, &s.actions, ad, idx);
                gather(&mut mb.old_mean, &s.means, ad, idx);
                gather(&mut mb.old_log_prob, &s.log_probs, 1, idx);
                gather(&mut mb.old_values, &s.values, 1, idx);
                gather(&mut mb.advantages, &s.advantages, 1, idx);
                gather(&mut mb.returns, &s.returns, 1, idx);
                let batch = Batch {
                    obs: &mb.obs,
                    actions: &mb.actions,
                    old_log_prob: &mb.old_log_prob,
                    old_mean: &mb.old_mean,
                    old_std: &s.std,
                    old_values: &mb.old_values,
                    advantages: &mb.advantages,
                    returns: &mb.returns,
                };
                let loss = ppo_loss(&st.ac, &batch, cfg, &mut self.ws, Some(&mut self.grads));

                // KL-adaptive learning rate, decided on this mini-batch
                // before its step (rsl_rl).
                if cfg.schedule == Schedule::Adaptive && !frozen {
                    if loss.kl > cfg.desired_kl * 2.0 {
                        st.learning_rate = (st.learning_rate / 1.5).max(cfg.lr_min);
                    } else if loss.kl < cfg.desired_kl / 2.0 && loss.kl > 0.0 {
                        st.learning_rate = (st.learning_rate * 1.5).min(cfg.lr_max);
                    }
                }

                if !frozen && let Some(im) = &self.imitation {
                    let coef = im.coef_at(st.iteration);
                    if coef > 0.0 {
                        let sc = &mut self.im_scratch;
                        let rows = im.actions.len() / ad;
                        let mut rng = Xoshiro256PlusPlus::seed_from_u64(
                            cfg.seed ^ st.iteration.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ (updates as u64) << 48,
                        );
                        sc.x.clear();
                        sc.y.clear();
                        for _ in 0..mb_size {
                            let i = rand::RngExt::random_range(&mut rng, 0..rows);
                            sc.x.extend_from_slice(&im.obs[i * od..(i + 1) * od]);
                            sc.y.extend_from_slice(&im.actions[i * ad..(i + 1) * ad]);
                        }
                        mse_gradient(&st.ac.actor, sc, mb_size, coef);
                        for (a, b) in self.grads.actor.iter_mut().zip(&sc.grad) {
                            *a += b;
                        }
                    }
                }
                let g = &mut self.grads;
                let norm = if cfg.separate_grad_clip {
                    let a = clip_grad_norm(&mut [&mut g.actor, &mut g.log_std], cfg.max_grad_norm);
                    let c = clip_grad_norm(&mut [&mut g.critic], cfg.max_grad_norm);
                    a.hypot(c)
                } else {
                    clip_grad_norm(&mut [&mut g.actor, &mut g.critic, &mut g.log_std], cfg.max_grad_norm)
                };
                let scale = st.adam.begin_step(st.learning_rate);
                // The step size is linear in the rate (bias corrections aside).
                let critic_scale =
                    cfg.critic_learning_rate.map_or(scale, |lr| scale.with_rate_factor(lr / st.learning_rate));
                let (na, nc) = (g.actor.len(), g.critic.len());
                // A frozen actor still feeds Adam its gradients (a step of
                // size 0): its first real step then divides by a second
                // moment that knows the gradients' noise. With moments of
                // zero it moved every weight by about the full rate at once
                // (KL 13 on a warm-started scoop_toss actor, its loads
                // 75% -> 0%).
                let actor_scale = if frozen { scale.with_rate_factor(0.0) } else { scale };
                st.adam.update(actor_scale, 0, st.ac.actor.params_mut(), &g.actor);
                st.adam.update(critic_scale, na, st.ac.critic.params_mut(), &g.critic);
                st.adam.update(actor_scale, na + nc, &mut st.ac.log_std, &g.log_std);

                for (acc, v) in sum.iter_mut().zip([loss.value, loss.surrogate, loss.entropy, loss.kl, norm]) {
                    *acc += v as f64;
                }
                updates += 1;
            }
        }
        let m = |i: usize| (sum[i] / updates as f64) as f32;
        let stats = LossStats { loss: 0.0, value: m(0), surrogate: m(1), entropy: m(2), kl: m(3) };
        (stats, m(4))
    }
}

/// Copies rows `idx` of `src` (`width` values each) into `dst`.
fn gather(dst: &mut Vec<f32>, src: &[f32], width: usize, idx: &[usize]) {
    dst.clear();
    for &i in idx {
        dst.extend_from_slice(&src[i * width..(i + 1) * width]);
    }
}

/// Refuses an environment without worlds or with empty widths.
fn check_env<E: VecEnv>(env: &E) -> Result<(), TrainerError> {
    if env.num_envs() == 0 || env.obs_dim() == 0 || env.act_dim() == 0 {
        return Err(TrainerError::Env(format!(
            "{} worlds of {} -> {}: all must be positive",
            env.num_envs(),
            env.obs_dim(),
            env.act_dim()
        )));
    }
    Ok(())
}

/// A checkpoint read without building its environment: what export and
/// inspection need (the actor, the counters, the environment's own saved
/// state), at the cost of reading one file.
#[derive(Clone, Debug)]
pub struct SavedRun {
    /// The run's PPO settings.
    pub config: PpoConfig,
    /// Networks, optimizer and counters.
    pub state: TrainerState,
    /// What the environment saved ([`VecEnv::save_state`]), if anything.
    pub env_state: Option<Vec<u8>>,
}

impl SavedRun {
    /// Reads a checkpoint written by [`Trainer::save`].
    pub fn read(path: impl AsRef<Path>) -> Result<Self, TrainerError> {
        let (config, state, env_state) = checkpoint::load(path.as_ref())?;
        config.validate().map_err(TrainerError::Config)?;
        Ok(Self { config, state, env_state })
    }

    /// The actor as a plain runtime network.
    pub fn actor_dense(&self) -> DenseMlp {
        self.state.ac.actor.to_dense()
    }
}
