//! `scoop-sim eval approach`: the approach policy on 100 targets within
//! 5 m (fixed seed), run through `scoop_toss::policy::PolicyNetwork` (the
//! runtime's kernels, what deploys), f32 and int8 side by side: success
//! rate within 20 s, time to reach, mean speed, falls, by angular sector of
//! the target relative to the robot's heading at the start.

use scoop_toss::model::{Model, Role};
use scoop_toss::policy::PolicyNetwork;
use scoop_toss::robot::{CONTROL_DT, NUM_JOINTS};

use super::EvalCli;
use crate::physics::dynamics::Dynamics;
use crate::physics::vec_env::VecEnv;
use crate::physics::world::DoneReason;
use crate::tasks::approach::{Approach, ApproachOptions, TIME_LIMIT};
use crate::training::log::trained_for;

/// One evaluation episode.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EpisodeResult {
    /// Target direction at the start relative to the heading, degrees
    /// (-180, 180], counter-clockwise positive (left).
    pub angle_deg: f32,
    /// Target distance from the base at the start, m.
    pub distance: f32,
    /// Scoop within 10 cm of the object within 20 s without a fall.
    pub success: bool,
    /// Time to reach, s (successes).
    pub time_s: Option<f32>,
    /// Mean horizontal speed of the base over the episode, m/s.
    pub mean_speed: f32,
    /// The robot fell.
    pub fell: bool,
    /// How the robot moved.
    pub gait: Gait,
}

/// Gait quality over one episode (until it ended), sampled at the end of
/// each 20 ms policy step (contacts, joint speeds and the last substep's
/// torques then).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gait {
    /// Lowest and highest trunk height, m.
    pub min_height: f32,
    /// See [`Gait::min_height`].
    pub max_height: f32,
    /// Longest run of steps with all four feet off the ground, s.
    pub longest_airborne_s: f32,
    /// Steps with all four feet off the ground, s in all.
    pub airborne_s: f32,
    /// Largest |joint velocity|, rad/s.
    pub peak_joint_speed: f32,
    /// Largest |joint torque|, N m.
    pub peak_torque: f32,
    /// Mean |action| over the joints and steps (action units).
    pub mean_abs_action: f32,
    /// Policy steps run.
    pub steps: u32,
}

impl Default for Gait {
    fn default() -> Self {
        Self {
            min_height: f32::INFINITY,
            max_height: f32::NEG_INFINITY,
            longest_airborne_s: 0.0,
            airborne_s: 0.0,
            peak_joint_speed: 0.0,
            peak_torque: 0.0,
            mean_abs_action: 0.0,
            steps: 0,
        }
    }
}

impl Gait {
    /// Adds one policy step (`run_s`: the current airborne run, s).
    fn add(
        &mut self,
        w: &crate::physics::world::World,
        info: &crate::physics::world::StepInfo,
        action: &[f32; NUM_JOINTS],
        run_s: &mut f32,
    ) {
        let z = w.trunk_pose().translation.z;
        self.min_height = self.min_height.min(z);
        self.max_height = self.max_height.max(z);
        if w.feet_on_ground().iter().any(|&c| c) {
            *run_s = 0.0;
        } else {
            *run_s += CONTROL_DT;
            self.airborne_s += CONTROL_DT;
            self.longest_airborne_s = self.longest_airborne_s.max(*run_s);
        }
        let peak = |v: &[f32]| v.iter().fold(0.0f32, |m, x| m.max(x.abs()));
        self.peak_joint_speed = self.peak_joint_speed.max(peak(&info.state.dq));
        self.peak_torque = self.peak_torque.max(peak(&info.torques));
        let a = action.iter().map(|x| x.abs()).sum::<f32>() / NUM_JOINTS as f32;
        self.steps += 1;
        self.mean_abs_action += (a - self.mean_abs_action) / self.steps as f32;
    }
}

