//! The robot and its world: masses and collision shapes ([`model`],
//! [`build`]), objects, the scene's configuration, one world and many
//! ([`world`], [`vec_env`]), the changes from the nominal world
//! ([`dynamics`]), the paper's criteria ([`metrics`]) and the URDF.

pub mod build;
pub mod config;
pub mod dynamics;
pub mod metrics;
pub mod model;
pub mod objects;
pub mod urdf;
pub mod vec_env;
pub mod world;
