//! The training log: one CSV row per iteration, its summary and the
//! learning-curve plots.

use std::path::Path;

use scoop_ppo::IterationStats;

use crate::tasks::counts::EpisodeCounts;

/// The CSV's header: [`ProgressRow`]'s field names, in order (a test
/// checks they agree).
pub const CSV_HEADER: &str = "iteration,env_steps,wall_s,steps_per_s,collect_s,update_s,mean_reward,mean_episode_return,mean_episode_length,episodes,success_rate,fall_rate,timeout_rate,mean_success_time_s,target_radius,value_loss,surrogate_loss,entropy,kl,learning_rate,action_std,grad_norm,scoop_rate,load_rate,loaded_per_episode,scoop_toss_share,curriculum_level,load_time_limit_s,demo_first_state,ground_episodes,load_rate_ground,fall_rate_ground,load_rate_in_scoop,load_rate_demo,load_rate_sti,load_rate_by_demo_state";

fn some(x: Option<f32>) -> Option<f64> {
    x.map(f64::from)
}

/// One row of `progress.csv`: one PPO iteration. The field names are the
/// CSV's columns, in order; a column an older run's file lacks reads as
/// its default (empty for the optional ones).
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct ProgressRow {
    /// Iteration number (1 for the first).
    pub iteration: u64,
    /// Environment steps so far.
    pub env_steps: u64,
    /// Training wall time so far, over all sessions, s (0.1 s).
    pub wall_s: f64,
    /// Steps per second of this iteration (whole steps).
    pub steps_per_s: f64,
    /// Collection time of this iteration, s (ms).
    pub collect_s: f64,
    /// Update time of this iteration, s (ms).
    pub update_s: f64,
    /// Mean raw reward per step.
    pub mean_reward: f32,
    /// Mean return of the episodes that ended.
    pub mean_episode_return: Option<f32>,
    /// Their mean length, steps.
    pub mean_episode_length: Option<f32>,
    /// Episodes that ended.
    pub episodes: u64,
    /// Of them: successes, falls, time-outs.
    pub success_rate: Option<f32>,
    /// Fraction that fell.
    pub fall_rate: Option<f32>,
    /// Fraction cut by a time limit.
    pub timeout_rate: Option<f32>,
    /// Mean time to success, s.
    pub mean_success_time_s: Option<f32>,
    /// The curriculum's placement radius, m.
    pub target_radius: f32,
    /// PPO's value loss.
    pub value_loss: f32,
    /// PPO's surrogate loss.
    pub surrogate_loss: f32,
    /// Policy entropy.
    pub entropy: f32,
    /// KL divergence of the update.
    pub kl: f32,
    /// The (adaptive) learning rate.
    pub learning_rate: f32,
    /// The action std.
    pub action_std: f32,
    /// Gradient norm before clipping.
    pub grad_norm: f32,
    /// Fraction of episodes that got the cube into the scoop.
    pub scoop_rate: Option<f32>,
    /// Fraction that loaded.
    pub load_rate: Option<f32>,
    /// Objects loaded per episode (meta).
    pub loaded_per_episode: Option<f32>,
    /// Share of steps scoop_toss ran (meta).
    pub scoop_toss_share: Option<f32>,
    /// Curriculum level.
    pub curriculum_level: u32,
    /// Load time limit, s.
    pub load_time_limit_s: f32,
    /// First demonstration state starts draw (backplay).
    pub demo_first_state: Option<usize>,
    /// Episodes that started with the cube on the ground.
    pub ground_episodes: u64,
    /// Their load rate.
    pub load_rate_ground: Option<f32>,
    /// Their fall rate.
    pub fall_rate_ground: Option<f32>,
    /// Load rate of episodes started with the cube in the scoop.
    pub load_rate_in_scoop: Option<f32>,
    /// Load rate of episodes started from a demonstration state.
    pub load_rate_demo: Option<f32>,
    /// Load rate of episodes started from an STI state.
    pub load_rate_sti: Option<f32>,
    /// Per demonstration state: `loads/episodes`, `;`-separated (empty
    /// without demonstration starts).
    pub load_rate_by_demo_state: String,
}