/// Runs `model` on `episodes` targets within `radius` m, seeds from `seed`,
/// in a world changed by `dynamics` (nominal: the training world). The
/// episode ends at success, a fall, or 20 s.
pub fn evaluate(
    model: &Model,
    episodes: usize,
    radius: f32,
    seed: u64,
    dynamics: Dynamics,
) -> crate::Result<Vec<EpisodeResult>> {
    let task = Approach::new(ApproachOptions { terminate_on_fall: true, ..ApproachOptions::default() });
    let scene = crate::physics::config::SceneConfig { dynamics, ..task.scene_with_radius(radius) };
    let mut env = VecEnv::new(scene, episodes, seed);
    env.auto_reset = false;
    let net = PolicyNetwork::new(model, Role::Approach).map_err(crate::Error::model("the approach model"))?;
    let mut nets = vec![net; episodes];
    // Episode 0 of every world (what VecEnv::new built), with its infos.
    let infos = env.reset_all_to(&vec![0; episodes]);
    let mut observations: Vec<_> = infos.iter().map(|i| i.observation).collect();
    let mut last_pos: Vec<_> = env.worlds().iter().map(|w| w.trunk_pose().translation).collect();
    let mut results: Vec<EpisodeResult> = infos
        .iter()
        .map(|info| {
            let b = info.target_in_base;
            EpisodeResult {
                angle_deg: b[1].atan2(b[0]).to_degrees(),
                distance: (b[0] * b[0] + b[1] * b[1]).sqrt(),
                success: false,
                time_s: None,
                mean_speed: 0.0,
                fell: false,
                gait: Gait::default(),
            }
        })
        .collect();
    let mut airborne_run = vec![0.0f32; episodes];
    let mut path = vec![0.0f32; episodes];
    let mut active = vec![true; episodes];
    let mut actions = vec![[0.0f32; NUM_JOINTS]; episodes];
    let steps = (TIME_LIMIT / CONTROL_DT).round() as usize;
    for k in 1..=steps {
        for i in 0..episodes {
            if active[i] {
                nets[i].run(&observations[i], &mut actions[i]);
            }
        }
        let infos = env.step(&actions);
        let t = k as f32 * CONTROL_DT;
        for i in 0..episodes {
            if !active[i] {
                continue;
            }
            let info = &infos[i];
            observations[i] = info.observation;
            let p = env.worlds()[i].trunk_pose().translation;
            path[i] += ((p.x - last_pos[i].x).powi(2) + (p.y - last_pos[i].y).powi(2)).sqrt();
            last_pos[i] = p;
            let r = &mut results[i];
            r.mean_speed = path[i] / t;
            r.gait.add(&env.worlds()[i], info, &actions[i], &mut airborne_run[i]);
            if info.metrics.fell {
                r.fell = true;
                active[i] = false;
            } else if info.approach {
                r.success = true;
                r.time_s = Some(t);
                active[i] = false;
            } else if matches!(info.done, Some(DoneReason::Timeout | DoneReason::LoadTimeLimit | DoneReason::Fell)) {
                active[i] = false;
            }
        }
        if !active.iter().any(|&a| a) {
            break;
        }
    }
    Ok(results)
}

/// The paper's eight 45-degree sectors, centred on 0 (front), 45 (front
/// left), ... -45 (front right).
pub fn sector8(angle_deg: f32) -> usize {
    (((angle_deg / 45.0).round() as i32).rem_euclid(8)) as usize
}

/// Labels of [`sector8`].
pub const SECTOR8: [&str; 8] = ["0", "45", "90", "135", "180", "-135", "-90", "-45"];

/// Front (|angle| <= 45), side (45..135), rear (>= 135).
pub fn sector3(angle_deg: f32) -> usize {
    let a = angle_deg.abs();
    if a <= 45.0 {
        0
    } else if a < 135.0 {
        1
    } else {
        2
    }
}

/// Aggregates of a set of episodes.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Aggregate {
    /// Episodes.
    pub n: usize,
    /// Successes.
    pub successes: usize,
    /// Falls.
    pub falls: usize,
    /// Mean time to reach over the successes, s.
    pub mean_time: Option<f32>,
    /// Mean speed over all episodes, m/s.
    pub mean_speed: f32,
}

impl Aggregate {
    /// Of the episodes `pick` selects.
    pub fn of(results: &[EpisodeResult], pick: impl Fn(&EpisodeResult) -> bool) -> Self {
        let sel: Vec<&EpisodeResult> = results.iter().filter(|r| pick(r)).collect();
        let times: Vec<f32> = sel.iter().filter_map(|r| r.time_s).collect();
        Self {
            n: sel.len(),
            successes: sel.iter().filter(|r| r.success).count(),
            falls: sel.iter().filter(|r| r.fell).count(),
            mean_time: (!times.is_empty()).then(|| times.iter().sum::<f32>() / times.len() as f32),
            mean_speed: if sel.is_empty() {
                0.0
            } else {
                sel.iter().map(|r| r.mean_speed).sum::<f32>() / sel.len() as f32
            },
        }
    }

