//! The 49-float observation shared by both experts and the meta-policy
//! (paper, appendix A), and the one function that builds it.
//!
//! The controller and the simulator both call [`build_observation`], so
//! training and deployment cannot disagree on the layout. The builder gives
//! raw physical values; the per-element scales and the clip range belong to
//! each model file ([`ObservationScales`]) and are applied by the policy.
//!
//! | slice    | what                                                        | unit    |
//! |----------|-------------------------------------------------------------|---------|
//! | 0..3     | projected gravity in the base frame (unit vector)           | -       |
//! | 3..6     | base angular velocity, base frame (gyro)                    | rad/s   |
//! | 6..9     | base linear acceleration, specific force, base frame (IMU)  | m/s^2   |
//! | 9..21    | joint positions minus the default pose                      | rad     |
//! | 21..33   | joint velocities                                            | rad/s   |
//! | 33..45   | previous action                                             | -       |
//! | 45..48   | target object position relative to the base, base frame     | m       |
//! | 48       | distance scoop centre <-> target object                     | m       |

use core::ops::Range;

use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use crate::kinematics::scoop_center_from_joints;
use crate::robot::{DEFAULT_POSE, NUM_JOINTS};

/// Length of the observation vector.
pub const OBS_DIM: usize = 49;

/// Projected gravity.
pub const GRAVITY: Range<usize> = 0..3;
/// Base angular velocity.
pub const ANGULAR_VELOCITY: Range<usize> = 3..6;
/// Base linear acceleration (specific force).
pub const ACCELERATION: Range<usize> = 6..9;
/// Joint positions relative to the default pose.
pub const JOINT_POSITIONS: Range<usize> = 9..21;
/// Joint velocities.
pub const JOINT_VELOCITIES: Range<usize> = 21..33;
/// Previous action.
pub const PREVIOUS_ACTION: Range<usize> = 33..45;
/// Target object position in the base frame.
pub const TARGET_POSITION: Range<usize> = 45..48;
/// Scoop-object distance.
pub const SCOOP_DISTANCE: usize = 48;

/// Proprioceptive robot state as an IMU and joint encoders report it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RobotState {
    /// Base orientation, unit quaternion `[w, x, y, z]`, base to world.
    pub orientation: [f32; 4],
    /// Base angular velocity in the base frame, rad/s.
    pub gyro: [f32; 3],
    /// Accelerometer specific force in the base frame, m/s^2 (about +9.81 z
    /// when standing still and level).
    pub accel: [f32; 3],
    /// Joint positions, rad, joint order.
    pub q: [f32; NUM_JOINTS],
    /// Joint velocities, rad/s, joint order.
    pub dq: [f32; NUM_JOINTS],
}

impl RobotState {
    /// A robot standing still and level at the default pose.
    pub fn standing() -> Self {
        Self {
            orientation: [1.0, 0.0, 0.0, 0.0],
            gyro: [0.0; 3],
            accel: [0.0, 0.0, 9.81],
            q: DEFAULT_POSE,
            dq: [0.0; NUM_JOINTS],
        }
    }

    /// Gravity direction (unit, world -z) expressed in the base frame.
    pub fn projected_gravity(&self) -> [f32; 3] {
        let [w, x, y, z] = self.orientation;
        let rot = UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z));
        let g = rot.inverse_transform_vector(&Vector3::new(0.0, 0.0, -1.0));
        [g.x, g.y, g.z]
    }
}

/// A built observation: raw physical values in the layout above.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Observation(pub [f32; OBS_DIM]);

/// Builds the observation from the robot state, the previous action and the
/// target object's position in the base frame. The scoop centre comes from
/// the forward kinematics of the FR leg.
pub fn build_observation(
    state: &RobotState,
    previous_action: &[f32; NUM_JOINTS],
    target_in_base: &[f32; 3],
) -> Observation {
    let mut o = [0.0f32; OBS_DIM];
    o[GRAVITY].copy_from_slice(&state.projected_gravity());
    o[ANGULAR_VELOCITY].copy_from_slice(&state.gyro);
    o[ACCELERATION].copy_from_slice(&state.accel);
    for j in 0..NUM_JOINTS {
        o[JOINT_POSITIONS.start + j] = state.q[j] - DEFAULT_POSE[j];
    }
    o[JOINT_VELOCITIES].copy_from_slice(&state.dq);
    o[PREVIOUS_ACTION].copy_from_slice(previous_action);
    o[TARGET_POSITION].copy_from_slice(target_in_base);
    let scoop = scoop_center_from_joints(&state.q);
    o[SCOOP_DISTANCE] = (Vector3::from(*target_in_base) - scoop.coords).norm();
    Observation(o)
}

