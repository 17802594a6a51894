//! What several subcommands share: the controller's model choice and the
//! episode lines.

use scoop_toss::controller::Selector;
use scoop_toss::policy::Precision;

/// Which models the controller runs and who picks the expert (`collect`
/// passes them on to its `controller` process).
#[derive(Debug, clap::Args)]
pub struct ControllerArgs {
    /// Directory with meta/approach/scoop_toss.{f32,int8}.safetensors.
    #[arg(long, default_value = scoop_toss::SHIPPED_MODELS)]
    pub models: String,
    /// Model precision the controller runs.
    #[arg(long, value_enum, default_value_t = Precision::Int8)]
    pub precision: Precision,
    /// Who picks the expert: the meta-policy network (the paper) or the
    /// hand-over selector (`src/handover.rs`).
    #[arg(long, value_enum, default_value_t = Selector::Meta)]
    pub selector: Selector,
}

/// One line per loaded object, as it happens.
pub fn print_load(episode: u32, n: u32, t: f32) {
    println!("episode {episode}: object {n} loaded at {t:.1} s");
}

/// One line per episode.
pub fn print_episode(r: &scoop_sim::serve::EpisodeReport) {
    let per = if r.loaded > 0 { format!("{:.1} s", r.seconds / r.loaded as f32) } else { "-".into() };
    println!(
        "episode {}: loaded {}/{} objects in {:.1} s (time per object {per}){}, fingerprint {:016x}",
        r.episode,
        r.loaded,
        r.objects,
        r.seconds,
        if r.fell { ", fell" } else { "" },
        r.fingerprint
    );
}