    /// Success rate (0 without episodes).
    pub fn rate(&self) -> f64 {
        if self.n == 0 { 0.0 } else { self.successes as f64 / self.n as f64 }
    }

    fn cells(&self) -> String {
        format!(
            "{:5.1}% | {} | {:.2} | {}",
            100.0 * self.rate(),
            self.mean_time.map_or("-".into(), |t| format!("{t:.1}")),
            self.mean_speed,
            self.falls
        )
    }
}

/// The markdown table of f32 and int8 results by sector (and overall).
pub fn table(f32r: &[EpisodeResult], int8r: &[EpisodeResult]) -> String {
    let mut s = String::from(
        "| targets | n | f32 success | f32 time (s) | f32 speed (m/s) | f32 falls | int8 success | int8 time (s) | int8 speed (m/s) | int8 falls |\n|---|---|---|---|---|---|---|---|---|---|\n",
    );
    let mut row = |name: &str, pick: &dyn Fn(&EpisodeResult) -> bool| {
        let (a, b) = (Aggregate::of(f32r, pick), Aggregate::of(int8r, pick));
        s.push_str(&format!("| {name} | {} | {} | {} |\n", a.n, a.cells(), b.cells()));
    };
    row("all", &|_| true);
    for (k, name) in ["front (within 45 deg)", "side (45..135 deg)", "rear (135..180 deg)"].iter().enumerate() {
        row(name, &|r| sector3(r.angle_deg) == k);
    }
    for (k, name) in SECTOR8.iter().enumerate() {
        row(&format!("sector {name} deg"), &|r| sector8(r.angle_deg) == k);
    }
    s
}

/// Gait quality of f32 and int8 over all episodes: the trunk height range,
/// the longest and the total time with all four feet off the ground, peak
/// joint speed and torque, mean |action|.
pub fn gait_table(f32r: &[EpisodeResult], int8r: &[EpisodeResult]) -> String {
    let cells = |r: &[EpisodeResult]| {
        if r.iter().all(|e| e.gait.steps == 0) {
            return "- | - | - | - | - | -".to_string();
        }
        let g = r.iter().map(|e| e.gait);
        let fold = |init: f32, f: fn(f32, f32) -> f32, get: fn(&Gait) -> f32| g.clone().map(|x| get(&x)).fold(init, f);
        let steps: u32 = r.iter().map(|e| e.gait.steps).sum();
        let air: f32 = r.iter().map(|e| e.gait.airborne_s).sum();
        let act = r.iter().map(|e| e.gait.mean_abs_action * e.gait.steps as f32).sum::<f32>() / steps.max(1) as f32;
        format!(
            "{:.3}-{:.3} | {:.2} | {:.2}% | {:.1} | {:.1} | {:.2}",
            fold(f32::INFINITY, f32::min, |x| x.min_height),
            fold(f32::NEG_INFINITY, f32::max, |x| x.max_height),
            fold(0.0, f32::max, |x| x.longest_airborne_s),
            100.0 * air / (steps.max(1) as f32 * CONTROL_DT),
            fold(0.0, f32::max, |x| x.peak_joint_speed),
            fold(0.0, f32::max, |x| x.peak_torque),
            act
        )
    };
    format!(
        "| model | trunk height (m) | longest airborne (s) | time airborne | peak joint speed (rad/s) | peak torque (N m) | mean abs(action) |\n|---|---|---|---|---|---|---|\n| f32 | {} |\n| int8 | {} |\n",
        cells(f32r),
        cells(int8r)
    )
}

/// The robustness table's worlds: nominal, then one change at a time.
pub fn robustness_worlds() -> Vec<(&'static str, Dynamics)> {
    let n = Dynamics::NOMINAL;
    vec![
        ("nominal", n),
        ("foot friction 0.6", Dynamics { foot_friction: Some(0.6), ..n }),
        ("foot friction 1.2", Dynamics { foot_friction: Some(1.2), ..n }),
        ("trunk mass x0.8", Dynamics { mass_scale: 0.8, ..n }),
        ("trunk mass x1.2", Dynamics { mass_scale: 1.2, ..n }),
        ("latency 20 ms", Dynamics { latency_substeps: Dynamics::substeps_for_ms(20.0), ..n }),
        ("sensor noise x1", Dynamics { obs_noise: 1.0, ..n }),
    ]
}

