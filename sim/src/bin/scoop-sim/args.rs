//! What several subcommands share: the episode lines.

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
