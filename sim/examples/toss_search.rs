//! Random search for an open-loop FR-leg motion that tosses a cube from the
//! scoop into the tray (a plausibility check of the add-on geometry, and the
//! source of `scripted::load_toss_action`). Prints the best keyframes.
//!
//! `cargo run -p scoop-sim --release --example toss_search -- [samples]`

use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};
use scoop_sim::ObjectKind;
use scoop_sim::tasks::scripted::{action_for_targets, world_with_object_in_scoop};
use scoop_toss::robot::{DEFAULT_POSE, Leg};

fn main() {
    let samples: usize = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(300);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
    let base = world_with_object_in_scoop(ObjectKind::Cube);
    let snap = base.snapshot();
    let mut w = base;
    let j = Leg::FrontRight.first_joint();
    let mut best = (f32::MIN, [0.0f32; 8]);
    for _ in 0..samples {
        // Keyframe 1 (lift, from step 0 to t1): thigh a, calf b, hip h.
        // Keyframe 2 (fling, from t1): thigh c, calf d. Rear thighs r (pitch).
        let p = [
            rng.random_range(-0.6..0.8f32),
            rng.random_range(-2.7..-1.0f32),
            rng.random_range(-0.4..0.4f32),
            rng.random_range(5.0..30.0f32),
            rng.random_range(-0.68..2.0f32),
            rng.random_range(-2.7..-0.9f32),
            rng.random_range(0.6..1.6f32),
            rng.random_range(-0.4..0.4f32),
        ];
        w.restore(&snap);
        let mut score = f32::MIN;
        for k in 0..100usize {
            let mut q = DEFAULT_POSE;
            if k as f32 >= p[3] {
                q[j + 1] = p[4];
                q[j + 2] = p[5];
                q[j] = p[7];
            } else {
                q[j + 1] = p[0];
                q[j + 2] = p[1];
                q[j] = p[2];
            }
            q[7] = p[6];
            q[10] = p[6];
            let info = w.step(&action_for_targets(&q));
            // Score: loaded beats everything; else closeness to the tray
            // centre while above it.
            let s = if info.loaded { 10.0 } else { -info.object_tray_distance };
            score = score.max(s);
            if info.fallen {
                score -= 5.0;
                break;
            }
        }
        if score > best.0 {
            best = (score, p);
            println!("score {score:.3}: {p:?}");
        }
    }
}
