//! The robot model: link inertials, collision primitives, materials and the
//! add-ons, as data.
//!
//! Link lengths, joint axes, limits and the add-on geometry come from the
//! contract (`scoop_toss::robot`); this module adds only what the contract
//! does not hold: Go1's published masses, centres of mass and inertias
//! (Unitree `go1_description`, products of inertia dropped: they are below 6%
//! of the diagonal), the primitive collision shapes, friction/restitution and
//! the simulator's solver settings.
//!
//! Why the world is built from these numbers and not by loading a URDF with
//! rapier3d-urdf: the joint frames must equal the contract's kinematics
//! exactly, and typing them a second time into an XML file is a second source
//! of truth. The URDF in `sim/assets/go1_scoop.urdf` is *generated* from this
//! module ([`crate::physics::urdf::to_urdf`]) for other tools (MuJoCo, viewers), and a
//! test fails when the checked-in file no longer matches. rapier3d-urdf would
//! also keep fixed joints (foot, add-ons) as separate bodies welded by
//! constraints, which costs solver time and drifts.

use scoop_toss::robot::{Leg, geometry, scoop, tray};

/// Inertial properties of one rigid link, in the link frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Inertial {
    /// Mass, kg.
    pub mass: f32,
    /// Centre of mass in the link frame, m.
    pub com: [f32; 3],
    /// Principal moments of inertia about the centre of mass, kg m^2 (axes
    /// of the link frame).
    pub inertia: [f32; 3],
}

/// Trunk inertial (Go1: 5.204 kg).
pub const TRUNK: Inertial =
    Inertial { mass: 5.204, com: [0.0223, 0.002, -0.0005], inertia: [0.016_835_22, 0.065_607_11, 0.074_272_07] };

/// Half extents of the trunk collision box (Go1: 0.3762 x 0.0935 x 0.114 m).
pub const TRUNK_HALF_EXTENTS: [f32; 3] = [0.1881, 0.04675, 0.057];

/// Hip link inertial for `leg` (Go1: 0.591 kg; the small COM offsets mirror
/// with the leg's side and end).
pub fn hip(leg: Leg) -> Inertial {
    Inertial {
        mass: 0.591,
        com: [-leg.end() * 0.00541, -leg.side() * 0.00074, 0.000_006],
        inertia: [0.000_374_27, 0.000_635_92, 0.000_457_65],
    }
}

/// Hip collision cylinder (axis along the link's y), radius and half length.
pub const HIP_CYLINDER: (f32, f32) = (0.046, 0.02);

/// Thigh link inertial for `leg` (Go1: 0.92 kg).
pub fn thigh(leg: Leg) -> Inertial {
    Inertial {
        mass: 0.92,
        com: [-0.003468, -leg.side() * 0.018947, -0.032736],
        inertia: [0.005_851_56, 0.005_596_16, 0.001_071_57],
    }
}

/// Thigh collision box half extents (x, y) and it runs along -z over the
/// thigh length (Go1: 0.0245 x 0.034 cross-section).
pub const THIGH_HALF_SECTION: [f32; 2] = [0.017, 0.01225];

/// Calf link inertial with the foot lumped in (Go1: calf 0.131 kg, foot
/// 0.06 kg at the calf end): mass 0.191 kg.
pub fn calf() -> Inertial {
    let (mc, mf) = (0.131f32, 0.06f32);
    let m = mc + mf;
    let zc = -0.122269f32;
    let zf = -geometry::CALF_LENGTH;
    let z = (mc * zc + mf * zf) / m;
    // Parallel-axis terms of the two parts about the combined COM.
    let d = mc * (zc - z).powi(2) + mf * (zf - z).powi(2);
    Inertial {
        mass: m,
        com: [0.006286 * mc / m, 0.0, z],
        inertia: [0.002_939_19 + 9.6e-6 + d, 0.002_955_77 + 9.6e-6 + d, 3.027e-5 + 9.6e-6],
    }
}

/// Calf collision capsule radius (Go1's calf is a 16 mm bar).
pub const CALF_RADIUS: f32 = 0.008;

