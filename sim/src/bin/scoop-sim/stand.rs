//! `scoop-sim stand`.

use std::time::Instant;

use scoop_sim::{SceneConfig, World};
use scoop_toss::robot::{DECIMATION, NUM_JOINTS};

/// Stand at the default pose and report height, tilt, drift.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Seconds to stand.
    #[arg(long, default_value_t = 10.0)]
    pub seconds: f32,
    /// Solver iterations.
    #[arg(long)]
    pub iterations: Option<usize>,
    /// Link armature, kg m^2.
    #[arg(long)]
    pub armature: Option<f32>,
    /// Initial trunk height, m.
    #[arg(long)]
    pub start_height: Option<f32>,
}

/// Runs the subcommand.
pub fn run(a: Args) {
    let Args { seconds, iterations, armature, start_height } = a;
    let mut cfg = SceneConfig::robot_only();
    if let Some(h) = start_height {
        cfg.start_height = h;
    }
    if let Some(i) = iterations {
        cfg.solver_iterations = i;
    }
    if let Some(a) = armature {
        cfg.armature = a;
    }
    let mut w = World::new(cfg, 0);
    let start = w.trunk_pose().translation;
    let steps = (seconds / scoop_toss::robot::CONTROL_DT) as usize;
    let t0 = Instant::now();
    let (mut zmin, mut zmax, mut tilt_max) = (f32::MAX, f32::MIN, 0.0f32);
    let mut hip_dq = 0.0f32;
    let mut p1 = start;
    for k in 0..steps {
        if k == 50 {
            p1 = w.trunk_pose().translation;
        }
        let info = w.step(&[0.0; NUM_JOINTS]);
        let p = w.trunk_pose().translation;
        let g = info.state.projected_gravity();
        if k >= 50 {
            zmin = zmin.min(p.z);
            zmax = zmax.max(p.z);
            tilt_max = tilt_max.max(scoop_sim::physics::metrics::tilt(g).to_degrees());
            for j in [0, 3, 6, 9] {
                hip_dq = hip_dq.max(info.state.dq[j].abs());
            }
        }
    }
    let dt = t0.elapsed().as_secs_f64();
    let p = w.trunk_pose().translation;
    let drift = ((p.x - start.x).powi(2) + (p.y - start.y).powi(2)).sqrt();
    let drift1 = ((p.x - p1.x).powi(2) + (p.y - p1.y).powi(2)).sqrt();
    println!("position after 1 s {p1:?}, final {p:?}; drift after the first second {:.1} mm", drift1 * 1e3);
    println!(
        "stand {seconds} s: trunk z {zmin:.4}..{zmax:.4} m (final {:.4}), max tilt {tilt_max:.2} deg, drift {:.1} mm, max |hip dq| after 1 s {hip_dq:.3} rad/s; {:.1} us per physics step",
        p.z,
        drift * 1e3,
        dt * 1e6 / (steps * DECIMATION) as f64
    );
}
