//! Whether robots stepped together in one rapier pipeline cost less per
//! robot than one pipeline each (how `VecEnv` steps them now).
//!
//! Why: in `sim/tools/profile.sh` about half of a physics step goes to
//! rapier's scalar joint solver. Rapier 0.36 solves a colour of
//! body-disjoint joints in SIMD lanes only when the colour holds at least
//! 64 joints (`JOINT_BATCH * LAYOUT_REF_WORKERS / 2` in its
//! `staged_island_solver`); one robot's colours hold 4. Robots 3 m apart
//! in one pipeline never touch but share the solver's colours.
//!
//! Each robot is the simulator's own build (`physics::build::build`),
//! copied into the shared sets; every joint gets the same seeded random
//! torques plus damping in both set-ups, so both run the same kind of
//! motion (not the same trajectories: the solver's order differs).
//!
//! ```text
//! cargo run -p scoop-sim --release --example shared_pipeline_bench -- --robots 64 --steps 400
//! ```

use clap::Parser;
use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};
use rapier3d::prelude::*;
use scoop_sim::physics::build::{self, BuildSpec, Handles, Physics, joint_axis};
use scoop_toss::robot::{DEFAULT_POSE, KD, KP, NUM_JOINTS, TORQUE_LIMIT, pd_torque};

#[derive(Parser)]
struct Args {
    /// Robots.
    #[arg(long, default_value_t = 64)]
    robots: usize,
    /// Physics steps (5 ms) timed, after as many untimed.
    #[arg(long, default_value_t = 400)]
    steps: usize,
    /// Random offset of each joint's PD target from the default pose, rad
    /// (uniform, redrawn every physics step).
    #[arg(long, default_value_t = 0.3)]
    offset: f32,
    /// Solver iterations (the training worlds use 4).
    #[arg(long, default_value_t = 4)]
    solver_iterations: usize,
}

/// One robot's bodies, as handles into whichever sets hold it.
#[derive(Clone, Copy)]
struct Robot {
    trunk: RigidBodyHandle,
    child: [RigidBodyHandle; NUM_JOINTS],
    parent: [RigidBodyHandle; NUM_JOINTS],
    /// Each joint's child rotation in its parent's frame at the default pose.
    rest: [Rotation; NUM_JOINTS],
}

impl Robot {
    fn new(
        bodies: &RigidBodySet,
        trunk: RigidBodyHandle,
        child: [RigidBodyHandle; NUM_JOINTS],
        parent: [RigidBodyHandle; NUM_JOINTS],
    ) -> Self {
        let rest = core::array::from_fn(|j| bodies[parent[j]].rotation().inverse() * *bodies[child[j]].rotation());
        Self { trunk, child, parent, rest }
    }

    /// The simulator's PD torques (Kp 20, Kd 0.5, clamped) towards the
    /// default pose plus a random offset per joint, applied to child and
    /// parent as the simulator does.
    fn drive(&self, bodies: &mut RigidBodySet, rng: &mut Xoshiro256PlusPlus, amplitude: f32) {
        for j in 0..NUM_JOINTS {
            bodies[self.child[j]].reset_torques(true);
            bodies[self.parent[j]].reset_torques(true);
        }
        for j in 0..NUM_JOINTS {
            let (p, c) = (&bodies[self.parent[j]], &bodies[self.child[j]]);
            let relative = p.rotation().inverse() * *c.rotation() * self.rest[j].inverse();
            let q = DEFAULT_POSE[j] + relative.to_scaled_axis().dot(joint_axis(j));
            let axis = p.rotation() * joint_axis(j);
            let dq = (c.angvel() - p.angvel()).dot(axis);
            let target = DEFAULT_POSE[j] + rng.random_range(-amplitude..amplitude);
            let lim = TORQUE_LIMIT[j];
            let tau = pd_torque(j, target, q, dq, KP, KD).clamp(-lim, lim);
            bodies[self.child[j]].add_torque(axis * tau, true);
            bodies[self.parent[j]].add_torque(-axis * tau, true);
        }
    }
}

fn spec(k: usize) -> BuildSpec {
    BuildSpec {
        // 3 m apart on a grid inside the 100 m ground.
        trunk: Pose::from_translation(Vec3::new(3.0 * (k % 30) as f32 - 45.0, 3.0 * (k / 30) as f32 - 45.0, 0.33)),
        q: DEFAULT_POSE,
        objects: Vec::new(),
        armature: scoop_sim::SceneConfig::default().armature,
        dynamics: Default::default(),
    }
}

