//! Training: the tasks as `scoop_ppo` environments over a
//! [`crate::physics::vec_env::VecEnv`] ([`rl`]), and the PPO runs with their
//! checkpoints, logs, export and model card ([`train`]).

pub mod rl;
pub mod train;
