//! `scoop-sim serve`.

use super::args::{print_episode, print_load};

/// The simulator as the robot side of the iceoryx2 link (pair it with
/// `scoop-controller run`).
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Service name prefix.
    #[arg(long, default_value = "scoop")]
    pub prefix: String,
    /// Cubes per episode (the multi-object scene).
    #[arg(long, default_value_t = 10)]
    pub objects: usize,
    /// Episodes.
    #[arg(long, default_value_t = 1)]
    pub episodes: u32,
    /// Seed of the first episode.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Step every 20 ms of wall time instead of waiting for each command.
    #[arg(long)]
    pub realtime: bool,
    /// Give up after this many seconds without a controller.
    #[arg(long, default_value_t = 60.0)]
    pub give_up_after: f32,
}

/// Runs the subcommand.
pub fn run(a: Args) -> anyhow::Result<()> {
    let Args { prefix, objects, episodes, seed, realtime, give_up_after } = a;
    let serve = scoop_sim::serve::ServeConfig {
        prefix,
        scene: scoop_sim::physics::config::collect_scene(objects),
        seed,
        episodes,
        clock: if realtime { scoop_sim::serve::Clock::RealTime } else { scoop_sim::serve::Clock::Lockstep },
        give_up_after: std::time::Duration::from_secs_f32(give_up_after),
        verbose: true,
        gif: None,
    };
    scoop_sim::serve::serve(&serve, print_load, print_episode)?;
    Ok(())
}
