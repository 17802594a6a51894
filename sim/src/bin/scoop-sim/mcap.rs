//! `scoop-sim mcap`.

/// Convert a flight recording (`collect --record`, `scoop-controller run
/// --record`) into an MCAP file for Foxglove or any MCAP reader.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The flight recording.
    pub recording: std::path::PathBuf,
    /// The MCAP file to write.
    pub out: std::path::PathBuf,
}

/// Runs the subcommand.
pub fn run(a: Args) -> anyhow::Result<()> {
    let Args { recording, out } = a;
    let x = scoop_sim::mcap_export::export(&recording, &out)?;
    println!(
        "wrote {} ({} ticks, {} messages on {:?})",
        out.display(),
        x.ticks,
        x.messages,
        scoop_sim::mcap_export::TOPICS
    );
    Ok(())
}
