//! The robot contract: joint order, default pose, gains, limits and rates of
//! the Go1-class quadruped with the scoop and tray add-ons.
//!
//! This module is the single source of truth for these numbers. The
//! controller, the simulator, the trainer and the model files all read them
//! from here; nothing else in the project spells a joint limit or a gain.
//!
//! Geometry and limits follow Unitree's published Go1 description
//! (`go1_description` URDF): hip offsets, 8 cm hip-to-thigh offset, 21.3 cm
//! thigh and calf, motor torque limits of 23.7 N*m (hip, thigh) and
//! 35.55 N*m (calf).

/// Number of actuated joints.
pub const NUM_JOINTS: usize = 12;

/// Number of legs.
pub const NUM_LEGS: usize = 4;

/// Joint names in the one order used everywhere: policy inputs and outputs,
/// messages, model files, the simulator's joint table.
pub const JOINT_NAMES: [&str; NUM_JOINTS] = [
    "FL_hip", "FL_thigh", "FL_calf", "FR_hip", "FR_thigh", "FR_calf", "RL_hip", "RL_thigh", "RL_calf", "RR_hip",
    "RR_thigh", "RR_calf",
];

/// A leg, in joint order (each leg owns three consecutive joints).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Leg {
    /// Front left.
    FrontLeft = 0,
    /// Front right: carries the scoop.
    FrontRight = 1,
    /// Rear left.
    RearLeft = 2,
    /// Rear right.
    RearRight = 3,
}

impl Leg {
    /// All legs in joint order.
    pub const ALL: [Leg; NUM_LEGS] = [Leg::FrontLeft, Leg::FrontRight, Leg::RearLeft, Leg::RearRight];

    /// Index of this leg's hip joint; thigh and calf follow.
    pub const fn first_joint(self) -> usize {
        self as usize * 3
    }

    /// +1 for left legs, -1 for right legs (the sign of the lateral offsets).
    pub const fn side(self) -> f32 {
        match self {
            Leg::FrontLeft | Leg::RearLeft => 1.0,
            Leg::FrontRight | Leg::RearRight => -1.0,
        }
    }

    /// +1 for front legs, -1 for rear legs.
    pub const fn end(self) -> f32 {
        match self {
            Leg::FrontLeft | Leg::FrontRight => 1.0,
            Leg::RearLeft | Leg::RearRight => -1.0,
        }
    }

    /// Prefix used in joint and link names ("FL", "FR", "RL", "RR").
    pub const fn prefix(self) -> &'static str {
        match self {
            Leg::FrontLeft => "FL",
            Leg::FrontRight => "FR",
            Leg::RearLeft => "RL",
            Leg::RearRight => "RR",
        }
    }
}

/// Default joint pose (action 0), rad. Hips +-0.1 (left +), thighs 0.8 front
/// and 1.0 rear (0.8 everywhere sits the robot back onto its rear knees),
/// calves -1.5.
pub const DEFAULT_POSE: [f32; NUM_JOINTS] = [
    0.1, 0.8, -1.5, // FL
    -0.1, 0.8, -1.5, // FR
    0.1, 1.0, -1.5, // RL
    -0.1, 1.0, -1.5, // RR
];

/// Joint target = default pose + `ACTION_SCALE` * action.
pub const ACTION_SCALE: f32 = 0.25;

/// Actions are clipped to +-`ACTION_CLIP` before scaling (as rsl_rl does), so
/// a runaway network output cannot ask for an absurd target.
pub const ACTION_CLIP: f32 = 100.0;

/// PD stiffness, N*m/rad, every joint.
pub const KP: f32 = 20.0;

/// PD damping, N*m*s/rad, every joint.
pub const KD: f32 = 0.5;

const HIP_LIMIT: (f32, f32) = (-0.863, 0.863);
const THIGH_LIMIT: (f32, f32) = (-0.686, 4.501);
const CALF_LIMIT: (f32, f32) = (-2.818, -0.888);

/// Lower joint position limits, rad, in joint order.
pub const Q_MIN: [f32; NUM_JOINTS] = per_leg([HIP_LIMIT.0, THIGH_LIMIT.0, CALF_LIMIT.0]);

/// Upper joint position limits, rad, in joint order.
pub const Q_MAX: [f32; NUM_JOINTS] = per_leg([HIP_LIMIT.1, THIGH_LIMIT.1, CALF_LIMIT.1]);

/// Motor torque limits, N*m, in joint order.
pub const TORQUE_LIMIT: [f32; NUM_JOINTS] = per_leg([23.7, 23.7, 35.55]);

/// Motor velocity limits, rad/s, in joint order.
pub const VELOCITY_LIMIT: [f32; NUM_JOINTS] = per_leg([30.1, 30.1, 20.06]);

