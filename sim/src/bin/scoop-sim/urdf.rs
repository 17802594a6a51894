//! `scoop-sim urdf`.

/// Write the URDF generated from the model.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Output path.
    #[arg(long, default_value = "sim/assets/go1_scoop.urdf")]
    pub out: String,
}

/// Runs the subcommand.
pub fn run(a: Args) -> anyhow::Result<()> {
    let Args { out } = a;
    std::fs::write(&out, scoop_sim::physics::urdf::to_urdf()).map_err(scoop_sim::Error::io(&out))?;
    println!("wrote {out}");
    Ok(())
}
