//! The paper's success criteria (section 4.2) and fall detection, as pure
//! functions of world quantities, so each can be tested on a constructed
//! case; [`crate::physics::world::World`] evaluates them every physics substep or
//! policy step and accumulates [`EpisodeMetrics`].

use scoop_toss::robot::tray;

/// Approach success radius: scoop centre within 10 cm of the object centre.
pub const APPROACH_RADIUS: f32 = 0.10;

/// Contact force between the scoop's inner bottom and the object above
/// which "a contact force is detected", N. Predicted (speculative) contacts
/// up to 2 cm away exist with zero impulse (rapier's prediction distance), so the metric
/// reads the solver's impulse, not the manifold's existence; 0.05 N is 5%
/// of the lightest object's weight (foam brick, 0.29 N).
pub const SCOOP_FORCE_THRESHOLD: f32 = 0.05;

/// Fall: trunk centre below this height, m (standing is ~0.29 m).
pub const FALL_HEIGHT: f32 = 0.12;

/// Fall: tilt of the trunk's z axis from vertical above this, rad (60 deg:
/// the toss pitches the trunk, but not that far).
pub const FALL_TILT: f32 = 60.0 * core::f32::consts::PI / 180.0;

/// Down: a trunk tilted more than this from vertical, rad (30 deg), for
/// longer than the episode's `down_limit` is a fall too. A robot can come
/// to rest on a thigh at about 40 degrees of roll, unable to stand up,
/// under [`FALL_TILT`] and above [`FALL_HEIGHT`].
pub const DOWN_TILT: f32 = 30.0 * core::f32::consts::PI / 180.0;

/// The trunk's tilt from vertical, rad, from the gravity direction in the
/// base frame.
pub fn tilt(projected_gravity: [f32; 3]) -> f32 {
    (-projected_gravity[2]).clamp(-1.0, 1.0).acos()
}

/// Whether the trunk is tilted more than [`DOWN_TILT`].
pub fn tilted(projected_gravity: [f32; 3]) -> bool {
    -projected_gravity[2] < DOWN_TILT.cos()
}

/// Approach success.
pub fn approach_reached(scoop_center: [f32; 3], object: [f32; 3]) -> bool {
    dist(scoop_center, object) < APPROACH_RADIUS
}

/// Scoop success: contact force between the scoop floor and the object.
pub fn scoop_contact(force: f32) -> bool {
    force > SCOOP_FORCE_THRESHOLD
}

/// Toss success: the object is higher than the tray centre. The tray centre
/// is the centre of the tray floor (`tray::FLOOR_CENTER`, the point the toss
/// reward's distance is measured to), in world z.
pub fn toss_reached(object_z: f32, tray_center_z: f32) -> bool {
    object_z > tray_center_z
}

/// Load success: the object's centre lies inside the tray's interior volume
/// (29 x 29 cm, from the floor to the wall tops), `object_in_base` being
/// the object centre in the base frame.
pub fn in_tray(object_in_base: [f32; 3]) -> bool {
    let c = tray::FLOOR_CENTER;
    let half = tray::WIDTH * 0.5;
    (object_in_base[0] - c[0]).abs() < half
        && (object_in_base[1] - c[1]).abs() < half
        && object_in_base[2] > c[2]
        && object_in_base[2] < c[2] + tray::WALL_HEIGHT
}

/// Fall: trunk too low, too tilted, or touching the ground.
/// `projected_gravity` is gravity's unit direction in the base frame.
pub fn fallen(trunk_height: f32, projected_gravity: [f32; 3], trunk_ground_contact: bool) -> bool {
    trunk_ground_contact || trunk_height < FALL_HEIGHT || -projected_gravity[2] < FALL_TILT.cos()
}

/// Euclidean distance.
pub fn dist(a: [f32; 3], b: [f32; 3]) -> f32 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// What happened so far in an episode, for the target object. Times are in
/// seconds from the episode start (first time the criterion held).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EpisodeMetrics {
    /// Approach success time.
    pub approach: Option<f32>,
    /// Scoop success time.
    pub scoop: Option<f32>,
    /// Toss success time.
    pub toss: Option<f32>,
    /// Load success time.
    pub load: Option<f32>,
    /// Toss height: the maximum height of the object's centre above the
    /// ground during the episode, m.
    pub toss_height: f32,
    /// Whether the robot fell.
    pub fell: bool,
    /// Objects loaded so far (meta-policy scenes).
    pub loaded_objects: u32,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn approach() {
        assert!(approach_reached([0.0, 0.0, 0.0], [0.09, 0.0, 0.0]));
        assert!(!approach_reached([0.0, 0.0, 0.0], [0.0, 0.08, 0.07]));
    }

    #[test]
    fn scoop_force() {
        assert!(scoop_contact(0.9));
        assert!(!scoop_contact(0.0));
    }

    #[test]
    fn toss() {
        assert!(toss_reached(0.40, 0.36));
        assert!(!toss_reached(0.02, 0.36));
    }

    #[test]
    fn tray_interior() {
        let c = tray::FLOOR_CENTER;
        assert!(in_tray([c[0], c[1], c[2] + 0.02]));
        assert!(in_tray([c[0] + 0.14, c[1] - 0.14, c[2] + 0.06]));
        assert!(!in_tray([c[0] + 0.16, c[1], c[2] + 0.02]));
        assert!(!in_tray([c[0], c[1], c[2] - 0.01]));
        assert!(!in_tray([c[0], c[1], c[2] + 0.08]));
    }

    #[test]
    fn fall() {
        let up = [0.0, 0.0, -1.0];
        assert!(!fallen(0.29, up, false));
        assert!(fallen(0.10, up, false));
        assert!(fallen(0.29, up, true));
        // Rolled 70 deg.
        let a = 70f32.to_radians();
        assert!(fallen(0.29, [0.0, -a.sin(), -a.cos()], false));
        let a = 30f32.to_radians();
        assert!(!fallen(0.29, [0.0, -a.sin(), -a.cos()], false));
    }
}
