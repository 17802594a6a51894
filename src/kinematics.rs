//! Forward kinematics of the legs in the base frame, used for the scoop
//! centre in the observation and by the simulator's success criteria.
//!
//! Joint axes (Go1): hip about +x, thigh and calf about +y. A positive thigh
//! angle swings the knee backwards; the calf angle is relative to the thigh.

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};

use crate::robot::{Leg, geometry, scoop};

/// Pose of each link of one leg in the base frame.
#[derive(Clone, Copy, Debug)]
pub struct LegPoses {
    /// Hip link (after the hip joint).
    pub hip: Isometry3<f32>,
    /// Thigh link (after the thigh joint).
    pub thigh: Isometry3<f32>,
    /// Calf link (after the knee joint), origin at the knee.
    pub calf: Isometry3<f32>,
}

impl LegPoses {
    /// Foot centre in the base frame.
    pub fn foot(&self) -> Point3<f32> {
        self.calf * Point3::new(0.0, 0.0, -geometry::CALF_LENGTH)
    }
}

/// Position of the hip joint of `leg` in the base frame.
pub fn hip_origin(leg: Leg) -> Vector3<f32> {
    Vector3::new(leg.end() * geometry::HIP_X, leg.side() * geometry::HIP_Y, 0.0)
}

/// Link poses of `leg` for its joint angles `[hip, thigh, calf]`.
pub fn leg_poses(leg: Leg, q: [f32; 3]) -> LegPoses {
    let hip = Isometry3::from_parts(
        Translation3::from(hip_origin(leg)),
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), q[0]),
    );
    let thigh = hip
        * Isometry3::from_parts(
            Translation3::new(0.0, leg.side() * geometry::THIGH_OFFSET, 0.0),
            UnitQuaternion::from_axis_angle(&Vector3::y_axis(), q[1]),
        );
    let calf = thigh
        * Isometry3::from_parts(
            Translation3::new(0.0, 0.0, -geometry::THIGH_LENGTH),
            UnitQuaternion::from_axis_angle(&Vector3::y_axis(), q[2]),
        );
    LegPoses { hip, thigh, calf }
}

/// Foot centre of `leg` in the base frame.
pub fn foot_position(leg: Leg, q: [f32; 3]) -> Point3<f32> {
    leg_poses(leg, q).foot()
}

/// Scoop centre in the base frame, from the FR leg's joint angles.
pub fn scoop_center(q_fr: [f32; 3]) -> Point3<f32> {
    let c = scoop::CENTER;
    leg_poses(Leg::FrontRight, q_fr).calf * Point3::new(c[0], c[1], c[2])
}

/// Scoop centre in the base frame from the full joint vector (joint order of
/// [`crate::robot::JOINT_NAMES`]).
pub fn scoop_center_from_joints(q: &[f32; crate::robot::NUM_JOINTS]) -> Point3<f32> {
    let j = Leg::FrontRight.first_joint();
    scoop_center([q[j], q[j + 1], q[j + 2]])
}

/// Scoop tip (the far end of the floor, its lip) in the base frame at the
/// default pose, m.
pub fn default_scoop_tip() -> [f32; 3] {
    let j = Leg::FrontRight.first_joint();
    let d = crate::robot::DEFAULT_POSE;
    let calf = leg_poses(Leg::FrontRight, [d[j], d[j + 1], d[j + 2]]).calf;
    let (m, f, s) = (scoop::MOUNT, scoop::FLOOR_DIR, scoop::SIDE_WIDTH);
    let p = calf * Point3::new(m[0] + f[0] * s, m[1] + f[1] * s, m[2] + f[2] * s);
    [p.x, p.y, p.z]
}