/// Per-element observation scales and the clip range, stored in each model
/// file. The network sees `clamp(obs[i] * scale[i], -clip, clip)`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ObservationScales {
    /// One scale per observation element.
    pub scale: Vec<f32>,
    /// Symmetric clip applied after scaling.
    pub clip: f32,
}

impl Default for ObservationScales {
    /// The scales this project trains with (legged_gym conventions: angular
    /// velocity 0.25, joint velocity 0.05; the accelerometer scaled by 0.1 so
    /// gravity reads about 1).
    fn default() -> Self {
        let mut scale = vec![1.0; OBS_DIM];
        scale[ANGULAR_VELOCITY].fill(0.25);
        scale[ACCELERATION].fill(0.1);
        scale[JOINT_VELOCITIES].fill(0.05);
        Self { scale, clip: 100.0 }
    }
}

impl ObservationScales {
    /// Scales and clips `obs` into `out` (the network input).
    pub fn apply(&self, obs: &Observation, out: &mut [f32; OBS_DIM]) {
        for ((o, &x), &s) in out.iter_mut().zip(&obs.0).zip(&self.scale) {
            *o = (x * s).clamp(-self.clip, self.clip);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::scoop_center;

    #[test]
    fn layout_is_contiguous_and_complete() {
        let ranges = [
            GRAVITY,
            ANGULAR_VELOCITY,
            ACCELERATION,
            JOINT_POSITIONS,
            JOINT_VELOCITIES,
            PREVIOUS_ACTION,
            TARGET_POSITION,
        ];
        let mut next = 0;
        for r in ranges {
            assert_eq!(r.start, next);
            next = r.end;
        }
        assert_eq!(SCOOP_DISTANCE, next);
        assert_eq!(SCOOP_DISTANCE + 1, OBS_DIM);
    }

    #[test]
    fn standing_robot_observation() {
        let state = RobotState::standing();
        let prev = [0.5; NUM_JOINTS];
        let target = [1.0, 0.0, -0.3];
        let o = build_observation(&state, &prev, &target).0;
        assert_eq!(&o[GRAVITY], &[0.0, 0.0, -1.0]);
        assert_eq!(&o[ACCELERATION], &[0.0, 0.0, 9.81]);
        assert!(o[JOINT_POSITIONS].iter().all(|&x| x == 0.0));
        assert!(o[PREVIOUS_ACTION].iter().all(|&x| x == 0.5));
        assert_eq!(&o[TARGET_POSITION], &target);
        let j = 3;
        let s = scoop_center([DEFAULT_POSE[j], DEFAULT_POSE[j + 1], DEFAULT_POSE[j + 2]]);
        let d = ((1.0 - s.x).powi(2) + s.y.powi(2) + (-0.3 - s.z).powi(2)).sqrt();
        assert!((o[SCOOP_DISTANCE] - d).abs() < 1e-6);
    }

    #[test]
    fn projected_gravity_of_tilted_base() {
        // Pitched nose-down by 90 deg about +y: world down (-z) is the base's -x... check by hand:
        // R_y(90) maps base x -> world -z, so gravity (world -z) is base +x.
        let h = core::f32::consts::FRAC_1_SQRT_2;
        let state = RobotState { orientation: [h, 0.0, h, 0.0], ..RobotState::standing() };
        let g = state.projected_gravity();
        assert!((g[0] - 1.0).abs() < 1e-6 && g[1].abs() < 1e-6 && g[2].abs() < 1e-6, "{g:?}");
        // Rolled 90 deg about +x: base y -> world z, so gravity is base -y.
        let state = RobotState { orientation: [h, h, 0.0, 0.0], ..RobotState::standing() };
        let g = state.projected_gravity();
        assert!(g[0].abs() < 1e-6 && (g[1] + 1.0).abs() < 1e-6 && g[2].abs() < 1e-6, "{g:?}");
    }

    #[test]
    fn joint_positions_are_relative_to_default() {
        let mut state = RobotState::standing();
        state.q[4] += 0.3;
        let o = build_observation(&state, &[0.0; NUM_JOINTS], &[0.0; 3]).0;
        assert!((o[JOINT_POSITIONS.start + 4] - 0.3).abs() < 1e-6);
    }

    #[test]
    fn scales_and_clip_apply() {
        let scales = ObservationScales { clip: 5.0, ..Default::default() };
        let mut obs = Observation([0.0; OBS_DIM]);
        obs.0[ANGULAR_VELOCITY.start] = 4.0;
        obs.0[JOINT_VELOCITIES.start] = 1000.0;
        let mut out = [0.0; OBS_DIM];
        scales.apply(&obs, &mut out);
        assert_eq!(out[ANGULAR_VELOCITY.start], 1.0);
        assert_eq!(out[JOINT_VELOCITIES.start], 5.0);
    }
}