/// Policy (control) period, s: 50 Hz.
pub const CONTROL_DT: f32 = 0.02;

/// Physics / PD period, s: 200 Hz.
pub const PHYSICS_DT: f32 = 0.005;

/// Physics steps per policy step.
pub const DECIMATION: usize = 4;

const fn per_leg(v: [f32; 3]) -> [f32; NUM_JOINTS] {
    let mut out = [0.0; NUM_JOINTS];
    let mut i = 0;
    while i < NUM_JOINTS {
        out[i] = v[i % 3];
        i += 1;
    }
    out
}

/// Link geometry of the legs, m, in the base (trunk) frame: x forward,
/// y left, z up.
pub mod geometry {
    /// |x| of the hip joints from the trunk centre.
    pub const HIP_X: f32 = 0.1881;
    /// |y| of the hip joints from the trunk centre.
    pub const HIP_Y: f32 = 0.04675;
    /// Lateral offset hip joint -> thigh joint (outwards).
    pub const THIGH_OFFSET: f32 = 0.08;
    /// Thigh length (thigh joint -> knee).
    pub const THIGH_LENGTH: f32 = 0.213;
    /// Calf length (knee -> foot centre).
    pub const CALF_LENGTH: f32 = 0.213;
    /// Foot sphere radius.
    pub const FOOT_RADIUS: f32 = 0.02;
}

/// The scoop add-on on the FR calf (paper, section 3.1).
///
/// Frames: the calf frame has its origin at the knee, the calf link along
/// -z to the foot, and rotates about y with the knee. The scoop floor leaves
/// the calf at `MOUNT` and runs along `FLOOR_DIR`, which makes 135 deg with
/// the calf link pointing back to the knee (+z): at the default pose the
/// floor is nearly level, its lip about 5 cm above the ground, mouth
/// forward.
pub mod scoop {
    /// Where the scoop floor meets the calf, in the calf frame, m: near the
    /// foot (the calf is 0.213 m), so the lip can rest on the ground with
    /// the floor sloped about 8 deg. Mounted 0.17 m down, the lip reached
    /// the ground only at 17-19 deg mouth-down, too steep to slide under a
    /// cube (`sim/examples/ground_scoop_search.rs -- geometry`); at 0.21 m
    /// the lip, 5 cm above the ground at stance, tripped the approach gait.
    pub const MOUNT: [f32; 3] = [0.0, 0.0, -0.20];
    /// Unit direction of the scoop floor in the calf frame (135 deg from +z).
    pub const FLOOR_DIR: [f32; 3] = [core::f32::consts::FRAC_1_SQRT_2, 0.0, -core::f32::consts::FRAC_1_SQRT_2];
    /// Unit normal of the scoop floor, into the scoop (the side objects rest on).
    pub const FLOOR_NORMAL: [f32; 3] = [core::f32::consts::FRAC_1_SQRT_2, 0.0, core::f32::consts::FRAC_1_SQRT_2];
    /// Front (mouth) width across the calf, along calf-frame y, m.
    pub const FRONT_WIDTH: f32 = 0.135;
    /// Side width: floor length along `FLOOR_DIR`, m.
    pub const SIDE_WIDTH: f32 = 0.165;
    /// Wall height, m.
    pub const HEIGHT: f32 = 0.075;
    /// Mass, kg.
    pub const MASS: f32 = 0.2;
    /// The scoop centre (the point the approach criterion and the
    /// observation's distance use): the middle of the floor, in the calf
    /// frame.
    pub const CENTER: [f32; 3] =
        [MOUNT[0] + FLOOR_DIR[0] * SIDE_WIDTH * 0.5, MOUNT[1], MOUNT[2] + FLOOR_DIR[2] * SIDE_WIDTH * 0.5];
}

/// The collection tray on the back (paper, section 3.1).
pub mod tray {
    /// Centre of the tray floor (top surface) in the base frame, m.
    pub const FLOOR_CENTER: [f32; 3] = [-0.02, 0.0, 0.075];
    /// Inner floor size (x and y), m.
    pub const WIDTH: f32 = 0.29;
    /// Wall height above the floor, m.
    pub const WALL_HEIGHT: f32 = 0.07;
    /// Mass, kg.
    pub const MASS: f32 = 0.4;
}

/// Why a set of joint targets could not be formed.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum ActionError {
    /// The action held a NaN or an infinity.
    #[error("action for joint {joint} ({name}) is not finite")]
    NonFinite {
        /// Joint index in [`JOINT_NAMES`] order.
        joint: usize,
        /// Joint name.
        name: &'static str,
    },
}

