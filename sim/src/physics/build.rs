//! Builds one rapier3d world: ground, the robot (trunk + 12 links joined by
//! revolute impulse joints), scoop and tray compound-attached to their
//! bodies, and the objects.
//!
//! World frame: z up, gravity -9.81 z, ground top face at z = 0.

use rapier3d::prelude::*;
use scoop_toss::kinematics::{hip_origin, leg_poses};
use scoop_toss::robot::{Leg, NUM_JOINTS, Q_MAX, Q_MIN, geometry};

use crate::physics::model::{self, Inertial, Material};
use crate::physics::objects::ObjectKind;

/// Collision group of the ground.
pub const GROUP_GROUND: Group = Group::GROUP_1;
/// Collision group of every robot collider (links, scoop, tray). Robot parts
/// do not collide with each other: the legs of a Go1 cannot reach each other
/// in the poses the tasks use, the scoop passing through the tray would only
/// happen in poses that fall anyway, and skipping those pairs keeps the
/// solver cheap.
pub const GROUP_ROBOT: Group = Group::GROUP_2;
/// Collision group of the objects (collide with everything, each other too).
pub const GROUP_OBJECT: Group = Group::GROUP_3;

/// All physics state of one world that changes while stepping. Cloning it is
/// a full snapshot: continuing from a clone is bit-identical to continuing
/// from the original (contact warm-start impulses included).
#[derive(Clone)]
pub struct Physics {
    /// Rigid bodies.
    pub bodies: RigidBodySet,
    /// Colliders.
    pub colliders: ColliderSet,
    /// The 12 revolute joints.
    pub impulse_joints: ImpulseJointSet,
    /// Unused (kept empty): the robot's joints are impulse joints.
    pub multibody_joints: MultibodyJointSet,
    /// Soft bodies (unused, required by the pipeline).
    pub soft_bodies: SoftBodySet,
    /// Active/sleeping sets.
    pub islands: IslandManager,
    /// Broad phase.
    pub broad_phase: BroadPhaseBvh,
    /// Narrow phase: contact manifolds and their warm-start impulses.
    pub narrow_phase: NarrowPhase,
    /// CCD workspace (CCD is switched off, see [`integration_parameters`]).
    pub ccd: CCDSolver,
}

/// One object in a world.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ObjectHandles {
    /// Which object.
    pub kind: ObjectKind,
    /// Its body.
    pub body: RigidBodyHandle,
    /// Its (single, possibly compound) collider.
    pub collider: ColliderHandle,
}

/// Handles to the parts the simulator reads and drives.
#[derive(Clone, Debug, PartialEq)]
pub struct Handles {
    /// The trunk (base) body.
    pub trunk: RigidBodyHandle,
    /// The trunk's box collider (fall detection: trunk touching the ground).
    pub trunk_collider: ColliderHandle,
    /// The ground collider.
    pub ground: ColliderHandle,
    /// For joint j (contract order): the body it moves (child link).
    pub child: [RigidBodyHandle; NUM_JOINTS],
    /// For joint j: the body it hangs from (parent link).
    pub parent: [RigidBodyHandle; NUM_JOINTS],
    /// For joint j: the impulse joint.
    pub joints: [ImpulseJointHandle; NUM_JOINTS],
    /// The foot colliders, leg order.
    pub feet: [ColliderHandle; 4],
    /// Scoop plates: `[floor, side +y, side -y, back]`; `scoop[0]` is the
    /// inner bottom surface of the scoop-success metric.
    pub scoop: [ColliderHandle; 4],
    /// Tray plates: `[floor, walls...]`.
    pub tray: [ColliderHandle; 5],
    /// The objects, in the scene's order.
    pub objects: Vec<ObjectHandles>,
}

impl Handles {
    /// The FR calf body (carries the scoop).
    pub fn scoop_body(&self) -> RigidBodyHandle {
        self.child[Leg::FrontRight.first_joint() + 2]
    }
    /// The inner bottom surface of the scoop.
    pub fn scoop_floor(&self) -> ColliderHandle {
        self.scoop[0]
    }
}

/// Axis of joint j in both link frames: hips about x, thighs and calves
/// about y (scoop_toss::kinematics).
pub fn joint_axis(j: usize) -> Vec3 {
    if j.is_multiple_of(3) { Vec3::X } else { Vec3::Y }
}