/// Thickness of the scoop's floor and walls, m: thin plates let a fast cube
/// pass through between substeps (CCD is off, see `build`); 6 mm is what a
/// printed scoop would have anyway.
pub const SCOOP_PLATE: f32 = 0.006;

/// Thickness of the tray floor and walls, m.
pub const TRAY_PLATE: f32 = 0.008;

/// Armature-like rotational inertia added to every leg link about all three
/// axes, kg m^2. Stands in for the reflected rotor inertia a real motor adds
/// and damps impulse-joint hip chatter at few solver iterations.
/// `scoop-sim sweep` (iterations 1-8 x
/// armature 0-0.005) showed no chatter with our own PD torques at any
/// setting (standing hip |dq| < 0.02 rad/s), the same stand height
/// (0.280-0.282 m) and a toss at every setting; 0.002 is kept, the middle
/// of the swept range.
pub const LINK_ARMATURE: f32 = 0.002;

/// Solver iterations per physics step. With this model (`scoop-sim sweep`)
/// 1 and 2 also stand (trunk 0.280/0.281 m vs 0.282 m at 4 and 8), but 4 keeps the
/// margin; the joint solver is ~55% of a step (perf), so 2 would be ~1.4x
/// faster if training needs it.
pub const SOLVER_ITERATIONS: usize = 4;

/// Material of a collider: Coulomb friction and restitution. Rapier combines
/// a pair with the average of both coefficients (its default rule).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Material {
    /// Friction coefficient.
    pub friction: f32,
    /// Restitution coefficient.
    pub restitution: f32,
}

/// Ground: grippy floor so the stance does not slide (MuJoCo needed elliptic
/// cones for the same reason).
pub const GROUND: Material = Material { friction: 1.0, restitution: 0.0 };
/// Feet: Go1's rubber feet.
pub const FOOT: Material = Material { friction: 1.0, restitution: 0.0 };
/// Trunk and legs other than the feet (aluminium/plastic shells).
pub const LINK: Material = Material { friction: 0.4, restitution: 0.0 };
/// The 3D-printed scoop: smooth enough to slide under an object.
pub const SCOOP: Material = Material { friction: 0.4, restitution: 0.0 };
/// The tray: a little grip so loaded objects settle.
pub const TRAY: Material = Material { friction: 0.6, restitution: 0.0 };

/// One collision plate of the scoop in the calf frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plate {
    /// Plate centre in the calf frame, m.
    pub center: [f32; 3],
    /// Half extents along the plate's own axes (x along the floor direction,
    /// y across the calf, z along the floor normal), m.
    pub half: [f32; 3],
    /// Share of the scoop mass, kg.
    pub mass: f32,
}

fn add(a: [f32; 3], b: [f32; 3], s: f32) -> [f32; 3] {
    [a[0] + b[0] * s, a[1] + b[1] * s, a[2] + b[2] * s]
}

/// The scoop plates in the calf frame: floor (index 0, the "inner bottom
/// surface" of the scoop-success metric), two side walls, back wall at the
/// mount end; the mouth (far end of the floor) is open. All plates share the
/// rotation of the floor frame ([`scoop_rotation_angle`] about the calf y).
/// The floor's top face passes through `scoop::MOUNT` and `scoop::CENTER`, so
/// objects rest on exactly the plane the contract describes.
pub fn scoop_plates() -> [Plate; 4] {
    let t = SCOOP_PLATE;
    let (len, wid, h) = (scoop::SIDE_WIDTH, scoop::FRONT_WIDTH, scoop::HEIGHT);
    let n = scoop::FLOOR_NORMAL;
    let d = scoop::FLOOR_DIR;
    let c = scoop::CENTER;
    // Plate areas decide the mass split.
    let areas = [len * wid, len * h, len * h, wid * h];
    let total: f32 = areas.iter().sum();
    let m = |i: usize| scoop::MASS * areas[i] / total;
    let floor = Plate { center: add(c, n, -t * 0.5), half: [len * 0.5, wid * 0.5, t * 0.5], mass: m(0) };
    // Side walls stand on the floor edges, outside the mouth width.
    let wall_mid = add(c, n, h * 0.5);
    let side = |s: f32, i: usize| Plate {
        center: [wall_mid[0], wall_mid[1] + s * (wid * 0.5 + t * 0.5), wall_mid[2]],
        half: [len * 0.5, t * 0.5, h * 0.5],
        mass: m(i),
    };
    let back = Plate {
        center: add(add(scoop::MOUNT, n, h * 0.5), d, -t * 0.5),
        half: [t * 0.5, wid * 0.5 + t, h * 0.5],
        mass: m(3),
    };
    [floor, side(1.0, 1), side(-1.0, 2), back]
}