impl ProgressRow {
    /// The row of one iteration.
    pub fn new(s: &IterationStats, steps: u64, wall: f64, c: &EpisodeCounts, p: &crate::tasks::ProgressFields) -> Self {
        let b = &c.by_start;
        let by_demo = if b.demo.iter().all(|t| t.episodes == 0) {
            String::new()
        } else {
            b.demo.iter().map(|t| format!("{}/{}", t.loads, t.episodes)).collect::<Vec<_>>().join(";")
        };
        let round = |x: f64, per: f64| (x * per).round() / per;
        Self {
            iteration: s.iteration,
            env_steps: steps,
            wall_s: round(wall, 10.0),
            steps_per_s: round(f64::from(s.steps_per_s), 1.0),
            collect_s: round(f64::from(s.collect_s), 1000.0),
            update_s: round(f64::from(s.update_s), 1000.0),
            mean_reward: s.mean_reward,
            mean_episode_return: s.mean_episode_return,
            mean_episode_length: s.mean_episode_length,
            episodes: c.episodes,
            success_rate: c.success_rate(),
            fall_rate: c.fall_rate(),
            timeout_rate: (c.episodes > 0).then(|| c.time_outs as f32 / c.episodes as f32),
            mean_success_time_s: c.mean_success_time(),
            target_radius: p.radius,
            value_loss: s.value_loss,
            surrogate_loss: s.surrogate_loss,
            entropy: s.entropy,
            kl: s.kl,
            learning_rate: s.learning_rate,
            action_std: s.action_std,
            grad_norm: s.grad_norm,
            scoop_rate: c.scoop_rate(),
            load_rate: c.load_rate(),
            loaded_per_episode: c.loaded_per_episode(),
            scoop_toss_share: c.scoop_toss_share(),
            curriculum_level: p.level,
            load_time_limit_s: p.load_time_limit,
            demo_first_state: p.demo_first_state,
            ground_episodes: b.ground.episodes,
            load_rate_ground: b.ground.load_rate(),
            fall_rate_ground: b.ground.fall_rate(),
            load_rate_in_scoop: b.in_scoop.load_rate(),
            load_rate_demo: b.demo_all().load_rate(),
            load_rate_sti: b.sti.load_rate(),
            load_rate_by_demo_state: by_demo,
        }
    }

    /// The row with its timing columns zeroed: what a resumed run must
    /// reproduce exactly.
    pub fn learning(&self) -> Self {
        Self { wall_s: 0.0, steps_per_s: 0.0, collect_s: 0.0, update_s: 0.0, ..self.clone() }
    }
}

/// The rows of a `progress.csv` (none when it is missing; a row that does
/// not parse ends the read, as a run cut mid-write leaves one).
pub fn read_progress(path: &Path) -> Vec<ProgressRow> {
    parse_progress(path).map(|(rows, _)| rows).unwrap_or_default()
}

/// The rows of a `progress.csv` up to the first that does not parse, and
/// that row's error if there is one.
fn parse_progress(path: &Path) -> Result<(Vec<ProgressRow>, Option<csv::Error>), csv::Error> {
    // Flexible: the oldest logs have rows written before later columns.
    let mut reader = csv::ReaderBuilder::new().flexible(true).from_path(path)?;
    let mut rows = Vec::new();
    for row in reader.deserialize() {
        match row {
            Ok(r) => rows.push(r),
            Err(e) => return Ok((rows, Some(e))),
        }
    }
    Ok((rows, None))
}

/// Writes `rows` as a `progress.csv` (the header, then one line each).
pub(crate) fn write_progress(path: &Path, rows: &[ProgressRow]) -> crate::Result<()> {
    if rows.is_empty() {
        return std::fs::write(path, format!("{CSV_HEADER}\n")).map_err(crate::Error::io(path));
    }
    let mut w = csv::Writer::from_path(path).map_err(csv_error(path))?;
    for row in rows {
        w.serialize(row).map_err(csv_error(path))?;
    }
    w.flush().map_err(crate::Error::io(path))
}

/// Appends one row to an existing `progress.csv` (no header).
pub(crate) fn append_progress(path: &Path, row: &ProgressRow) -> crate::Result<()> {
    let file = std::fs::OpenOptions::new().append(true).open(path).map_err(crate::Error::io(path))?;
    let mut w = csv::WriterBuilder::new().has_headers(false).from_writer(file);
    w.serialize(row).map_err(csv_error(path))?;
    w.flush().map_err(crate::Error::io(path))
}

fn csv_error(path: &Path) -> impl Fn(csv::Error) -> crate::Error + '_ {
    move |e| crate::Error::Io { path: path.to_path_buf(), source: std::io::Error::other(e) }
}