/// The robustness table: success, falls, time and the gait's extremes of
/// f32 and int8 in each of `worlds`.
pub fn robustness_table(rows: &[(&str, Vec<EpisodeResult>, Vec<EpisodeResult>)]) -> String {
    let mut s = String::from(
        "| world | n | f32 success | f32 falls | f32 time (s) | int8 success | int8 falls | int8 time (s) | f32 trunk height (m) | f32 longest airborne (s) |\n|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for (name, f, q) in rows {
        let (a, b) = (Aggregate::of(f, |_| true), Aggregate::of(q, |_| true));
        let t = |x: &Aggregate| x.mean_time.map_or("-".into(), |t| format!("{t:.1}"));
        let lo = f.iter().map(|e| e.gait.min_height).fold(f32::INFINITY, f32::min);
        let hi = f.iter().map(|e| e.gait.max_height).fold(f32::NEG_INFINITY, f32::max);
        let air = f.iter().map(|e| e.gait.longest_airborne_s).fold(0.0, f32::max);
        s.push_str(&format!(
            "| {name} | {} | {:.1}% | {} | {} | {:.1}% | {} | {} | {lo:.3}-{hi:.3} | {air:.2} |\n",
            a.n,
            100.0 * a.rate(),
            a.falls,
            t(&a),
            100.0 * b.rate(),
            b.falls,
            t(&b)
        ));
    }
    s
}

/// Success rate by eight sectors as an SVG bar chart.
pub fn sector_plot(f32r: &[EpisodeResult], int8r: &[EpisodeResult]) -> String {
    let cats: Vec<String> = SECTOR8.iter().map(|s| format!("{s} deg")).collect();
    let rates = |r: &[EpisodeResult]| -> Vec<f64> {
        (0..8).map(|k| Aggregate::of(r, |e| sector8(e.angle_deg) == k).rate()).collect()
    };
    crate::plot::bar_chart(
        "approach: success rate by target direction (eight 45-degree sectors)",
        "success rate",
        &cats,
        &[("f32", rates(f32r)), ("int8", rates(int8r))],
        1.0,
    )
}

/// `scoop-sim eval approach`: prints the table, writes `approach_eval.md`,
/// `approach_eval_sectors.svg` and updates the card.
pub fn run_eval(cli: &EvalCli, mf: &Model, mq: &Model) -> crate::Result<()> {
    let model_path = cli.model_path();
    let t0 = std::time::Instant::now();
    let dynamics = cli.dynamics.dynamics()?;
    if cli.robustness {
        if dynamics != Dynamics::NOMINAL {
            return Err(crate::Error::options(
                "--robustness runs its own worlds; leave out --friction and the other world options",
            ));
        }
        return run_robustness(cli, mf, mq);
    }
    let rf = evaluate(mf, cli.episodes, cli.radius, cli.seed, dynamics)?;
    let rq = evaluate(mq, cli.episodes, cli.radius, cli.seed, dynamics)?;
    let tab = table(&rf, &rq);
    let gait = gait_table(&rf, &rq);
    println!("{tab}\n{gait}");
    println!(
        "({} targets within {} m, seed {}, world {}, {:.1} s)",
        cli.episodes,
        cli.radius,
        cli.seed,
        dynamics.describe(),
        t0.elapsed().as_secs_f32()
    );
    if dynamics != Dynamics::NOMINAL {
        println!("(a changed world: nothing written)");
        return Ok(());
    }
    std::fs::create_dir_all(&cli.out).map_err(crate::Error::io(&cli.out))?;
    let md = format!(
        "`scoop-sim eval approach`: {} targets uniformly within {} m (seed {}), success = scoop centre within 10 cm \
         within 20 s without a fall (an episode ends at a fall), policies run through \
         `scoop_toss::policy::PolicyNetwork` (the runtime's kernels). Time = mean time to reach over the successes; \
         speed = mean horizontal base speed; sectors = direction of the target from the heading at the start \
         (positive = left).\n\nEvaluated model: `{}` (content hash {}), trained: {}.\n\n{tab}\n![sectors](approach_eval_sectors.svg)\n\n\
         Gait over the same episodes (until each ended): airborne = all four feet off the ground.\n\n{gait}",
        cli.episodes,
        cli.radius,
        cli.seed,
        model_path.display(),
        mf.content_hash().unwrap_or_default(),
        trained_for(&mf.meta.provenance),
    );
    std::fs::write(cli.out.join("approach_eval.md"), md)
        .map_err(crate::Error::io(&cli.out.join("approach_eval.md")))?;
    std::fs::write(cli.out.join("approach_eval_sectors.svg"), sector_plot(&rf, &rq))
        .map_err(crate::Error::io(&cli.out.join("approach_eval_sectors.svg")))?;
    let paths = crate::training::settings::RunPaths { dir: cli.task.dir_or_default(&cli.dir), models: cli.out.clone() };
    if let Ok(settings) = crate::training::settings::load_settings(&paths) {
        let task = Approach::new(settings.approach_options());
        let summary = crate::training::log::summarize(&paths.csv());
        crate::training::card::write_card::<Approach>(&cli.out, &settings, &task, &summary)
            .map_err(crate::Error::io(&cli.out))?;
    }
    Ok(())
}

