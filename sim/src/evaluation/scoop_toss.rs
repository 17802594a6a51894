//! `scoop-sim eval scoop_toss`: the paper's single-object evaluation of
//! `pi_scoop_toss` (section 4.2). Table 1: the cube in each of eight 45°
//! sectors (0-45, 45-90, ... counter-clockwise from the heading), sampled
//! within 1.5 m of the scoop; Table 2: each object type within the frontal
//! ±135°. Per trial, within 20 s (an episode also ends at a fall or once the
//! object has stayed in the tray for 5 s), the stages:
//!
//! - approach: scoop centre within 10 cm of the object centre;
//! - scoop: contact force between the scoop floor and the object;
//! - toss: object centre above the tray centre;
//! - load: object centre inside the tray's interior volume;
//! - toss height: the object's highest centre height, averaged over loaded
//!   trials (S) and over tossed-but-not-loaded trials (F).
//!
//! The policies run through `scoop_toss::policy::PolicyNetwork` (the
//! runtime's kernels), f32 and int8 side by side.

use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};
use rayon::prelude::*;
use scoop_toss::model::{Model, Role};
use scoop_toss::policy::PolicyNetwork;
use scoop_toss::robot::NUM_JOINTS;

use crate::physics::config::{EpisodeConfig, Placement, SceneConfig};
use crate::physics::objects::ObjectKind;
use crate::physics::world::{World, default_scoop_tip_in_base};

/// Trial time limit, s (paper: 20).
pub const TRIAL_TIME: f32 = 20.0;

/// Objects are sampled within this distance of the scoop, m (paper: 1.5).
pub const TRIAL_RADIUS: f32 = 1.5;

/// The paper's eight sectors, degrees counter-clockwise from the heading.
pub const SECTORS: [(f32, f32); 8] = [
    (0.0, 45.0),
    (45.0, 90.0),
    (90.0, 135.0),
    (135.0, 180.0),
    (180.0, 225.0),
    (225.0, 270.0),
    (270.0, 315.0),
    (315.0, 360.0),
];

/// One trial's setup.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Trial {
    /// The object.
    pub kind: ObjectKind,
    /// Direction of the object from the scoop point, degrees in [0, 360).
    pub angle_deg: f32,
    /// Object centre, world frame (the robot starts at the origin facing +x).
    pub position: [f32; 3],
    /// Seed of the world.
    pub seed: u64,
}

/// What one trial achieved within the time limit.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StageResult {
    /// Approach success.
    pub approach: bool,
    /// Scoop success.
    pub scoop: bool,
    /// Toss success.
    pub toss: bool,
    /// Load success.
    pub load: bool,
    /// Highest object centre height, m.
    pub toss_height: f32,
    /// The robot fell.
    pub fell: bool,
}

/// The point trials are sampled around: 5 cm in front of the scoop tip of
/// the default-pose robot at the origin (the training curriculum's centre).
pub fn scoop_point() -> [f32; 2] {
    let tip = default_scoop_tip_in_base();
    [tip[0] + 0.05, tip[1]]
}

/// `n` trials of `kind` with directions uniform in `sector` (degrees) and
/// distances uniform by area within [`TRIAL_RADIUS`] of [`scoop_point`],
/// never under the robot's footprint.
pub fn sample_trials(kind: ObjectKind, sector: (f32, f32), n: usize, seed: u64) -> Vec<Trial> {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let c = scoop_point();
    let z = kind.rest_height() + 0.001;
    (0..n)
        .map(|k| {
            loop {
                let a: f32 = rng.random_range(sector.0..sector.1);
                let r = TRIAL_RADIUS * rng.random_range(0.0f32..1.0).sqrt();
                let (x, y) = (c[0] + r * a.to_radians().cos(), c[1] + r * a.to_radians().sin());
                if !(x.abs() < 0.3 && y.abs() < 0.2) {
                    break Trial { kind, angle_deg: a, position: [x, y, z], seed: seed.wrapping_add(k as u64) };
                }
            }
        })
        .collect()
}

