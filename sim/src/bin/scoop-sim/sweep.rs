//! `scoop-sim sweep`.

use std::time::Instant;

use scoop_sim::tasks::scripted;
use scoop_sim::{ObjectKind, SceneConfig, World};
use scoop_toss::robot::{DECIMATION, NUM_JOINTS};

/// Solver iterations x link armature sweep: stand and toss numbers.
/// Runs the subcommand.
pub fn run() {
    println!(
        "iters armature | stand z(final) drift(mm) | toss height(m) fired | hip dq rms (other legs, toss) | us/physics step"
    );
    for iterations in [1, 2, 4, 8] {
        for armature in [0.0, 0.001, 0.002, 0.005] {
            let cfg = SceneConfig { solver_iterations: iterations, armature, ..SceneConfig::robot_only() };
            let mut w = World::new(cfg, 0);
            let start = w.trunk_pose().translation;
            for _ in 0..500 {
                w.step(&[0.0; NUM_JOINTS]);
            }
            let p = w.trunk_pose().translation;
            let drift = ((p.x - start.x).powi(2) + (p.y - start.y).powi(2)).sqrt();
            let mut t = scripted::world_with_object_in_scoop_with(ObjectKind::Cube, iterations, armature);
            let (mut sq, mut n) = (0.0f64, 0usize);
            let t0 = Instant::now();
            for k in 0..75 {
                let info = t.step(&scripted::toss_action(k));
                for j in [0, 6, 9] {
                    sq += (info.state.dq[j] as f64).powi(2);
                    n += 1;
                }
            }
            let us = t0.elapsed().as_secs_f64() * 1e6 / (75 * DECIMATION) as f64;
            let m = t.metrics();
            println!(
                "{iterations:5} {armature:8.3} | {:.4} {:6.1} | {:.3} {} | {:.3} | {us:.1}",
                p.z,
                drift * 1e3,
                m.toss_height,
                m.toss.is_some(),
                (sq / n as f64).sqrt()
            );
        }
    }
}
