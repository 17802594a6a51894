//! The Scoop-and-Toss simulator: a Go1-class quadruped with a scoop on its
//! front-right calf and a tray on its back, in rapier3d 0.36.
//!
//! Every robot number (joint order, default pose, gains, limits, rates, link
//! lengths, scoop and tray geometry) and the observation builder come from
//! the runtime crate `scoop_toss`; this crate adds only masses, collision
//! primitives, materials and solver settings ([`model`]).
//!
//! - [`world::World`]: one world, 50 Hz policy step = 4 x 200 Hz physics
//!   substeps with PD torques we compute (impulse joints).
//! - [`vec_env::VecEnv`]: N worlds stepped in parallel, deterministic.
//! - [`dynamics`]: changes from the nominal world (friction, mass, motor
//!   strength, latency, sensor noise, pushes) and domain randomisation.
//! - [`metrics`]: the paper's approach/scoop/toss/load criteria, falls.
//! - [`render`]: records episodes and renders them to an animated GIF.
//! - [`urdf`]: the URDF generated from the same numbers.
//! - [`tasks`], [`rl`]: the training tasks (the approach reward in
//!   [`tasks::approach`]) as `scoop_ppo` environments; [`train`]: the PPO
//!   runs, checkpoints, export and model card; [`eval`]: expert evaluation.

#![warn(missing_docs)]

pub mod build;
pub mod config;
pub mod dynamics;
pub mod eval;
pub mod eval_meta;
pub mod eval_scoop_toss;
pub mod imitation;
pub mod mcap_export;
pub mod metrics;
pub mod model;
pub mod objects;
pub use scoop_toss::plot;
pub mod render;
pub mod rl;
pub mod scripted;
pub mod serve;
pub mod sti;
pub mod tasks;
pub mod train;
pub mod urdf;
pub mod vec_env;
pub mod world;

pub use config::{EpisodeConfig, Placement, SceneConfig};
pub use objects::ObjectKind;
pub use vec_env::VecEnv;
pub use world::{DoneReason, RobotSnapshot, Snapshot, StartKind, StepInfo, World};

/// The model file at `path` packed for `role` in `precision` (bf16 rounds
/// an f32 file); the error names the file.
pub fn load_network(
    path: impl AsRef<std::path::Path>,
    role: scoop_toss::model::Role,
    precision: scoop_toss::policy::Precision,
) -> Result<scoop_toss::policy::PolicyNetwork, String> {
    let path = path.as_ref();
    let model = scoop_toss::model::Model::load(path).map_err(|e| format!("{}: {e}", path.display()))?;
    scoop_toss::policy::PolicyNetwork::with_precision(&model, role, precision)
        .map_err(|e| format!("{}: {e}", path.display()))
}
