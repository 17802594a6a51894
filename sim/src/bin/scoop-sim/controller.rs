//! `scoop-sim controller`.

use scoop_toss::controller::Selector;
use scoop_toss::policy::Precision;

/// Run the controller loop (the same code as `scoop-controller run`,
/// lockstep, event wake-up); `collect` starts it as its own process.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Directory with the model files.
    #[arg(long, default_value = scoop_toss::SHIPPED_MODELS)]
    pub models: String,
    /// Model precision.
    #[arg(long, value_enum, default_value_t = Precision::Int8)]
    pub precision: Precision,
    /// Service name prefix.
    #[arg(long, default_value = "scoop")]
    pub prefix: String,
    /// Who picks the expert: the meta-policy network (the paper) or the
    /// hand-over selector (`src/handover.rs`).
    #[arg(long, value_enum, default_value_t = Selector::Meta)]
    pub selector: Selector,
    /// Flight recording file.
    #[arg(long)]
    pub record: Option<std::path::PathBuf>,
}

/// Runs the subcommand.
pub fn run(a: Args) {
    let Args { models, precision, prefix, selector, record } = a;
    use scoop_toss::controller::realtime::{LoopConfig, Sync, Wake};
    let cfg = scoop_toss::controller::ControllerConfig { selector, ..Default::default() };
    let (mut controller, hashes, _) = match scoop_toss::controller::load(std::path::Path::new(&models), precision, cfg)
    {
        Ok(c) => c,
        Err(e) => {
            eprintln!("scoop-sim controller: {e}");
            std::process::exit(1);
        }
    };
    let lc = LoopConfig {
        names: scoop_toss::messages::ServiceNames::new(&prefix),
        node_name: "scoop-sim-controller".into(),
        sync: Sync::Lockstep,
        wake: Wake::Event,
        record: record.map(|p| {
            let p_name = precision.name();
            // As `scoop-controller run` names it (its replay reads it back).
            let mode = match selector {
                scoop_toss::controller::Selector::Handover => "Auto/handover",
                _ => "Auto",
            };
            (p, scoop_toss::controller::recorder::Header::new(mode, cfg.auto_start, hashes, p_name))
        }),
        max_ticks: None,
        telemetry_every: 10,
        print_every: 0,
        on_tick: None,
    };
    if let Err(e) = scoop_toss::controller::realtime::run(&mut controller, &lc) {
        eprintln!("scoop-sim controller: {e}");
        std::process::exit(1);
    }
}