/// The solver settings every world uses, with `solver_iterations` iterations.
pub fn integration_parameters(solver_iterations: usize) -> IntegrationParameters {
    IntegrationParameters {
        dt: scoop_toss::robot::PHYSICS_DT,
        num_solver_iterations: solver_iterations,
        // CCD off everywhere (it cost more, and it made the thin
        // scoop walls tunnel more, not less); speculative contacts
        // (prediction distance 2 cm) catch the toss instead.
        max_ccd_substeps: 0,
        // Friction: rapier's default Simplified model. Coulomb (one friction
        // row per contact point) gave the same stand height/drift and the
        // same toss (trunk yaw 65 vs 66 deg) at more cost.
        ..IntegrationParameters::default()
    }
}

/// Standard gravity, m/s^2, along world -z.
pub const GRAVITY: f32 = 9.81;

/// One physics step of everything in `p` under [`GRAVITY`], with the scoop
/// floor's contact hook ([`ScoopHooks`]): how every world steps.
pub fn step(pipeline: &mut PhysicsPipeline, params: &IntegrationParameters, p: &mut Physics) {
    pipeline.step(
        Vec3::new(0.0, 0.0, -GRAVITY),
        params,
        &mut p.islands,
        &mut p.broad_phase,
        &mut p.narrow_phase,
        &mut p.bodies,
        &mut p.colliders,
        &mut p.impulse_joints,
        &mut p.multibody_joints,
        &mut p.soft_bodies,
        &mut p.ccd,
        &ScoopHooks { prediction: SCOOP_FLOOR_PREDICTION, dt: params.dt },
        &(),
    );
}

/// Converts a contract (nalgebra) isometry into a rapier (glam) pose.
pub fn to_pose(iso: &nalgebra::Isometry3<f32>) -> Pose {
    let t = iso.translation.vector;
    let q = iso.rotation;
    Pose::from_parts(Vec3::new(t.x, t.y, t.z), Rotation::from_xyzw(q.i, q.j, q.k, q.w))
}

/// Contact prediction distance of the scoop floor plate's pairs, m. The
/// global one (rapier's 2 cm) made contacts between the plate's edge and a
/// cube on the ground before they touched, with a sideways normal, so the
/// lip pushed the cube instead of sliding under it
/// (`examples/ground_scoop_search.rs`).
pub const SCOOP_FLOOR_PREDICTION: f32 = 0.002;

/// Length of the ramp cut into the top face of the scoop floor at the
/// mouth, m: the floor thins from 6 mm to 0.5 mm there, a wedge the cube can
/// ride up instead of a square edge it is pushed by.
pub const SCOOP_LIP_RAMP: f32 = 0.02;

/// Physics hooks: the pairs of colliders flagged with
/// `ActiveHooks::MODIFY_SOLVER_CONTACTS` (the scoop floor) keep only the
/// solver contacts within `prediction` (or that would be within it after one
/// step at the current relative normal velocity: rapier's own rule), a
/// per-pair prediction distance smaller than the global one.
pub struct ScoopHooks {
    /// Prediction distance of the hooked pairs, m.
    pub prediction: f32,
    /// Physics step, s.
    pub dt: f32,
}

impl PhysicsHooks for ScoopHooks {
    fn modify_solver_contacts(&self, ctx: &mut ContactModificationContext) {
        let ModifiableContacts::Rigid(m) = &mut ctx.contacts else { return };
        let n = *m.normal;
        let (b1, b2) = (ctx.rigid_body1.map(|h| &ctx.bodies[h]), ctx.rigid_body2.map(|h| &ctx.bodies[h]));
        let (p, dt) = (self.prediction, self.dt);
        m.solver_contacts.retain(|c| {
            if c.dist < p {
                return true;
            }
            let v1 = b1.map(|b| b.velocity_at_point(c.anchor1)).unwrap_or_default();
            let v2 = b2.map(|b| b.velocity_at_point(c.anchor2)).unwrap_or_default();
            c.dist + (v2 - v1).dot(n) * dt < p
        });
    }
}

fn groups(member: Group) -> InteractionGroups {
    let filter = match member {
        m if m == GROUP_GROUND => GROUP_ROBOT | GROUP_OBJECT,
        m if m == GROUP_ROBOT => GROUP_GROUND | GROUP_OBJECT,
        _ => Group::ALL,
    };
    InteractionGroups::new(member, filter, InteractionTestMode::And)
}

fn with_material(c: ColliderBuilder, m: Material) -> ColliderBuilder {
    c.friction(m.friction).restitution(m.restitution)
}

fn link_mass(i: &Inertial, armature: f32) -> MassProperties {
    MassProperties::new(
        Vec3::from(i.com),
        i.mass,
        Vec3::new(i.inertia[0] + armature, i.inertia[1] + armature, i.inertia[2] + armature),
    )
}