/// Runs one trial with `net` acting every step.
pub fn run_trial(net: &mut PolicyNetwork, trial: &Trial) -> StageResult {
    let cfg = SceneConfig {
        objects: vec![trial.kind],
        placement: Placement::Fixed(vec![trial.position]),
        episode: EpisodeConfig {
            load_time_limit: TRIAL_TIME,
            retain: 5.0,
            timeout: TRIAL_TIME,
            terminate_on_fall: true,
            down_limit: f32::INFINITY,
        },
        ..SceneConfig::default()
    };
    let mut w = World::new(cfg, trial.seed);
    let mut info = w.reset(trial.seed);
    let mut action = [0.0f32; NUM_JOINTS];
    while info.done.is_none() {
        net.run(&info.observation, &mut action);
        info = w.step(&action);
    }
    let m = info.metrics;
    StageResult {
        approach: m.approach.is_some(),
        scoop: m.scoop.is_some(),
        toss: m.toss.is_some(),
        load: m.load.is_some(),
        toss_height: m.toss_height,
        fell: m.fell,
    }
}

/// Runs every trial (in parallel) with `model`.
pub fn run_trials(model: &Model, trials: &[Trial]) -> crate::Result<Vec<StageResult>> {
    let net = PolicyNetwork::new(model, Role::ScoopToss).map_err(crate::Error::model("the scoop_toss model"))?;
    Ok(trials.par_iter().map_init(|| net.clone(), run_trial).collect())
}

/// Stage rates and heights of a set of trials.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Stages {
    /// Trials.
    pub n: usize,
    /// Approach, scoop, toss, load successes.
    pub counts: [usize; 4],
    /// Falls.
    pub falls: usize,
    /// Mean toss height of the loaded trials, m.
    pub height_success: Option<f32>,
    /// Mean toss height of the trials tossed but not loaded, m.
    pub height_failure: Option<f32>,
}

impl Stages {
    /// Aggregates `results`.
    pub fn of<'a>(results: impl IntoIterator<Item = &'a StageResult>) -> Self {
        let mut s = Stages::default();
        let (mut hs, mut hf) = (Vec::new(), Vec::new());
        for r in results {
            s.n += 1;
            for (c, ok) in s.counts.iter_mut().zip([r.approach, r.scoop, r.toss, r.load]) {
                *c += ok as usize;
            }
            s.falls += r.fell as usize;
            if r.load {
                hs.push(r.toss_height);
            } else if r.toss {
                hf.push(r.toss_height);
            }
        }
        let mean = |v: &[f32]| (!v.is_empty()).then(|| v.iter().sum::<f32>() / v.len() as f32);
        s.height_success = mean(&hs);
        s.height_failure = mean(&hf);
        s
    }

    /// Rate of stage `k` (0 approach .. 3 load).
    pub fn rate(&self, k: usize) -> f64 {
        if self.n == 0 { 0.0 } else { self.counts[k] as f64 / self.n as f64 }
    }

    /// The table cells: four rates in %, heights S / F, falls.
    pub fn cells(&self) -> String {
        let h = |v: Option<f32>| v.map_or("-".into(), |x| format!("{x:.2}"));
        format!(
            "{:.0} | {:.0} | {:.0} | {:.0} | {} / {} | {}",
            100.0 * self.rate(0),
            100.0 * self.rate(1),
            100.0 * self.rate(2),
            100.0 * self.rate(3),
            h(self.height_success),
            h(self.height_failure),
            self.falls
        )
    }
}

/// Table header for rows of [`Stages::cells`].
pub const STAGE_HEADER: &str = "Approach (%) | Scoop (%) | Toss (%) | Load (%) | Height S/F (m) | falls";

/// A markdown table: one row per (label, f32 stages, int8 stages).
pub fn stage_table(first: &str, rows: &[(String, Stages, Stages)]) -> String {
    let mut s = format!(
        "| {first} | n | f32 {} | int8 {} |\n|---|---|{}\n",
        STAGE_HEADER.replace(" | ", " | f32 "),
        STAGE_HEADER.replace(" | ", " | int8 "),
        "---|".repeat(12)
    );
    for (label, a, b) in rows {
        s.push_str(&format!("| {label} | {} | {} | {} |\n", a.n, a.cells(), b.cells()));
    }
    s
}

