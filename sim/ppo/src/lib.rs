//! # scoop-ppo
//!
//! PPO as rsl_rl does it, on CPU, in Rust: the trainer of the Scoop-and-Toss
//! experts. Small modules:
//!
//! - [`mlp`]: trainable f32 MLP (batched forward keeping activations,
//!   hand-written backward), import/export as the runtime's
//!   [`scoop_toss::mlp::DenseMlp`];
//! - [`adam`]: Adam with bias correction, global gradient-norm clipping;
//! - [`actor_critic`]: separate actor and critic, learned state-independent
//!   log-std, Gaussian policy;
//! - [`loss`]: the clipped surrogate + clipped value loss + entropy and its
//!   gradient;
//! - [`storage`]: rollout storage and GAE;
//! - [`env`](mod@env): the vectorized-environment trait the simulator implements;
//! - [`trainer`]: iterations, statistics, export, warm starts;
//! - [`checkpoint`]: atomic bincode checkpoints of the full trainer state;
//! - [`point_mass`]: a tiny task for tests and smoke runs;
//! - [`config`]: every hyperparameter, rsl_rl defaults.
//!
//! ## rsl_rl semantics kept
//!
//! GAE (gamma 0.99, lambda 0.95) over `num_steps_per_env x num_envs`
//! transitions; time-out bootstrapping (`r += gamma V`); advantages
//! normalized over the rollout (unbiased std, `+1e-8`); one random
//! permutation per update shared by all `num_learning_epochs` epochs, split
//! into `num_mini_batches` (remainder dropped); per mini-batch: KL(old||new)
//! with rsl_rl's formula decides the adaptive learning rate *before* that
//! mini-batch's step; loss = surrogate + 1.0 * clipped value loss - 0.01 *
//! entropy; one Adam (PyTorch formula) over all parameters, after clipping
//! the global gradient norm to 1.0. Initialization as `nn.Linear`'s default.
//! Not included: empirical observation normalization (off by default in
//! rsl_rl; the model file's observation scales play that role here),
//! recurrent policies, RND, symmetry augmentation.
//!
//! One deliberate refinement: when the environment reports the observation
//! of the state a time-out cut the episode in ([`StepOut::terminal_obs`]),
//! the bootstrap uses V of *that* state; rsl_rl uses V of the step's start
//! state. Without it, this crate does what rsl_rl does.
//!
//! ## Matmuls: `gemm` (feature x86-v4)
//!
//! Measured on this machine (2 shared vCPUs, other engineers' builds
//! running, load ~2-5, so +-30%): the fwd+bwd matmuls of a 49-256-128-64-12
//! network at batch 4096, 1 thread: `gemm` 0.19 p50 14.0-14.4 ms (22.9 ms
//! at load 5), `matrixmultiply` 0.3.11 (its AVX-512 kernels) 16.4-18.3 ms
//! (25.0). On 2 threads `gemm` reached p10 7.9 ms when a core was free;
//! `matrixmultiply`'s threading never helped (16.9-29 ms). A whole step,
//! `cargo run -p scoop-ppo --release --example step_bench -- 4096 30 1`:
//! MLP fwd+bwd+clip+Adam p50 16.6-20.1 ms with `gemm`, 21.5 ms with
//! `matrixmultiply`; one PPO mini-batch step (actor and critic through the
//! loss) 35-40 ms. `gemm` is ~15% faster on one thread and scales with a
//! second, which pays for its longer first build (~1 min here without its
//! f16 part). Its API is raw pointers; the private `matmul` module wraps it
//! behind bounds-checked strided views, so every transpose is still free.
//!
//! Threads: [`PpoConfig::num_threads`] (default 1) goes to gemm's rayon
//! split. With the simulator's worlds idle during the update, 2 helps on an
//! otherwise idle machine; with other work on the cores it did not. gemm
//! splits output tiles, never a sum, so the bits do not depend on it
//! (tested).
//!
//! ## Determinism
//!
//! One random stream ([`rand::rngs::Xoshiro256PlusPlus`], serializable)
//! drives initialization, action noise and shuffles in a fixed order; all
//! reductions run in a fixed order; matmul threads never split a sum. Given
//! the seed and an environment that is itself deterministic, training is
//! bit-reproducible, and a checkpoint restores every bit that influences the
//! next iteration.

#![warn(missing_docs)]

pub mod actor_critic;
pub mod adam;
pub mod checkpoint;
pub mod config;
pub mod env;
pub mod loss;
mod matmul;
pub mod mlp;
pub mod point_mass;
pub mod regression;
pub mod state;
pub mod storage;
pub mod trainer;

pub use config::{PpoConfig, Schedule};
pub use env::{EpisodeEnd, StepOut, VecEnv};
pub use state::TrainerState;
pub use trainer::{Imitation, IterationStats, SavedRun, Trainer, TrainerError};