/// What to build.
#[derive(Clone, Debug)]
pub struct BuildSpec {
    /// World pose of the trunk.
    pub trunk: Pose,
    /// Joint angles, contract order.
    pub q: [f32; NUM_JOINTS],
    /// Objects and their world poses.
    pub objects: Vec<(ObjectKind, Pose)>,
    /// Armature-like inertia added to each leg link, kg m^2.
    pub armature: f32,
    /// Friction and mass changes from nominal (robustness; nominal builds
    /// exactly the nominal robot).
    pub dynamics: crate::physics::dynamics::Dynamics,
}

/// Builds a world from `spec`.
pub fn build(spec: &BuildSpec) -> (Physics, Handles) {
    let mut bodies = RigidBodySet::new();
    let mut colliders = ColliderSet::new();
    let mut joints = ImpulseJointSet::new();

    // Ground: a thick box rather than a half-space so that its AABB is
    // finite for the broad phase.
    let ground = colliders.insert(
        with_material(ColliderBuilder::cuboid(50.0, 50.0, 0.5), model::GROUND)
            .translation(Vec3::new(0.0, 0.0, -0.5))
            .collision_groups(groups(GROUP_GROUND)),
    );

    let robot = groups(GROUP_ROBOT);
    // Trunk: mass from the Go1 inertial; the box collider carries none.
    let d = &spec.dynamics;
    let trunk_inertial = model::Inertial {
        mass: model::TRUNK.mass * d.mass_scale + d.payload_kg,
        inertia: model::TRUNK.inertia.map(|i| i * d.mass_scale),
        ..model::TRUNK
    };
    let trunk = bodies.insert(
        RigidBodyBuilder::dynamic().pose(spec.trunk).additional_mass_properties(link_mass(&trunk_inertial, 0.0)),
    );
    let h = model::TRUNK_HALF_EXTENTS;
    let trunk_collider = colliders.insert_with_parent(
        with_material(ColliderBuilder::cuboid(h[0], h[1], h[2]), model::LINK).density(0.0).collision_groups(robot),
        trunk,
        &mut bodies,
    );
    let tray_plates = model::tray_plates();
    let tray = core::array::from_fn(|i| {
        let p = tray_plates[i];
        colliders.insert_with_parent(
            with_material(ColliderBuilder::cuboid(p.half[0], p.half[1], p.half[2]), model::TRAY)
                .translation(Vec3::from(p.center))
                .mass(p.mass)
                .collision_groups(robot),
            trunk,
            &mut bodies,
        )
    });

    let mut child = [trunk; NUM_JOINTS];
    let mut parent = [trunk; NUM_JOINTS];
    let mut joint_handles = [ImpulseJointHandle::invalid(); NUM_JOINTS];
    let mut feet = [ground; 4];
    let mut scoop = [ground; 4];
    for leg in Leg::ALL {
        let j0 = leg.first_joint();
        let poses = leg_poses(leg, [spec.q[j0], spec.q[j0 + 1], spec.q[j0 + 2]]);
        let world = |iso: &nalgebra::Isometry3<f32>| spec.trunk * to_pose(iso);
        let hip = bodies.insert(
            RigidBodyBuilder::dynamic()
                .pose(world(&poses.hip))
                .additional_mass_properties(link_mass(&model::hip(leg), spec.armature)),
        );
        let (r, hh) = model::HIP_CYLINDER;
        colliders.insert_with_parent(
            with_material(ColliderBuilder::cylinder(hh, r), model::LINK).density(0.0).collision_groups(robot),
            hip,
            &mut bodies,
        );
        let thigh = bodies.insert(
            RigidBodyBuilder::dynamic()
                .pose(world(&poses.thigh))
                .additional_mass_properties(link_mass(&model::thigh(leg), spec.armature)),
        );
        let s = model::THIGH_HALF_SECTION;
        let l = geometry::THIGH_LENGTH;
        colliders.insert_with_parent(
            with_material(ColliderBuilder::cuboid(s[0], s[1], l * 0.5), model::LINK)
                .translation(Vec3::new(0.0, 0.0, -l * 0.5))
                .density(0.0)
                .collision_groups(robot),
            thigh,
            &mut bodies,
        );
        let calf = bodies.insert(
            RigidBodyBuilder::dynamic()
                .pose(world(&poses.calf))
                .additional_mass_properties(link_mass(&model::calf(), spec.armature)),
        );
        let lc = geometry::CALF_LENGTH;
        colliders.insert_with_parent(
            with_material(
                ColliderBuilder::capsule_from_endpoints(
                    Vec3::new(0.0, 0.0, -0.02),
                    Vec3::new(0.0, 0.0, -lc + geometry::FOOT_RADIUS),
                    model::CALF_RADIUS,
                ),
                model::LINK,
            )
            .density(0.0)
            .collision_groups(robot),
            calf,
            &mut bodies,
        );
        // A changed foot friction multiplies with the ground's 1.0, so it is
        // the effective foot-ground coefficient.
        let foot = match d.foot_friction {
            Some(f) => ColliderBuilder::ball(geometry::FOOT_RADIUS)
                .friction(f)
                .friction_combine_rule(CoefficientCombineRule::Multiply)
                .restitution(model::FOOT.restitution),
            None => with_material(ColliderBuilder::ball(geometry::FOOT_RADIUS), model::FOOT),
        };
        feet[leg as usize] = colliders.insert_with_parent(
            foot.translation(Vec3::new(0.0, 0.0, -lc)).density(0.0).collision_groups(robot),
            calf,
            &mut bodies,
        );
        if leg == Leg::FrontRight {
            let rot = Rotation::from_rotation_y(model::scoop_rotation_angle());
            let plates = model::scoop_plates();
            scoop =
                core::array::from_fn(|i| {
                    let p = plates[i];
                    // Plate 0 is the floor: ramped at the mouth, its contacts
                    // predicted over 2 mm only, and it does not collide with
                    // the ground, so the lip can dip a few mm into it (the
                    // walls' bottoms still rest on it) as a real, thin lip
                    // presses flat on the floor.
                    let shape = if i == 0 {
                        // Floor frame: x along the floor to the mouth, z its normal.
                        let (hx, hy, hz) = (p.half[0], p.half[1], p.half[2]);
                        let pts: Vec<Vec3> = [-hy, hy]
                            .iter()
                            .flat_map(|&y| {
                                [
                                    Vec3::new(-hx, y, hz),
                                    Vec3::new(-hx, y, -hz),
                                    Vec3::new(hx - SCOOP_LIP_RAMP, y, hz),
                                    Vec3::new(hx, y, -hz + 0.0005),
                                    Vec3::new(hx, y, -hz),
                                ]
                            })
                            .collect();
                        ColliderBuilder::convex_hull(&pts).expect("a ramped plate")
                    } else {
                        ColliderBuilder::cuboid(p.half[0], p.half[1], p.half[2])
                    };
                    let mut c = with_material(shape, model::SCOOP)
                        .position(Pose::from_parts(Vec3::from(p.center), rot))
                        .mass(p.mass)
                        .collision_groups(robot);
                    if i == 0 {
                        c = c.active_hooks(ActiveHooks::MODIFY_SOLVER_CONTACTS).collision_groups(
                            InteractionGroups::new(GROUP_ROBOT, GROUP_OBJECT, InteractionTestMode::And),
                        );
                    }
                    colliders.insert_with_parent(c, calf, &mut bodies)
                });
        }
        let anchors = [
            hip_origin(leg),
            nalgebra::Vector3::new(0.0, leg.side() * geometry::THIGH_OFFSET, 0.0),
            nalgebra::Vector3::new(0.0, 0.0, -geometry::THIGH_LENGTH),
        ];
        let chain = [(trunk, hip), (hip, thigh), (thigh, calf)];
        for k in 0..3 {
            let j = j0 + k;
            let a = anchors[k];
            let joint = RevoluteJointBuilder::new(joint_axis(j))
                .local_anchor1(Vec3::new(a.x, a.y, a.z))
                .local_anchor2(Vec3::ZERO)
                .limits([Q_MIN[j], Q_MAX[j]])
                .contacts_enabled(false);
            parent[j] = chain[k].0;
            child[j] = chain[k].1;
            joint_handles[j] = joints.insert(chain[k].0, chain[k].1, joint, true);
        }
    }

    let object_group = groups(GROUP_OBJECT);
    let objects = spec
        .objects
        .iter()
        .map(|&(kind, pose)| {
            let body = bodies.insert(RigidBodyBuilder::dynamic().pose(pose));
            let collider =
                colliders.insert_with_parent(kind.collider().collision_groups(object_group), body, &mut bodies);
            ObjectHandles { kind, body, collider }
        })
        .collect();

    let physics = Physics {
        bodies,
        colliders,
        impulse_joints: joints,
        multibody_joints: MultibodyJointSet::new(),
        soft_bodies: SoftBodySet::new(),
        islands: IslandManager::new(),
        broad_phase: BroadPhaseBvh::new(),
        narrow_phase: NarrowPhase::new(),
        ccd: CCDSolver::new(),
    };
    let handles =
        Handles { trunk, trunk_collider, ground, child, parent, joints: joint_handles, feet, scoop, tray, objects };
    (physics, handles)
}