/// Sector label `0-45`.
fn sector_label(s: (f32, f32)) -> String {
    format!("{:.0}-{:.0}", s.0, s.1)
}

/// Runs `scoop-sim eval scoop_toss`: prints Tables 1 and 2, writes
/// `scoop_toss_eval.md`, `scoop_toss_eval_sectors.svg` and updates the card.
pub fn run_eval(cli: &crate::evaluation::EvalCli, mf: &Model, mq: &Model) -> crate::Result<()> {
    let t0 = std::time::Instant::now();
    let bar =
        indicatif::ProgressBar::new((SECTORS.len() * cli.per_sector + ObjectKind::ALL.len() * cli.per_object) as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:30} {pos}/{len} trial sets {elapsed_precise}").expect("template"),
    );
    let mut by_sector = Vec::new();
    let (mut all_f, mut all_q) = (Vec::new(), Vec::new());
    for (k, &sector) in SECTORS.iter().enumerate() {
        let trials = sample_trials(ObjectKind::Cube, sector, cli.per_sector, cli.seed.wrapping_add(1000 * k as u64));
        let (a, b) = (run_trials(mf, &trials)?, run_trials(mq, &trials)?);
        by_sector.push((sector_label(sector), Stages::of(&a), Stages::of(&b)));
        all_f.extend(a);
        all_q.extend(b);
        bar.inc(trials.len() as u64);
    }
    let mut rows1 = by_sector.clone();
    // Over every trial, so the row has the mean heights too.
    rows1.push(("all".into(), Stages::of(&all_f), Stages::of(&all_q)));
    let table1 = stage_table("sector (deg)", &rows1);
    let mut rows2 = Vec::new();
    if cli.per_object > 0 {
        for (k, &kind) in ObjectKind::ALL.iter().enumerate() {
            // Frontal ±135°: the sectors 225..360 and 0..135 of Table 1.
            let n1 = cli.per_object / 2;
            let seed = cli.seed.wrapping_add(50_000 + 1000 * k as u64);
            let mut trials = sample_trials(kind, (0.0, 135.0), n1, seed);
            trials.extend(sample_trials(kind, (225.0, 360.0), cli.per_object - n1, seed + 500));
            let (a, b) = (run_trials(mf, &trials)?, run_trials(mq, &trials)?);
            rows2.push((format!("{kind:?} ({:.0} g)", kind.mass() * 1000.0), Stages::of(&a), Stages::of(&b)));
            bar.inc(trials.len() as u64);
        }
    }
    bar.finish_and_clear();
    let table2 = if rows2.is_empty() { String::from("(not run)\n") } else { stage_table("object (mass)", &rows2) };
    println!("Table 1: cube by sector\n{table1}\nTable 2: object types within ±135°\n{table2}");
    println!("({:.1} s)", t0.elapsed().as_secs_f32());
    let md = format!(
        "`scoop-sim eval scoop_toss --per-sector {} --per-object {}` (seed {}): the paper's section 4.2 protocol. \
         Objects within {TRIAL_RADIUS} m of the point 5 cm in front of the scoop tip, direction from that point \
         counter-clockwise from the heading; 20 s per trial (ending early at a fall or once the object stayed in the \
         tray 5 s). Approach = scoop centre within 10 cm, scoop = scoop-floor contact force, toss = object above the \
         tray centre, load = object centre inside the tray; heights = highest object centre over loaded (S) and \
         tossed-but-not-loaded (F) trials. Policies run through `scoop_toss::policy::PolicyNetwork`.\n\n\
         Evaluated model: content hash {}, trained: {}.\n\n\
         Table 1 (cube, by sector):\n\n{table1}\nTable 2 (object types, frontal ±135°):\n\n{table2}\n\
         ![load success by sector](scoop_toss_eval_sectors.svg)\n",
        cli.per_sector,
        cli.per_object,
        cli.seed,
        mf.content_hash().unwrap_or_default(),
        crate::training::log::trained_for(&mf.meta.provenance),
    );
    std::fs::create_dir_all(&cli.out).map_err(crate::Error::io(&cli.out))?;
    std::fs::write(cli.out.join("scoop_toss_eval.md"), md)
        .map_err(crate::Error::io(&cli.out.join("scoop_toss_eval.md")))?;
    let cats: Vec<String> = by_sector.iter().map(|r| format!("{} deg", r.0)).collect();
    let svg = crate::plot::bar_chart(
        "scoop_toss: load success by object direction",
        "load success rate",
        &cats,
        &[
            ("f32", by_sector.iter().map(|r| r.1.rate(3)).collect()),
            ("int8", by_sector.iter().map(|r| r.2.rate(3)).collect()),
        ],
        1.0,
    );
    std::fs::write(cli.out.join("scoop_toss_eval_sectors.svg"), svg)
        .map_err(crate::Error::io(&cli.out.join("scoop_toss_eval_sectors.svg")))?;
    let paths = crate::training::settings::RunPaths { dir: cli.task.dir_or_default(&cli.dir), models: cli.out.clone() };
    if let Ok(settings) = crate::training::settings::load_settings(&paths) {
        use crate::training::policy_task::PolicyTask as _;
        // The card shows the curriculum level reached: read it from the
        // checkpoint's task when there is one.
        let task = crate::training::train::read_checkpoint::<crate::tasks::scoop_toss::ScoopToss>(&settings, &paths)
            .map(|(_, task)| task)
            .unwrap_or_else(|_| crate::tasks::scoop_toss::ScoopToss::from_settings(&settings));
        let summary = crate::training::log::summarize(&paths.csv());
        crate::training::card::write_card(&cli.out, &settings, &task, &summary).map_err(crate::Error::io(&cli.out))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trials_lie_in_their_sector_within_reach_and_off_the_robot() {
        let c = scoop_point();
        for (k, &sector) in SECTORS.iter().enumerate() {
            let t = sample_trials(ObjectKind::Cube, sector, 50, 7 + k as u64);
            assert_eq!(t.len(), 50);
            for x in &t {
                assert!(x.angle_deg >= sector.0 && x.angle_deg < sector.1);
                let (dx, dy) = (x.position[0] - c[0], x.position[1] - c[1]);
                assert!((dx * dx + dy * dy).sqrt() <= TRIAL_RADIUS + 1e-5);
                let a = dy.atan2(dx).to_degrees().rem_euclid(360.0);
                assert!((a - x.angle_deg).abs() < 1e-2 || (a - x.angle_deg).abs() > 359.9, "{a} vs {}", x.angle_deg);
                assert!(!(x.position[0].abs() < 0.3 && x.position[1].abs() < 0.2));
            }
        }
        assert_eq!(sample_trials(ObjectKind::Mug, SECTORS[0], 5, 1), sample_trials(ObjectKind::Mug, SECTORS[0], 5, 1));
    }

    #[test]
    fn stages_aggregate() {
        let r = |a, s, t, l, h| StageResult { approach: a, scoop: s, toss: t, load: l, toss_height: h, fell: false };
        let v = [r(true, true, true, true, 0.8), r(true, true, true, false, 1.0), r(true, false, false, false, 0.1)];
        let s = Stages::of(&v);
        assert_eq!(s.counts, [3, 2, 2, 1]);
        assert_eq!((s.height_success, s.height_failure), (Some(0.8), Some(1.0)));
        assert!(s.cells().starts_with("100 | 67 | 67 | 33 | 0.80 / 1.00"));
        let t = stage_table("sector", &[("0-45".into(), s, s)]);
        assert_eq!(t.lines().nth(1).unwrap().matches('|').count(), t.lines().nth(2).unwrap().matches('|').count());
    }
}