/// Rotation of the scoop floor frame about the calf's y axis, rad: the
/// rotation that takes the calf x axis onto `scoop::FLOOR_DIR` (and z onto
/// `FLOOR_NORMAL`).
pub fn scoop_rotation_angle() -> f32 {
    // R_y(a) x = (cos a, 0, -sin a) = FLOOR_DIR.
    (-scoop::FLOOR_DIR[2]).atan2(scoop::FLOOR_DIR[0])
}

/// One collision plate of the tray in the base frame (axis aligned).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrayPlate {
    /// Centre in the base frame, m.
    pub center: [f32; 3],
    /// Half extents, m.
    pub half: [f32; 3],
    /// Share of the tray mass, kg.
    pub mass: f32,
}

/// The tray plates in the base frame: floor (top face at
/// `tray::FLOOR_CENTER`), four walls around the `tray::WIDTH` interior.
pub fn tray_plates() -> [TrayPlate; 5] {
    let t = TRAY_PLATE;
    let c = tray::FLOOR_CENTER;
    let (w, h) = (tray::WIDTH, tray::WALL_HEIGHT);
    let areas = [w * w, w * h, w * h, w * h, w * h];
    let total: f32 = areas.iter().sum();
    let m = |i: usize| tray::MASS * areas[i] / total;
    let zw = c[2] + h * 0.5;
    let off = w * 0.5 + t * 0.5;
    [
        TrayPlate { center: [c[0], c[1], c[2] - t * 0.5], half: [w * 0.5 + t, w * 0.5 + t, t * 0.5], mass: m(0) },
        TrayPlate { center: [c[0] + off, c[1], zw], half: [t * 0.5, w * 0.5 + t, h * 0.5], mass: m(1) },
        TrayPlate { center: [c[0] - off, c[1], zw], half: [t * 0.5, w * 0.5 + t, h * 0.5], mass: m(2) },
        TrayPlate { center: [c[0], c[1] + off, zw], half: [w * 0.5, t * 0.5, h * 0.5], mass: m(3) },
        TrayPlate { center: [c[0], c[1] - off, zw], half: [w * 0.5, t * 0.5, h * 0.5], mass: m(4) },
    ]
}

/// Total robot mass with add-ons, kg.
pub fn total_mass() -> f32 {
    let legs: f32 = Leg::ALL.iter().map(|&l| hip(l).mass + thigh(l).mass + calf().mass).sum();
    TRUNK.mass + legs + scoop::MASS + tray::MASS
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn masses_add_up() {
        let s: f32 = scoop_plates().iter().map(|p| p.mass).sum();
        assert!((s - scoop::MASS).abs() < 1e-6);
        let t: f32 = tray_plates().iter().map(|p| p.mass).sum();
        assert!((t - tray::MASS).abs() < 1e-6);
        // Go1 is about 12 kg; with the add-ons about 12.6 kg.
        assert!((12.3..12.9).contains(&total_mass()), "{}", total_mass());
    }

    #[test]
    fn scoop_floor_top_passes_through_the_centre() {
        let f = scoop_plates()[0];
        let n = scoop::FLOOR_NORMAL;
        let top = add(f.center, n, f.half[2]);
        for (t, c) in top.iter().zip(scoop::CENTER) {
            assert!((t - c).abs() < 1e-6);
        }
        let a = scoop_rotation_angle();
        assert!((a - core::f32::consts::FRAC_PI_4).abs() < 1e-6);
    }
}