/// Copies robot `src` (and, for the first, its ground) into `dst`.
fn merge(dst: &mut Physics, src: &Physics, h: &Handles, with_ground: bool) -> Robot {
    let mut map = std::collections::HashMap::new();
    for (old, b) in src.bodies.iter() {
        map.insert(old, dst.bodies.insert(b.clone()));
    }
    for (old, c) in src.colliders.iter() {
        match c.parent() {
            Some(parent) => {
                dst.colliders.insert_with_parent(c.clone(), map[&parent], &mut dst.bodies);
            }
            None if with_ground && old == h.ground => {
                dst.colliders.insert(c.clone());
            }
            None => {}
        }
    }
    for (_, j) in src.impulse_joints.iter() {
        dst.impulse_joints.insert(map[&j.body1()], map[&j.body2()], j.data, true);
    }
    Robot::new(&dst.bodies, map[&h.trunk], h.child.map(|b| map[&b]), h.parent.map(|b| map[&b]))
}

fn main() {
    let a = Args::parse();
    let params = build::integration_parameters(a.solver_iterations);
    let built: Vec<(Physics, Handles)> = (0..a.robots).map(|k| build::build(&spec(k))).collect();

    // One pipeline per robot.
    let mut separate: Vec<(PhysicsPipeline, Physics, Robot, Xoshiro256PlusPlus)> = (0..a.robots)
        .map(|k| {
            let (p, h) = build::build(&spec(k));
            let r = Robot::new(&p.bodies, h.trunk, h.child, h.parent);
            (PhysicsPipeline::new(), p, r, Xoshiro256PlusPlus::seed_from_u64(k as u64))
        })
        .collect();
    // All robots in one pipeline.
    let (mut shared, _) = build::build(&spec(0));
    shared = Physics {
        bodies: RigidBodySet::new(),
        colliders: ColliderSet::new(),
        impulse_joints: ImpulseJointSet::new(),
        ..shared
    };
    let robots: Vec<Robot> = built.iter().enumerate().map(|(k, (p, h))| merge(&mut shared, p, h, k == 0)).collect();
    let mut rngs: Vec<_> = (0..a.robots).map(|k| Xoshiro256PlusPlus::seed_from_u64(k as u64)).collect();
    let mut pipeline = PhysicsPipeline::new();

    let mut time_separate = |n: usize| {
        let t = std::time::Instant::now();
        for _ in 0..n {
            for (pl, p, r, rng) in separate.iter_mut() {
                r.drive(&mut p.bodies, rng, a.offset);
                build::step(pl, &params, p);
            }
        }
        t.elapsed().as_secs_f64()
    };
    time_separate(a.steps);
    let s = time_separate(a.steps);

    let mut time_shared = |n: usize| {
        let t = std::time::Instant::now();
        for _ in 0..n {
            for (r, rng) in robots.iter().zip(rngs.iter_mut()) {
                r.drive(&mut shared.bodies, rng, a.offset);
            }
            build::step(&mut pipeline, &params, &mut shared);
        }
        t.elapsed().as_secs_f64()
    };
    time_shared(a.steps);
    let t = time_shared(a.steps);

    // What the two ran: the trunks' mean height and the bodies asleep (a
    // sleeping robot would cost nothing and flatter either side).
    let state = |bodies: &RigidBodySet, trunks: &mut dyn Iterator<Item = RigidBodyHandle>| {
        let z: Vec<f32> = trunks.map(|h| bodies[h].translation().z).collect();
        let asleep = bodies.iter().filter(|(_, b)| b.is_sleeping()).count();
        (z.iter().sum::<f32>() / z.len() as f32, asleep)
    };
    let (zs, ss) = separate.iter().fold((0.0, 0), |(z, n), (_, p, r, _)| {
        let (zi, ni) = state(&p.bodies, &mut std::iter::once(r.trunk));
        (z + zi / a.robots as f32, n + ni)
    });
    let (zt, st) = state(&shared.bodies, &mut robots.iter().map(|r| r.trunk));
    let per = |secs: f64| secs * 1e6 / (a.steps * a.robots) as f64;
    println!("{} robots, {} physics steps, {} solver iterations, one thread", a.robots, a.steps, a.solver_iterations);
    println!("| set-up | us per robot physics step |");
    println!("|---|---:|");
    println!("| one pipeline per robot | {:.1} |", per(s));
    println!("| all in one pipeline | {:.1} |", per(t));
    println!("ratio (separate / shared): {:.2}", s / t);
    println!("mean trunk height at the end: {zs:.3} m separate, {zt:.3} m shared; bodies asleep: {ss} and {st}");
    // Whether sharing changes a robot's own trajectory (the solver's order
    // and SIMD lanes differ): the largest trunk position difference.
    let diff = separate
        .iter()
        .zip(&robots)
        .map(|((_, p, r, _), rs)| (p.bodies[r.trunk].translation() - shared.bodies[rs.trunk].translation()).length())
        .fold(0.0f32, f32::max);
    println!("largest trunk position difference between the two: {diff:.2e} m");
}
