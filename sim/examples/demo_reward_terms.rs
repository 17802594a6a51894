//! The scoop_toss reward's terms (paper weights, `tasks::scoop_toss::reward_terms`)
//! summed over the demonstration (`scripted::Motion::DEMO`) from its first
//! state, until the load and for `retain` s after it: how r_reg, which
//! punishes the fast joint motion a scoop and a toss need, compares with the
//! toss term and the load bonus. Sizes the `--reg-scale` option.
//!
//! `cargo run -p scoop-sim --release --example demo_reward_terms -- [retain_s]`

use scoop_sim::tasks::scoop_toss::{RewardInputs, ScoopTossWeights, reward_terms};
use scoop_sim::tasks::scripted::{Motion, action_for_targets, world_with_cube_in_front};
use scoop_toss::robot::{CONTROL_DT, NUM_JOINTS};

fn main() {
    let retain: f32 = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(1.0);
    let w = ScoopTossWeights::PAPER;
    let mut world = world_with_cube_in_front(0.05);
    let mut info = world.current_info();
    let (mut prev_action, mut prev_dq) = ([0.0f32; NUM_JOINTS], info.state.dq);
    let mut sum = [0.0f64; 5];
    let mut loaded_at = None;
    for k in 0.. {
        let action = action_for_targets(&Motion::DEMO.targets(k));
        info = world.step(&action);
        let t = reward_terms(
            &w,
            &RewardInputs {
                object_height: info.object_height,
                object_tray_distance: info.object_tray_distance,
                loaded: info.loaded,
                dq: info.state.dq,
                prev_dq,
                action,
                prev_action,
                torques: info.torques,
            },
        );
        for (s, v) in sum.iter_mut().zip([t.toss, t.load, t.joint_acc, t.action_rate, t.torque]) {
            *s += v as f64;
        }
        (prev_action, prev_dq) = (action, info.state.dq);
        if info.loaded && loaded_at.is_none() {
            loaded_at = Some(k);
        }
        if loaded_at.is_some_and(|l| (k - l) as f32 * CONTROL_DT >= retain) || k > 400 {
            break;
        }
    }
    println!("demonstration, loaded at step {loaded_at:?}, then {retain} s: sums of the weighted terms per episode");
    for (name, s) in ["r_toss", "b_load", "joint acc (w6)", "action rate (w7)", "torque (w8)"].iter().zip(sum) {
        println!("{name:<18} {s:>12.1}");
    }
    println!("r_reg / (r_toss + b_load) = {:.2}", (sum[2] + sum[3] + sum[4]) / (sum[0] + sum[1]));
}
