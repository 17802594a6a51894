//! The objects to collect: the training cube and the paper's four test
//! objects, as compound primitive colliders rescaled to fit the scoop
//! (13.5 x 16.5 x 7.5 cm), with the paper's masses.

use rapier3d::prelude::*;

/// Which object.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ObjectKind {
    /// 4 cm cube, 96 g: the training object.
    Cube,
    /// Small bucket (open cylinder, octagonal staves), 80 g.
    Bucket,
    /// Mug with a handle, 80 g.
    Mug,
    /// Foam brick, 30 g.
    FoamBrick,
    /// Potted meat can (rounded box), 220 g.
    PottedMeatCan,
}

impl ObjectKind {
    /// All objects, training cube first.
    pub const ALL: [ObjectKind; 5] =
        [ObjectKind::Cube, ObjectKind::Bucket, ObjectKind::Mug, ObjectKind::FoamBrick, ObjectKind::PottedMeatCan];

    /// Mass, kg (paper, section 4).
    pub const fn mass(self) -> f32 {
        match self {
            ObjectKind::Cube => 0.096,
            ObjectKind::Bucket | ObjectKind::Mug => 0.080,
            ObjectKind::FoamBrick => 0.030,
            ObjectKind::PottedMeatCan => 0.220,
        }
    }

    /// Friction and restitution. Stated per object because the materials
    /// differ: wooden cube, plastic bucket, ceramic mug, foam, tin.
    pub const fn material(self) -> crate::physics::model::Material {
        use crate::physics::model::Material;
        match self {
            ObjectKind::Cube => Material { friction: 0.5, restitution: 0.1 },
            ObjectKind::Bucket => Material { friction: 0.4, restitution: 0.1 },
            ObjectKind::Mug => Material { friction: 0.4, restitution: 0.15 },
            ObjectKind::FoamBrick => Material { friction: 0.8, restitution: 0.05 },
            ObjectKind::PottedMeatCan => Material { friction: 0.35, restitution: 0.1 },
        }
    }

    /// Height of the object's centre above the ground when resting upright,
    /// m (used to place it).
    pub fn rest_height(self) -> f32 {
        match self {
            ObjectKind::Cube => 0.02,
            ObjectKind::Bucket => BUCKET.1,
            ObjectKind::Mug => MUG.1,
            ObjectKind::FoamBrick => 0.02,
            ObjectKind::PottedMeatCan => 0.025,
        }
    }

    /// Parses a name ("cube", "bucket", "mug", "foam_brick", "potted_meat_can").
    pub fn from_name(name: &str) -> Option<Self> {
        Some(match name {
            "cube" => ObjectKind::Cube,
            "bucket" => ObjectKind::Bucket,
            "mug" => ObjectKind::Mug,
            "foam_brick" => ObjectKind::FoamBrick,
            "potted_meat_can" => ObjectKind::PottedMeatCan,
            _ => return None,
        })
    }

    /// The collision shape, centred near the object's centre of volume.
    pub fn shape(self) -> SharedShape {
        match self {
            ObjectKind::Cube => SharedShape::cuboid(0.02, 0.02, 0.02),
            ObjectKind::Bucket => open_cylinder(BUCKET.0, BUCKET.1, 0.004, None),
            ObjectKind::Mug => open_cylinder(MUG.0, MUG.1, 0.005, Some(0.018)),
            // YCB foam brick 7.5 x 5 x 5 cm, rescaled to 6 x 4 x 4 cm.
            ObjectKind::FoamBrick => SharedShape::cuboid(0.03, 0.02, 0.02),
            // YCB potted meat can 10 x 6 x 8.3 cm, rescaled to 8 x 4.6 x 5 cm,
            // lying on its side, with rounded edges.
            ObjectKind::PottedMeatCan => SharedShape::round_cuboid(0.036, 0.019, 0.021, 0.004),
        }
    }

    /// Builds the collider for this object (mass set, material set).
    pub fn collider(self) -> ColliderBuilder {
        let m = self.material();
        ColliderBuilder::new(self.shape()).mass(self.mass()).friction(m.friction).restitution(m.restitution)
    }
}

/// Bucket: outer radius and half height, m (rescaled to a 7 cm wide, 6 cm
/// tall pail).
const BUCKET: (f32, f32) = (0.035, 0.03);
/// Mug: outer radius and half height, m (6 cm wide, 6.4 cm tall).
const MUG: (f32, f32) = (0.03, 0.032);

/// An open-topped cylinder as a compound: a bottom disc and eight wall
/// staves (an octagon), plus an optional handle sticking out along +x of the
/// given reach (three small cuboids forming a "C").
fn open_cylinder(radius: f32, half_height: f32, wall: f32, handle: Option<f32>) -> SharedShape {
    let mut parts: Vec<(Pose, SharedShape)> = Vec::with_capacity(12);
    // Cylinders in rapier stand along y; the object stands along z.
    let upright = Rotation::from_rotation_x(core::f32::consts::FRAC_PI_2);
    parts.push((
        Pose::from_parts(Vec3::new(0.0, 0.0, -half_height + wall * 0.5), upright),
        SharedShape::cylinder(wall * 0.5, radius),
    ));
    let n = 8;
    let side = 2.0 * radius * (core::f32::consts::PI / n as f32).tan();
    for i in 0..n {
        let a = i as f32 * core::f32::consts::TAU / n as f32;
        let r = radius - wall * 0.5;
        parts.push((
            Pose::from_parts(Vec3::new(r * a.cos(), r * a.sin(), 0.0), Rotation::from_rotation_z(a)),
            SharedShape::cuboid(wall * 0.5, side * 0.5, half_height),
        ));
    }
    if let Some(reach) = handle {
        let t = 0.004;
        let h = half_height * 0.6;
        let x0 = radius + reach * 0.5;
        parts.push((Pose::from_translation(Vec3::new(x0, 0.0, h)), SharedShape::cuboid(reach * 0.5, t, t)));
        parts.push((Pose::from_translation(Vec3::new(x0, 0.0, -h)), SharedShape::cuboid(reach * 0.5, t, t)));
        parts.push((Pose::from_translation(Vec3::new(radius + reach, 0.0, 0.0)), SharedShape::cuboid(t, t, h + t)));
    }
    SharedShape::compound(parts)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn objects_fit_the_scoop() {
        for k in ObjectKind::ALL {
            let aabb = k.shape().compute_local_aabb();
            let ext = aabb.maxs - aabb.mins;
            // Footprint must fit the 13.5 x 16.5 cm floor, height the 7.5 cm walls.
            assert!(ext.x < 0.12 && ext.y < 0.12 && ext.z < 0.075, "{k:?}: {ext:?}");
            let c = k.collider().build();
            assert!((c.mass() - k.mass()).abs() < 1e-6, "{k:?}");
            assert!((k.rest_height() + aabb.mins.z).abs() < 1e-3, "{k:?} rests at {}", aabb.mins.z);
        }
        assert_eq!(ObjectKind::from_name("mug"), Some(ObjectKind::Mug));
    }
}