/// Keeps the CSV rows up to `iteration` (a resumed run rewrites the rows
/// after its checkpoint) and returns the last kept row's wall time.
pub(crate) fn truncate_csv(path: &Path, iteration: u64) -> crate::Result<f64> {
    let (mut rows, bad) = parse_progress(path).map_err(csv_error(path))?;
    // Rewriting keeps only the rows that parse: refuse rather than drop any.
    if let Some(e) = bad {
        return Err(crate::Error::State(format!(
            "{}: row {} does not parse ({e}); not rewriting the log (fix or move it, then resume)",
            path.display(),
            rows.len() + 1
        )));
    }
    rows.retain(|r| r.iteration <= iteration);
    write_progress(path, &rows)?;
    Ok(rows.last().map_or(0.0, |r| r.wall_s))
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
    let mut rows = read_progress(csv);
    rows.retain(|r| r.iteration <= iteration);
    let tail = &rows[rows.len().saturating_sub(20)..];
    let mean = |v: Vec<f64>| (!v.is_empty()).then(|| (v.iter().sum::<f64>() / v.len() as f64) as f32);
    let last = rows.last();
    RunSummary {
        iterations: last.map_or(0, |r| r.iteration),
        env_steps: last.map_or(0, |r| r.env_steps),
        wall_s: last.map_or(0.0, |r| r.wall_s),
        recent_success: mean(tail.iter().filter_map(|r| r.success_rate.map(f64::from)).collect()),
        recent_steps_per_s: mean(tail.iter().map(|r| r.steps_per_s).collect()),
    }
}

/// Writes `<name>`'s learning-curve SVGs from the CSV into `models`.
pub fn write_plots(name: &str, csv: &Path, models: &Path) -> std::io::Result<()> {
    let rows = read_progress(csv);
    let series = |value: fn(&ProgressRow) -> Option<f64>| -> Vec<(f64, f64)> {
        rows.iter().filter_map(|r| Some((r.env_steps as f64 / 1e6, value(r)?))).collect()
    };

    let title = format!("{name}: training episodes");
    let svg = crate::plot::line_chart(
        &title,
        "environment steps (millions)",
        "fraction of episodes",
        &[
            ("success", series(|r| some(r.success_rate))),
            ("fall", series(|r| some(r.fall_rate))),
            ("time-out", series(|r| some(r.timeout_rate))),
            ("scoop", series(|r| some(r.scoop_rate))),
            ("load", series(|r| some(r.load_rate))),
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
    let reach: Vec<(f64, f64)> = series(|r| r.demo_first_state.map(|k| k as f64))
        .into_iter()
        .map(|(x, k)| (x, 1.0 - k / crate::tasks::scripted::DEMO_STATES as f64))
        .collect();
    let ground = series(|r| some(r.load_rate_ground));
    if !reach.is_empty() || !ground.is_empty() {
        let svg = crate::plot::line_chart(
            &format!("{name}: load rate by start (20-iteration means)"),
            "environment steps (millions)",
            "fraction",
            &[
                ("cube on the ground", smooth(ground)),
                ("demonstration states", smooth(series(|r| some(r.load_rate_demo)))),
                ("cube in the scoop", smooth(series(|r| some(r.load_rate_in_scoop)))),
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
        &[("mean reward", series(|r| Some(f64::from(r.mean_reward))))],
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_header_is_the_rows_fields_and_rows_round_trip() {
        let row = ProgressRow {
            iteration: 3,
            env_steps: 36864,
            wall_s: 12.5,
            mean_episode_return: Some(0.25),
            demo_first_state: Some(4),
            load_rate_by_demo_state: "1/2;0/3".into(),
            ..ProgressRow::default()
        };
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("progress.csv");
        write_progress(&path, std::slice::from_ref(&row)).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert_eq!(text.lines().next(), Some(CSV_HEADER));
        append_progress(&path, &ProgressRow { iteration: 4, ..row.clone() }).unwrap();
        let back = read_progress(&path);
        assert_eq!(back.len(), 2);
        assert_eq!(back[0], row);
        assert_eq!(back[1].iteration, 4);
        assert_eq!(truncate_csv(&path, 3).unwrap(), 12.5);
        assert_eq!(read_progress(&path), vec![row]);
        // An older run's file with fewer columns reads, the rest default.
        std::fs::write(&path, "iteration,env_steps,wall_s,success_rate\n7,100,2.5,\n").unwrap();
        let old = read_progress(&path);
        assert_eq!((old[0].iteration, old[0].wall_s, old[0].success_rate, old[0].load_rate), (7, 2.5, None, None));
        assert!(write_progress(&path, &[]).is_ok() && read_progress(&path).is_empty());
        // A row that does not parse stops the read, and a resume's rewrite
        // refuses rather than drop it and what follows.
        let broken = "iteration,env_steps\n1,10\nnot-a-number,20\n3,30\n";
        std::fs::write(&path, broken).unwrap();
        assert_eq!(read_progress(&path).len(), 1);
        let err = truncate_csv(&path, 3).unwrap_err().to_string();
        assert!(err.contains("row 2 does not parse"), "{err}");
        assert_eq!(std::fs::read_to_string(&path).unwrap(), broken);
    }
}