/// Maps a policy action to joint position targets: clip to +-[`ACTION_CLIP`],
/// `DEFAULT_POSE + ACTION_SCALE * action`, then clamp into the joint limits.
///
/// A non-finite action is refused (the caller decides the safe fallback);
/// the output is then untouched.
pub fn action_to_targets(action: &[f32; NUM_JOINTS], targets: &mut [f32; NUM_JOINTS]) -> Result<(), ActionError> {
    if let Some(joint) = action.iter().position(|a| !a.is_finite()) {
        return Err(ActionError::NonFinite { joint, name: JOINT_NAMES[joint] });
    }
    for j in 0..NUM_JOINTS {
        let a = action[j].clamp(-ACTION_CLIP, ACTION_CLIP);
        targets[j] = clamp_to_limits(j, DEFAULT_POSE[j] + ACTION_SCALE * a);
    }
    Ok(())
}

/// Clamps a joint position into the joint's limits. NaN maps to the default
/// pose, so whatever comes out is a position the robot may be sent to.
pub fn clamp_to_limits(joint: usize, q: f32) -> f32 {
    if q.is_nan() { DEFAULT_POSE[joint] } else { q.clamp(Q_MIN[joint], Q_MAX[joint]) }
}

/// PD torque for one joint, clamped to the motor limit.
pub fn pd_torque(joint: usize, q_target: f32, q: f32, dq: f32, kp: f32, kd: f32) -> f32 {
    let tau = kp * (q_target - q) - kd * dq;
    tau.clamp(-TORQUE_LIMIT[joint], TORQUE_LIMIT[joint])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_pose_is_inside_the_limits() {
        for j in 0..NUM_JOINTS {
            assert!(Q_MIN[j] < DEFAULT_POSE[j] && DEFAULT_POSE[j] < Q_MAX[j], "{}", JOINT_NAMES[j]);
        }
    }

    #[test]
    fn legs_own_their_joints() {
        for leg in Leg::ALL {
            assert!(JOINT_NAMES[leg.first_joint()].starts_with(leg.prefix()));
            assert!(JOINT_NAMES[leg.first_joint()].ends_with("hip"));
            assert!(JOINT_NAMES[leg.first_joint() + 2].ends_with("calf"));
        }
        assert_eq!(DEFAULT_POSE[Leg::FrontLeft.first_joint()], 0.1);
        assert_eq!(DEFAULT_POSE[Leg::RearRight.first_joint()], -0.1);
    }

    #[test]
    fn zero_action_is_the_default_pose() {
        let mut t = [0.0; NUM_JOINTS];
        action_to_targets(&[0.0; NUM_JOINTS], &mut t).unwrap();
        assert_eq!(t, DEFAULT_POSE);
    }

    #[test]
    fn targets_are_scaled_and_clamped() {
        let mut action = [0.0; NUM_JOINTS];
        action[1] = 1.0; // FL thigh: 0.8 + 0.25
        action[2] = -1e9; // FL calf: clipped, then clamped to the lower limit
        action[3] = 1e9; // FR hip: clamped to the upper limit
        let mut t = [0.0; NUM_JOINTS];
        action_to_targets(&action, &mut t).unwrap();
        assert!((t[1] - 1.05).abs() < 1e-6);
        assert_eq!(t[2], Q_MIN[2]);
        assert_eq!(t[3], Q_MAX[3]);
    }

    #[test]
    fn non_finite_action_is_refused_and_output_untouched() {
        let mut action = [0.0; NUM_JOINTS];
        action[7] = f32::NAN;
        let mut t = [42.0; NUM_JOINTS];
        let err = action_to_targets(&action, &mut t).unwrap_err();
        assert_eq!(err, ActionError::NonFinite { joint: 7, name: "RL_thigh" });
        assert_eq!(t, [42.0; NUM_JOINTS]);
        action[7] = f32::INFINITY;
        assert!(action_to_targets(&action, &mut t).is_err());
    }

    #[test]
    fn clamp_maps_nan_to_default() {
        assert_eq!(clamp_to_limits(5, f32::NAN), DEFAULT_POSE[5]);
        assert_eq!(clamp_to_limits(5, f32::NEG_INFINITY), Q_MIN[5]);
    }

    #[test]
    fn pd_torque_respects_motor_limits() {
        assert_eq!(pd_torque(0, 10.0, 0.0, 0.0, KP, KD), TORQUE_LIMIT[0]);
        assert_eq!(pd_torque(2, -10.0, 0.0, 0.0, KP, KD), -TORQUE_LIMIT[2]);
        assert!((pd_torque(1, 0.1, 0.0, 1.0, KP, KD) - (2.0 - 0.5)).abs() < 1e-6);
    }
}
