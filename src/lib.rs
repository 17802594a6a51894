//! # scoop-toss
//!
//! Onboard runtime for the Scoop-and-Toss quadruped: a Go1-class robot with a
//! passive scoop on its front-right calf and a tray on its back, driven by two
//! expert policies (approach, scoop_toss) and a meta-policy that picks one of
//! them every 20 ms.
//!
//! - [`robot`]: the contract (joint order, default pose, gains, limits, rates,
//!   scoop and tray geometry) shared by controller and simulator.
//! - [`kinematics`]: forward kinematics of the legs and the scoop centre.
//! - [`observation`]: the 49-float observation layout and its builder.
//! - [`mlp`]: allocation-free f32 and int8 MLP kernels (AVX-512 / VNNI /
//!   AVX2 / portable, chosen at run time).
//! - [`model`]: self-describing safetensors model files, rsl_rl import.
//! - [`policy`]: the hierarchy: meta-policy picks approach or scoop_toss.
//! - [`quantize`]: int8 model files from f32 ones, and the output error it
//!   costs, measured through the policy's kernels.
//! - [`messages`]: the iceoryx2 payloads between robot side and controller.
//! - [`ipc`]: the iceoryx2 ports of both sides.
//! - [`controller`]: the deterministic tick, its safety state machine,
//!   telemetry and the flight recorder.
//! - [`plot`]: small SVG charts (learning curves, latency histograms).

#![warn(missing_docs)]

pub mod controller;
pub mod expert;
pub mod handover;
pub mod ipc;
pub mod kinematics;
pub mod messages;
pub mod mlp;
pub mod model;
pub mod observation;
#[cfg(feature = "plot")]
pub mod plot;
pub mod policy;
pub mod quantize;
pub mod robot;

/// The model directory the main job and the controller load by default
/// (relative to the repository root): the set that collects (the
/// experts, the walk network, the meta-policy cloned from the hand-over
/// selector; `models/README.md`). `models/` itself holds the first
/// trained experts and meta with their cards.
pub const SHIPPED_MODELS: &str = "models/handover";
