//! The training log: one CSV row per iteration, its summary and the
//! learning-curve plots.

use std::path::Path;

use scoop_ppo::IterationStats;

use crate::tasks::counts::EpisodeCounts;

/// CSV columns.
pub const CSV_HEADER: &str = "iteration,env_steps,wall_s,steps_per_s,collect_s,update_s,mean_reward,mean_episode_return,mean_episode_length,episodes,success_rate,fall_rate,timeout_rate,mean_success_time_s,target_radius,value_loss,surrogate_loss,entropy,kl,learning_rate,action_std,grad_norm,scoop_rate,load_rate,loaded_per_episode,scoop_toss_share,curriculum_level,load_time_limit_s,demo_first_state,ground_episodes,load_rate_ground,fall_rate_ground,load_rate_in_scoop,load_rate_demo,load_rate_sti,load_rate_by_demo_state";

pub(crate) fn opt(v: Option<f32>) -> String {
    v.map_or(String::new(), |x| format!("{x}"))
}

pub(crate) fn csv_row(
    s: &IterationStats,
    steps: u64,
    wall: f64,
    c: &EpisodeCounts,
    p: &crate::tasks::ProgressFields,
) -> String {
    let timeouts = (c.episodes > 0).then(|| c.time_outs as f32 / c.episodes as f32);
    let b = &c.by_start;
    // Per demonstration state: "loads/episodes", ';'-separated (one CSV cell).
    let by_demo = b.demo.iter().map(|t| format!("{}/{}", t.loads, t.episodes)).collect::<Vec<_>>().join(";");
    let by_demo = if b.demo.iter().all(|t| t.episodes == 0) { String::new() } else { by_demo };
    format!(
        "{},{steps},{wall:.1},{:.0},{:.3},{:.3},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
        s.iteration,
        s.steps_per_s,
        s.collect_s,
        s.update_s,
        s.mean_reward,
        opt(s.mean_episode_return),
        opt(s.mean_episode_length),
        c.episodes,
        opt(c.success_rate()),
        opt(c.fall_rate()),
        opt(timeouts),
        opt(c.mean_success_time()),
        p.radius,
        s.value_loss,
        s.surrogate_loss,
        s.entropy,
        s.kl,
        s.learning_rate,
        s.action_std,
        s.grad_norm,
        opt(c.scoop_rate()),
        opt(c.load_rate()),
        opt(c.loaded_per_episode()),
        opt(c.scoop_toss_share()),
        p.level,
        p.load_time_limit,
        p.demo_first_state.map_or(String::new(), |k| k.to_string()),
        b.ground.episodes,
        opt(b.ground.load_rate()),
        opt(b.ground.fall_rate()),
        opt(b.in_scoop.load_rate()),
        opt(b.demo_all().load_rate()),
        opt(b.sti.load_rate()),
        by_demo
    )
}

/// The CSV's rows as (header -> column index, rows of fields).
pub fn read_csv(path: &Path) -> Vec<Vec<String>> {
    std::fs::read_to_string(path)
        .map(|s| {
            s.lines().skip(1).filter(|l| !l.is_empty()).map(|l| l.split(',').map(str::to_owned).collect()).collect()
        })
        .unwrap_or_default()
}

pub(crate) fn col(name: &str) -> usize {
    CSV_HEADER.split(',').position(|c| c == name).expect("known column")
}

/// Keeps the CSV rows up to `iteration` (a resumed run rewrites the rows
/// after its checkpoint) and returns the last kept row's wall time.
pub(crate) fn truncate_csv(path: &Path, iteration: u64) -> std::io::Result<f64> {
    let rows = read_csv(path);
    let keep: Vec<&Vec<String>> = rows.iter().filter(|r| r[0].parse::<u64>().is_ok_and(|i| i <= iteration)).collect();
    let mut out = String::from(CSV_HEADER);
    out.push('\n');
    for r in &keep {
        out.push_str(&r.join(","));
        out.push('\n');
    }
    std::fs::write(path, out)?;
    Ok(keep.last().and_then(|r| r[col("wall_s")].parse().ok()).unwrap_or(0.0))
}

/// Summary of a run for provenance and the card.
#[derive(Clone, Debug)]
pub struct RunSummary {
    /// Iterations done.
    pub iterations: u64,
    /// Environment steps.
    pub env_steps: u64,
    /// Training wall time, s (over all sessions).
    pub wall_s: f64,
    /// Success rate of the last iterations' training episodes.
    pub recent_success: Option<f32>,
    /// Mean training steps/s over the last iterations.
    pub recent_steps_per_s: Option<f32>,
}

