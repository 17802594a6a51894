//! The Scoop-and-Toss simulator: a Go1-class quadruped with a scoop on its
//! front-right calf and a tray on its back, in rapier3d 0.36.
//!
//! Every robot number (joint order, default pose, gains, limits, rates, link
//! lengths, scoop and tray geometry) and the observation builder come from
//! the runtime crate `scoop_toss`; this crate adds only masses, collision
//! primitives, materials and solver settings ([`model`]).
//!
//! - [`physics`]: the robot and its world. [`physics::world::World`]: one
//!   world, 50 Hz policy step = 4 x 200 Hz physics substeps with PD
//!   torques we compute (impulse joints); [`physics::vec_env::VecEnv`]: N
//!   worlds stepped in parallel, deterministic; [`physics::dynamics`]:
//!   changes from the nominal world and domain randomisation;
//!   [`physics::metrics`]: the paper's approach/scoop/toss/load criteria,
//!   falls; [`physics::urdf`]: the URDF generated from the same numbers.
//! - [`tasks`]: the paper's tasks, each owning its reward, curriculum and
//!   terminations (the approach reward in [`tasks::approach`]), and the
//!   scoop_toss task's scripted scoop and toss motions ([`tasks::scripted`]).
//! - [`starts`]: start states made from policies' rollouts: STI buffers
//!   (the other expert's states), demonstrations to imitate.
//! - [`training`]: the tasks as `scoop_ppo` environments
//!   ([`training::rl`]) and the PPO runs, checkpoints, export and model
//!   card ([`training::train`]).
//! - [`evaluation`]: `scoop-sim eval`, one module per task.
//! - [`serve`]: the simulator paired with the controller over iceoryx2;
//!   [`render`]: episodes as animated GIFs; [`mcap_export`]: recordings as
//!   MCAP.
//!
//! The runtime crate and the paper's task share a name: `scoop_toss` is the
//! crate, [`tasks::scoop_toss`] the task. Inside the task module (and the
//! modules beside it that import it) the crate is written `::scoop_toss`, so
//! a path never means the other one. Renaming either was the dearer fix: the
//! crate name is the product's, and the task keeps the paper's word.

#![warn(missing_docs)]

pub mod error;
pub mod evaluation;
pub mod mcap_export;
pub mod physics;
pub use scoop_toss::plot;
pub mod render;
pub mod serve;
pub mod starts;
pub mod tasks;
pub mod training;

pub use error::{Error, Result};
pub use physics::config::{EpisodeConfig, Placement, SceneConfig};
pub use physics::objects::ObjectKind;
pub use physics::vec_env::VecEnv;
pub use physics::world::{DoneReason, RobotSnapshot, Snapshot, StartKind, StepInfo, World};

/// The model file at `path` packed for `role` in `precision` (bf16 rounds
/// an f32 file); the error names the file.
pub fn load_network(
    path: impl AsRef<std::path::Path>,
    role: scoop_toss::model::Role,
    precision: scoop_toss::policy::Precision,
) -> crate::Result<scoop_toss::policy::PolicyNetwork> {
    let path = path.as_ref();
    let model = scoop_toss::model::Model::load(path).map_err(crate::Error::model_file("", path))?;
    scoop_toss::policy::PolicyNetwork::with_precision(&model, role, precision)
        .map_err(crate::Error::model(path.display()))
}
