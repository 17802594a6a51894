//! `scoop-sim controller`.

use scoop_toss::controller::recorder::Header;

use super::args::ControllerArgs;

/// Run the controller loop (the same code as `scoop-controller run`,
/// lockstep, event wake-up); `collect` starts it as its own process.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    pub controller: ControllerArgs,
    /// Service name prefix.
    #[arg(long, default_value = "scoop")]
    pub prefix: String,
    /// Flight recording file.
    #[arg(long)]
    pub record: Option<std::path::PathBuf>,
}

/// Runs the subcommand.
pub fn run(a: Args) -> anyhow::Result<()> {
    let Args { controller: ControllerArgs { models, precision, selector }, prefix, record } = a;
    use scoop_toss::controller::realtime::{LoopConfig, Sync, Wake};
    let cfg = scoop_toss::controller::ControllerConfig { selector, ..Default::default() };
    let (mut controller, hashes, _) = scoop_toss::controller::load(std::path::Path::new(&models), precision, cfg)?;
    let lc = LoopConfig {
        names: scoop_toss::messages::ServiceNames::new(&prefix),
        node_name: "scoop-sim-controller".into(),
        sync: Sync::Lockstep,
        wake: Wake::Event,
        record: record.map(|p| {
            let header = Header::new(cfg.recording_mode_name(), cfg.auto_start, hashes, precision.name());
            (p, header)
        }),
        max_ticks: None,
        telemetry_every: 10,
        print_every: 0,
        on_tick: None,
    };
    scoop_toss::controller::realtime::run(&mut controller, &lc)?;
    Ok(())
}
