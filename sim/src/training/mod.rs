//! Training: the tasks as `scoop_ppo` environments over a
//! [`crate::physics::vec_env::VecEnv`] ([`rl`]); the PPO runs with their
//! checkpoints ([`train`]), settings ([`settings`]), log ([`log`]), model
//! files and card ([`card`]); what a task needs to be trained
//! ([`policy_task`]).

pub mod card;
pub mod log;
pub mod policy_task;
pub mod rl;
pub mod settings;
pub mod train;