/// Where an object should lie for scoop_toss, horizontally in the base
/// frame (x ahead, y left), m: 5 cm ahead of [`default_scoop_tip`], the
/// centre of scoop_toss's training placements. The approach expert's
/// arrival rule and the hand-over selector ([`crate::handover`]) both aim
/// the object here.
pub fn ready_point() -> [f32; 2] {
    let tip = default_scoop_tip();
    [tip[0] + 0.05, tip[1]]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::DEFAULT_POSE;

    fn close(a: Point3<f32>, b: [f32; 3]) {
        let d = (a.coords - Vector3::from(b)).norm();
        assert!(d < 1e-5, "{a:?} vs {b:?} (off by {d})");
    }

    #[test]
    fn straight_leg_points_down() {
        // All joints zero: foot = hip + lateral offset + both links straight down.
        close(foot_position(Leg::FrontRight, [0.0; 3]), [0.1881, -0.04675 - 0.08, -0.426]);
        close(foot_position(Leg::RearLeft, [0.0; 3]), [-0.1881, 0.04675 + 0.08, -0.426]);
    }

    #[test]
    fn thigh_at_right_angle_swings_the_leg_back() {
        // Thigh +pi/2: the thigh points backwards (-x), the calf continues it.
        let p = foot_position(Leg::FrontLeft, [0.0, core::f32::consts::FRAC_PI_2, 0.0]);
        close(p, [0.1881 - 0.426, 0.12675, 0.0]);
        // Knee at -pi/2 relative to the thigh: the calf points down again.
        let p = foot_position(Leg::FrontLeft, [0.0, core::f32::consts::FRAC_PI_2, -core::f32::consts::FRAC_PI_2]);
        close(p, [0.1881 - 0.213, 0.12675, -0.213]);
    }

    #[test]
    fn hip_abduction_rotates_about_x() {
        // Hip +pi/2 on the right leg: the leg (pointing down) now points +y,
        // the outward offset (-y) now points -z.
        let p = foot_position(Leg::FrontRight, [core::f32::consts::FRAC_PI_2, 0.0, 0.0]);
        close(p, [0.1881, -0.04675 + 0.426, -0.08]);
    }

    #[test]
    fn default_pose_stands_at_about_thirty_centimetres() {
        for leg in Leg::ALL {
            let j = leg.first_joint();
            let foot = foot_position(leg, [DEFAULT_POSE[j], DEFAULT_POSE[j + 1], DEFAULT_POSE[j + 2]]);
            // Hand-computed: z = -0.213 (cos 0.8 + cos 0.7) for the front legs.
            let (t, c) = (DEFAULT_POSE[j + 1], DEFAULT_POSE[j + 2]);
            let z = -0.213 * (t.cos() + (t + c).cos());
            let x = -0.213 * (t.sin() + (t + c).sin());
            let y_in_hip = leg.side() * 0.08;
            let hip = DEFAULT_POSE[j];
            let expect_y = leg.side() * 0.04675 + y_in_hip * hip.cos() - z * hip.sin();
            let expect_z = y_in_hip * hip.sin() + z * hip.cos();
            close(foot, [leg.end() * 0.1881 + x, expect_y, expect_z]);
            assert!((-0.33..-0.28).contains(&foot.z), "{leg:?} foot at {foot:?}");
        }
    }

    #[test]
    fn scoop_center_at_default_pose_is_in_front_and_low() {
        let j = Leg::FrontRight.first_joint();
        let q = [DEFAULT_POSE[j], DEFAULT_POSE[j + 1], DEFAULT_POSE[j + 2]];
        let c = scoop_center(q);
        // Hand-computed in the leg plane (hip angle 0): knee at thigh 0.8,
        // floor midpoint 0.21 m down the calf then 0.0825 m along the floor.
        let q0 = [0.0, q[1], q[2]];
        let c0 = scoop_center(q0);
        let pitch = q[1] + q[2];
        let knee = (-0.213 * q[1].sin(), -0.213 * q[1].cos());
        let local = (scoop::CENTER[0], scoop::CENTER[2]);
        let x = knee.0 + local.0 * pitch.cos() + local.1 * pitch.sin();
        let z = knee.1 - local.0 * pitch.sin() + local.1 * pitch.cos();
        close(c0, [0.1881 + x, -0.04675 - 0.08, z]);
        // In front of the front hips, below the trunk, on the right side.
        assert!(c.x > 0.2 && c.z < -0.25 && c.y < -0.08, "{c:?}");
        assert_eq!(scoop_center_from_joints(&DEFAULT_POSE), c);
    }
}
