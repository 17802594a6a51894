//! `scoop-sim collect`.

use super::args::{ControllerArgs, print_episode, print_load};

/// The main job: a controller process paired with the simulator over
/// iceoryx2, collecting cubes scattered within 5 m (the paper's
/// multi-object experiment: 100 s per episode).
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    pub controller: ControllerArgs,
    /// Cubes per episode.
    #[arg(long, default_value_t = 10)]
    pub objects: usize,
    /// Episodes.
    #[arg(long, default_value_t = 3)]
    pub episodes: u32,
    /// Seed of the first episode.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Service name prefix (default: unique per run).
    #[arg(long)]
    pub prefix: Option<String>,
    /// Write the first episode as an animated GIF (side and top view,
    /// real time) to this file.
    #[arg(long)]
    pub gif: Option<std::path::PathBuf>,
    /// The controller writes its flight recording (every tick's inputs
    /// and command) to this file; `scoop-sim mcap` turns it into MCAP.
    #[arg(long)]
    pub record: Option<std::path::PathBuf>,
}

/// Runs the subcommand.
pub fn run(a: Args) -> anyhow::Result<()> {
    let Args {
        controller: ControllerArgs { models, precision, selector },
        objects,
        episodes,
        seed,
        prefix,
        gif,
        record,
    } = a;
    let prefix = prefix.unwrap_or_else(|| format!("scoop-collect/{}", std::process::id()));
    let precision_name = precision.name();
    // Refuse early, with the reason, if the models are not there.
    let cfg = scoop_toss::controller::ControllerConfig::default();
    scoop_toss::controller::load(std::path::Path::new(&models), precision, cfg)?;
    let exe = std::env::current_exe().map_err(|e| anyhow::anyhow!("own executable path: {e}"))?;
    let mut controller = std::process::Command::new(exe)
        .args(["controller", "--models", &models, "--precision", precision_name, "--prefix", &prefix])
        .args(["--selector", selector.name()])
        .args(record.iter().flat_map(|r| [std::ffi::OsStr::new("--record"), r.as_os_str()]))
        .spawn()
        .map_err(|e| anyhow::anyhow!("starting the controller process: {e}"))?;
    println!("controller process {} paired with the simulator on {prefix}/robot/*", controller.id());
    let serve = scoop_sim::serve::ServeConfig {
        prefix: prefix.clone(),
        scene: scoop_sim::physics::config::collect_scene(objects),
        seed,
        episodes,
        clock: scoop_sim::serve::Clock::Lockstep,
        give_up_after: std::time::Duration::from_secs(30),
        verbose: false,
        gif: gif.clone(),
    };
    let result = scoop_sim::serve::serve(&serve, print_load, print_episode);
    if let (Some(g), Ok(_)) = (&gif, &result) {
        println!("wrote {} (episode 0)", g.display());
    }
    // SIGTERM: the controller leaves its loop and exits cleanly.
    // SAFETY: kill(2) on our own child process.
    unsafe { libc::kill(controller.id() as i32, libc::SIGTERM) };
    let _ = controller.wait();
    let reports = result?;
    let n = reports.len().max(1) as f32;
    let loaded: u32 = reports.iter().map(|r| r.loaded).sum();
    let secs: f32 = reports.iter().map(|r| r.seconds).sum();
    println!(
        "mean loaded objects {:.2} per episode, time per object {}",
        loaded as f32 / n,
        if loaded > 0 { format!("{:.1} s", secs / loaded as f32) } else { "-".into() }
    );
    Ok(())
}
