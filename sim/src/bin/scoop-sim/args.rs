//! What several subcommands share: the selector and precision arguments
//! and the episode lines.

/// Expert selector on the command line.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum SelectorArg {
    /// The meta-policy network.
    Meta,
    /// The hand-over selector.
    Handover,
}

impl From<SelectorArg> for scoop_toss::controller::Selector {
    fn from(s: SelectorArg) -> Self {
        match s {
            SelectorArg::Meta => scoop_toss::controller::Selector::Meta,
            SelectorArg::Handover => scoop_toss::controller::Selector::Handover,
        }
    }
}

/// Model precision on the command line.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum PrecisionArg {
    /// The f32 files.
    F32,
    /// The int8 files.
    Int8,
    /// The f32 files, weights rounded to bf16 at load.
    Bf16,
}

impl From<PrecisionArg> for scoop_toss::policy::Precision {
    fn from(p: PrecisionArg) -> Self {
        match p {
            PrecisionArg::F32 => scoop_toss::policy::Precision::F32,
            PrecisionArg::Int8 => scoop_toss::policy::Precision::Int8,
            PrecisionArg::Bf16 => scoop_toss::policy::Precision::Bf16,
        }
    }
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