/// `scoop-sim eval approach --robustness`: every world of
/// [`robustness_worlds`], f32 and int8, on the same targets.
fn run_robustness(cli: &EvalCli, mf: &Model, mq: &Model) -> crate::Result<()> {
    let t0 = std::time::Instant::now();
    let mut rows = Vec::new();
    for (name, d) in robustness_worlds() {
        let f = evaluate(mf, cli.episodes, cli.radius, cli.seed, d)?;
        let q = evaluate(mq, cli.episodes, cli.radius, cli.seed, d)?;
        let a = Aggregate::of(&f, |_| true);
        println!("{name}: f32 {:.1}% ({} falls) ({:.0} s)", 100.0 * a.rate(), a.falls, t0.elapsed().as_secs_f32());
        rows.push((name, f, q));
    }
    let tab = robustness_table(&rows);
    println!("{tab}");
    let md = format!(
        "`scoop-sim eval approach --robustness --episodes {}`: {} targets uniformly within {} m (seed {}), each world \
         changed in one way from the nominal simulator (friction: the effective foot-ground \
         coefficient; latency: targets applied 20 ms after the step; sensor noise: `dynamics::NOISE_SCALES`). \
         Success and falls as in `approach_eval.md`.\n\nEvaluated model: `{}` (content hash {}).\n\n{tab}",
        cli.episodes,
        cli.episodes,
        cli.radius,
        cli.seed,
        cli.model_path().display(),
        mf.content_hash().unwrap_or_default(),
    );
    std::fs::create_dir_all(&cli.out).map_err(crate::Error::io(&cli.out))?;
    std::fs::write(cli.out.join("approach_robustness.md"), md)
        .map_err(crate::Error::io(&cli.out.join("approach_robustness.md")))?;
    println!("wrote {}", cli.out.join("approach_robustness.md").display());
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sectors() {
        assert_eq!(sector8(0.0), 0);
        assert_eq!(sector8(22.0), 0);
        assert_eq!(sector8(23.0), 1);
        assert_eq!(sector8(180.0), 4);
        assert_eq!(sector8(-179.0), 4);
        assert_eq!(sector8(-50.0), 7);
        assert_eq!(sector3(-30.0), 0);
        assert_eq!(sector3(100.0), 1);
        assert_eq!(sector3(-170.0), 2);
    }

    #[test]
    fn aggregates() {
        let e = |success, fell, t| EpisodeResult {
            angle_deg: 0.0,
            distance: 1.0,
            success,
            time_s: t,
            mean_speed: 0.2,
            fell,
            gait: Gait { min_height: 0.25, max_height: 0.3, steps: 10, ..Gait::default() },
        };
        let r = [e(true, false, Some(4.0)), e(false, true, None), e(true, false, Some(6.0)), e(false, false, None)];
        let a = Aggregate::of(&r, |_| true);
        assert_eq!((a.n, a.successes, a.falls), (4, 2, 1));
        assert_eq!(a.mean_time, Some(5.0));
        assert_eq!(a.rate(), 0.5);
        assert!(table(&r, &r).contains("| all | 4 |"));
        assert!(gait_table(&r, &r).contains("| f32 | 0.250-0.300 | 0.00 | 0.00% |"), "{}", gait_table(&r, &r));
        let rows = vec![("nominal", r.to_vec(), r.to_vec())];
        assert!(robustness_table(&rows).contains("| nominal | 4 | 50.0% | 1 | 5.0 |"), "{}", robustness_table(&rows));
    }
}
