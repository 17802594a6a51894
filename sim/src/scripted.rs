//! Scripted cases: worlds with an object placed in the scoop or the tray,
//! and open-loop joint motions (a toss swing, a shake). Used by the tests,
//! the viewer and as smoke checks of the physics.

use rapier3d::prelude::*;
use scoop_toss::robot::{ACTION_SCALE, DEFAULT_POSE, Leg, NUM_JOINTS, scoop, tray};

use crate::config::SceneConfig;
use crate::objects::ObjectKind;
use crate::world::World;

/// The action that commands joint targets `q` (inverse of the contract's
/// action mapping, before clamping).
pub fn action_for_targets(q: &[f32; NUM_JOINTS]) -> [f32; NUM_JOINTS] {
    core::array::from_fn(|j| (q[j] - DEFAULT_POSE[j]) / ACTION_SCALE)
}

/// A world with `kind` resting on the scoop floor of the robot standing at
/// the default pose (object placed 2 mm above the floor at the scoop centre;
/// the robot and the object are let settle for 0.5 s).
pub fn world_with_object_in_scoop(kind: ObjectKind) -> World {
    let c = SceneConfig::default();
    world_with_object_in_scoop_with(kind, c.solver_iterations, c.armature)
}

/// [`world_with_object_in_scoop`] with other solver settings (sweeps).
pub fn world_with_object_in_scoop_with(kind: ObjectKind, solver_iterations: usize, armature: f32) -> World {
    let cfg = SceneConfig { solver_iterations, armature, ..SceneConfig::fixed(vec![(kind, [2.0, 2.0, 0.1])]) };
    let mut w = World::new(cfg, 0);
    settle(&mut w, 25);
    let calf = *w.physics().bodies[w.handles().scoop_body()].position();
    let n = Vec3::from(scoop::FLOOR_NORMAL);
    let up = -kind.shape().compute_local_aabb().mins.z;
    let p = calf.transform_point(Vec3::from(scoop::CENTER) + n * (up + 0.002));
    w.set_object(0, p.to_array(), [0.0; 3]);
    settle(&mut w, 25);
    w
}

/// A world with `kind` resting on the tray floor (settled for 0.5 s).
pub fn world_with_object_in_tray(kind: ObjectKind) -> World {
    let mut w = World::new(SceneConfig::fixed(vec![(kind, [2.0, 2.0, 0.1])]), 0);
    settle(&mut w, 25);
    let up = -kind.shape().compute_local_aabb().mins.z;
    let c = tray::FLOOR_CENTER;
    let p = w.trunk_pose().transform_point(Vec3::new(c[0], c[1], c[2] + up + 0.002));
    w.set_object(0, p.to_array(), [0.0; 3]);
    settle(&mut w, 25);
    w
}

/// Steps `steps` policy steps with zero action.
pub fn settle(w: &mut World, steps: usize) {
    for _ in 0..steps {
        w.step(&[0.0; NUM_JOINTS]);
    }
}

/// Open-loop toss: at policy step `k` (50 Hz), the FR leg first holds the
/// default pose (0.2 s), then swings the thigh forward-up to its limit and
/// extends the knee, flinging what lies in the scoop upwards; the other legs
/// hold the default pose.
pub fn toss_action(k: usize) -> [f32; NUM_JOINTS] {
    let mut q = DEFAULT_POSE;
    let j = Leg::FrontRight.first_joint();
    if k >= 10 {
        q[j + 1] = -0.6;
        q[j + 2] = -0.9;
    }
    action_for_targets(&q)
}

/// Shake: all hips and thighs oscillate around the default pose (amplitude
/// 0.15 rad, 2 Hz), at policy step `k`.
pub fn shake_action(k: usize) -> [f32; NUM_JOINTS] {
    let t = k as f32 * scoop_toss::robot::CONTROL_DT;
    let s = (core::f32::consts::TAU * 2.0 * t).sin();
    let mut q = DEFAULT_POSE;
    for leg in Leg::ALL {
        let j = leg.first_joint();
        q[j] += 0.15 * s * leg.side();
        q[j + 1] += 0.15 * s;
        q[j + 2] -= 0.15 * s;
    }
    action_for_targets(&q)
}

/// Open-loop toss *into the tray*, found by `examples/toss_search.rs` for
/// the cube resting in the scoop of [`world_with_object_in_scoop`]: the FR
/// leg tucks the scoop up under the knee (thigh 0.66, calf -2.57) for
/// 0.34 s, then flings it forward-up (thigh -0.55, calf -1.53, hip 0.35)
/// while the rear legs crouch (thighs 0.62) to tilt the tray towards the
/// object. Sensitive to the model: re-run the search after model changes.
pub fn load_toss_action(k: usize) -> [f32; NUM_JOINTS] {
    let mut q = DEFAULT_POSE;
    let j = Leg::FrontRight.first_joint();
    if k < 17 {
        q[j] = -0.126;
        q[j + 1] = 0.656;
        q[j + 2] = -2.565;
    } else {
        q[j] = 0.350;
        q[j + 1] = -0.549;
        q[j + 2] = -1.529;
    }
    q[Leg::RearLeft.first_joint() + 1] = 0.624;
    q[Leg::RearRight.first_joint() + 1] = 0.624;
    action_for_targets(&q)
}