/// Summary from the CSV (last 20 rows for the recent numbers).
pub fn summarize(csv: &Path) -> RunSummary {
    summarize_upto(csv, u64::MAX)
}

/// Summary from the CSV rows up to `iteration` (a checkpoint's).
pub fn summarize_upto(csv: &Path, iteration: u64) -> RunSummary {
    let mut rows = read_csv(csv);
    rows.retain(|r| r[0].parse::<u64>().is_ok_and(|i| i <= iteration));
    let last = rows.last();
    let get = |r: &Vec<String>, c: &str| r.get(col(c)).and_then(|v| v.parse::<f64>().ok());
    let tail = &rows[rows.len().saturating_sub(20)..];
    let mean = |c: &str| {
        let v: Vec<f64> = tail.iter().filter_map(|r| get(r, c)).collect();
        (!v.is_empty()).then(|| (v.iter().sum::<f64>() / v.len() as f64) as f32)
    };
    RunSummary {
        iterations: last.and_then(|r| get(r, "iteration")).unwrap_or(0.0) as u64,
        env_steps: last.and_then(|r| get(r, "env_steps")).unwrap_or(0.0) as u64,
        wall_s: last.and_then(|r| get(r, "wall_s")).unwrap_or(0.0),
        recent_success: mean("success_rate"),
        recent_steps_per_s: mean("steps_per_s"),
    }
}

/// Writes `<name>`'s learning-curve SVGs from the CSV into `models`.
pub fn write_plots(name: &str, csv: &Path, models: &Path) -> std::io::Result<()> {
    let rows = read_csv(csv);
    let series = |c: &str| -> Vec<(f64, f64)> {
        rows.iter()
            .filter_map(|r| Some((r[col("env_steps")].parse::<f64>().ok()? / 1e6, r.get(col(c))?.parse::<f64>().ok()?)))
            .collect()
    };
    let title = format!("{name}: training episodes");
    let svg = crate::plot::line_chart(
        &title,
        "environment steps (millions)",
        "fraction of episodes",
        &[
            ("success", series("success_rate")),
            ("fall", series("fall_rate")),
            ("time-out", series("timeout_rate")),
            ("scoop", series("scoop_rate")),
            ("load", series("load_rate")),
        ],
    );
    std::fs::write(models.join(format!("{name}_learning_curve.svg")), svg)?;
    // Where the episodes started: load rate by start kind and how far back
    // the demonstration's starts reach (20-iteration moving means).
    let smooth = |v: Vec<(f64, f64)>| -> Vec<(f64, f64)> {
        (0..v.len())
            .map(|i| {
                let w = &v[i.saturating_sub(19)..=i];
                (v[i].0, w.iter().map(|p| p.1).sum::<f64>() / w.len() as f64)
            })
            .collect()
    };
    let reach: Vec<(f64, f64)> = series("demo_first_state")
        .into_iter()
        .map(|(x, k)| (x, 1.0 - k / crate::tasks::scripted::DEMO_STATES as f64))
        .collect();
    let ground = series("load_rate_ground");
    if !reach.is_empty() || !ground.is_empty() {
        let svg = crate::plot::line_chart(
            &format!("{name}: load rate by start (20-iteration means)"),
            "environment steps (millions)",
            "fraction",
            &[
                ("cube on the ground", smooth(ground)),
                ("demonstration states", smooth(series("load_rate_demo"))),
                ("cube in the scoop", smooth(series("load_rate_in_scoop"))),
                ("demonstration reached back (1 = all)", reach),
            ],
        );
        std::fs::write(models.join(format!("{name}_starts.svg")), svg)?;
    }
    let title = format!("{name}: mean reward per step");
    let svg = crate::plot::line_chart(
        &title,
        "environment steps (millions)",
        "reward",
        &[("mean reward", series("mean_reward"))],
    );
    std::fs::write(models.join(format!("{name}_reward.svg")), svg)
}

/// The "N iterations, M env steps" part of a provenance string.
pub fn trained_for(provenance: &str) -> String {
    provenance
        .split(';')
        .find(|p| p.contains("iterations,") && p.contains("env steps"))
        .map_or_else(|| "unknown".into(), |p| p.trim().to_string())
}
