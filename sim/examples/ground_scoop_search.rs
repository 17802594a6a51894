//! Can the robot scoop a cube lying on the ground in front of the scoop
//! into the scoop with an open-loop motion? Modes:
//!
//! - search (default, `[samples] [d]`): random exploration, then a (1+1)
//!   evolution strategy, over four keyframes of joint targets (FR hip, thigh,
//!   calf; FL thigh, calf; rear thighs, calves together), linearly
//!   interpolated, from the settled robot with the cube resting on the ground,
//!   its centre `d` (default 5 cm) in front of the scoop tip. It starts from a
//!   hand-made "dive" (scoop raised, rear legs push the trunk forward, lip
//!   down, tilt up). Success: the cube's centre over the floor's footprint,
//!   above the floor and off the ground for the last 0.5 s of 2.6 s, no fall,
//!   and no solver artefact (cube sunk > 3 mm into the ground, or the floor
//!   plate cutting > 4 mm into the cube).
//! - `geometry`: lip height, floor slope and reach at the settled default
//!   stance, rigid kinematics with the foot on the ground, a what-if on the
//!   mount position, and a sweep over FR thigh/calf targets.
//! - `lip [samples]`: the "lip lab": only the ground, the cube and the scoop
//!   plates on a kinematic body that follows a lip path exactly (the best any
//!   controller could do): straight pushes per lip shape, slope and speed,
//!   random tip-then-drop paths and random free waypoint paths.
//! - `push lip len h slope speed [distance]` (lip: asbuilt, thin, bevel) and
//!   `slide`: single lab cases, printed.
//! - `trace d p...`: one robot motion, printed step by step.
//!
//! Lab what-ifs through the environment: `LIP_PREDICTION` (contact
//! prediction distance, m; the simulator's is rapier's 2 cm),
//! `LIP_SCOOP_FRICTION`, `LIP_CUBE_ROUND` (edge radius, m), `LIP_VERBOSE`.
//!
//! `cargo run -p scoop-sim --release --example ground_scoop_search -- [samples] [d]`

use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};
use rapier3d::prelude::*;
use scoop_sim::tasks::scripted::{
    KEY, NK, NP, action_for_targets, keyframe_targets as targets, object_in_scoop as in_scoop,
    object_in_scoop_coords as in_scoop_coords, settle, world_with_cube_in_front,
};
use scoop_sim::{ObjectKind, SceneConfig, World};
use scoop_toss::robot::{DEFAULT_POSE, Q_MAX, Q_MIN, geometry, scoop};

/// FR joint indices.
const FR: usize = 3;

fn main() {
    let arg = std::env::args().nth(1);
    if arg.as_deref() == Some("geometry") {
        geometry_report();
        return;
    }
    if arg.as_deref() == Some("lip") {
        lip_lab(std::env::args().nth(2).and_then(|s| s.parse().ok()).unwrap_or(400));
        return;
    }
    if arg.as_deref() == Some("push") {
        // `push lip len h slope speed [distance]`: one straight push of the
        // lip lab, printed.
        let a: Vec<String> = std::env::args().skip(2).collect();
        let f = |i: usize| a[i].parse::<f32>().expect("a number");
        let lip = match a[0].as_str() {
            "thin" => Lip::Thin(f(1)),
            "bevel" => Lip::Bevel(f(1)),
            _ => Lip::AsBuilt,
        };
        let mut lab = LipLab::new(f(3), 0.01, lip);
        lab.verbose = true;
        let (h, slope, speed) = (f(2), f(3), f(4));
        let d = if a.len() > 5 { f(5) } else { 0.12 };
        let t1 = d / speed;
        let ok = lab.run(&[(0.0, 0.0, h, slope), (t1, d, h, slope), (t1 + 0.3, d, h + 0.05, -20.0)]);
        println!("in the scoop: {ok:?}");
        return;
    }
    if arg.as_deref() == Some("slide") {
        // The cube slid into the resting lip (tipping over it as over a
        // curb), per slope and speed: what the lip accepts when the cube
        // moves rather than the scoop.
        println!("cube sliding into the scoop resting with its lip on the ground (cube starts 3 cm ahead):");
        for slope in [0.0f32, 10.0, 20.0, 30.0] {
            for v in [0.3f32, 0.6, 1.0, 1.5, 2.0, 3.0] {
                let mut lab = LipLab::new(slope, 0.03, Lip::AsBuilt);
                lab.bodies[lab.cube].set_linvel(Vec3::new(-v, 0.0, 0.0), true);
                let ok = lab.run(&[(0.0, 0.0, 0.0, slope), (0.5, 0.0, 0.0, slope), (0.8, 0.0, 0.05, -20.0)]);
                println!("  slope {slope:>4.0} deg, {v:.1} m/s: in the scoop {}", ok.0);
            }
        }
        return;
    }
    if arg.as_deref() == Some("trace") {
        // `trace d p0 p1 ...`: one motion, printed step by step.
        let v: Vec<f32> = std::env::args().skip(2).map(|s| s.parse().expect("a number")).collect();
        let p: [f32; NP] = v[1..].try_into().expect("d and the motion parameters");
        trace(v[0], &p);
        return;
    }
    let samples: usize = arg.and_then(|s| s.parse().ok()).unwrap_or(600);
    let d: f32 = std::env::args().nth(2).and_then(|s| s.parse().ok()).unwrap_or(0.05);
    search(samples, d);
}

/// Scoop floor quantities in the world, from the FR calf body's pose.
struct ScoopPose {
    /// Lowest point of the floor plate's front (mouth) edge above the
    /// ground, m (bottom face corners, plate thickness included).
    lip_low: f32,
    /// Height of the lip on the floor's top face (mid-width), m.
    lip_top: f32,
    /// Floor slope, deg: positive = mouth lower than the mount.
    slope: f32,
    /// Floor roll across the mouth, deg.
    roll: f32,
}

fn calf_pose(w: &World) -> Pose {
    *w.physics().bodies[w.handles().scoop_body()].position()
}

fn scoop_pose(w: &World) -> ScoopPose {
    let calf = calf_pose(w);
    let (m, d, n) = (Vec3::from(scoop::MOUNT), Vec3::from(scoop::FLOOR_DIR), Vec3::from(scoop::FLOOR_NORMAL));
    let lip = m + d * scoop::SIDE_WIDTH;
    let half = Vec3::new(0.0, scoop::FRONT_WIDTH * 0.5, 0.0);
    let bottom = lip - n * scoop_sim::physics::model::SCOOP_PLATE;
    let lip_low = [bottom + half, bottom - half, lip + half, lip - half]
        .iter()
        .map(|&p| calf.transform_point(p).z)
        .fold(f32::MAX, f32::min);
    let dw = calf.rotation * d;
    let across = calf.rotation * Vec3::Y;
    ScoopPose {
        lip_low,
        lip_top: calf.transform_point(lip).z,
        slope: (-dw.z).asin().to_degrees(),
        roll: across.z.asin().to_degrees(),
    }
}

/// Lowest point of the FR foot sphere above the ground, m.
fn fr_foot_height(w: &World) -> f32 {
    calf_pose(w).transform_point(Vec3::new(0.0, 0.0, -geometry::CALF_LENGTH)).z - geometry::FOOT_RADIUS
}

/// The scoop floor plate touches the ground (a contact carrying impulse).
fn scoop_on_ground(w: &World) -> bool {
    let h = w.handles();
    h.scoop
        .iter()
        .any(|&c| w.physics().narrow_phase.contact_pair(h.ground, c).is_some_and(|p| p.total_impulse_magnitude() > 0.0))
}

/// Lowest point of a 4 cm cube with pose `pose` (negative: in the ground),
/// m. A scoop that squeezes the cube through the ground is a solver
/// artefact, not a scoop.
fn cube_lowest(pose: &Pose) -> f32 {
    let r = pose.rotation;
    let down: f32 = [Vec3::X, Vec3::Y, Vec3::Z].iter().map(|&a| (r * a).z.abs()).sum();
    pose.translation.z - 0.02 * down
}

/// Most the cube may sink into the ground and still count, m.
const MAX_SINK: f32 = 0.003;

/// How deep the cube overlaps the floor plate along the floor normal
/// while its centre is over the floor's footprint, m. A legitimately
/// scooped cube rests on the floor (about 0); a plate that cut into or
/// through the cube (a solver artefact of a stiff push) reads centimetres.
fn plate_overlap(calf: &Pose, cube: &Pose) -> f32 {
    let p = calf.inverse_transform_point(cube.translation) - Vec3::from(scoop::MOUNT);
    let n = Vec3::from(scoop::FLOOR_NORMAL);
    let (u, v) = (p.dot(Vec3::from(scoop::FLOOR_DIR)), p.dot(n));
    if !(0.0..scoop::SIDE_WIDTH).contains(&u) || p.y.abs() > scoop::FRONT_WIDTH * 0.5 + 0.02 {
        return 0.0;
    }
    let nw = calf.rotation * n;
    let half: f32 = [Vec3::X, Vec3::Y, Vec3::Z].iter().map(|&a| 0.02 * (cube.rotation * a).dot(nw).abs()).sum();
    let t = scoop_sim::physics::model::SCOOP_PLATE;
    (v + half + t).min(half - v).max(0.0)
}

/// Most the cube may overlap the floor plate and still count, m.
const MAX_OVERLAP: f32 = 0.004;

fn pitch_deg(w: &World) -> f32 {
    let f = w.trunk_pose().rotation * Vec3::X;
    (-f.z).asin().to_degrees()
}

fn geometry_report() {
    let mut w = World::new(SceneConfig::robot_only(), 0);
    settle(&mut w, 50);
    let s = scoop_pose(&w);
    let a = ObjectKind::Cube.shape().compute_local_aabb();
    println!("cube: {:.1} cm edge, {} g", (a.maxs.x - a.mins.x) * 100.0, ObjectKind::Cube.mass() * 1e3);
    let (q, _) = w.joint_state();
    println!(
        "settled default stance: trunk z {:.3} m pitch {:+.1} deg; FR joints {:+.3} {:+.3} {:+.3} (targets {:+.1} {:+.1} {:+.1}); lip (lowest plate corner) {:.1} cm, lip top face {:.1} cm above ground, floor slope {:+.1} deg (+ = mouth down), roll {:+.1} deg, FR foot {:.1} cm",
        w.trunk_pose().translation.z,
        pitch_deg(&w),
        q[FR],
        q[FR + 1],
        q[FR + 2],
        DEFAULT_POSE[FR],
        DEFAULT_POSE[FR + 1],
        DEFAULT_POSE[FR + 2],
        s.lip_low * 100.0,
        s.lip_top * 100.0,
        s.slope,
        s.roll,
        fr_foot_height(&w) * 100.0
    );
    // Kinematics in the calf plane: with the foot sphere on the ground, the
    // lip's height is a function of the calf's world pitch alone.
    println!("\nrigid-calf kinematics, FR foot on the ground (calf world pitch -> floor slope, lip heights):");
    println!("{:>10} {:>8} {:>12} {:>12}", "calf pitch", "slope", "lip top cm", "lip low cm");
    let (m, d, n) = (Vec3::from(scoop::MOUNT), Vec3::from(scoop::FLOOR_DIR), Vec3::from(scoop::FLOOR_NORMAL));
    let lip = m + d * scoop::SIDE_WIDTH;
    let bottom = lip - n * scoop_sim::physics::model::SCOOP_PLATE;
    let foot = Vec3::new(0.0, 0.0, -geometry::CALF_LENGTH);
    for k in 0..=12 {
        let phi = (-1.2f32 + 0.1 * k as f32).min(0.0);
        let r = Rotation::from_rotation_y(phi);
        let h = |p: Vec3| (r * p).z - (r * foot).z + geometry::FOOT_RADIUS;
        let slope = (-(r * d).z).asin().to_degrees();
        println!("{:>10.2} {:>+8.1} {:>12.1} {:>12.1}", phi, slope, h(lip) * 100.0, h(bottom) * 100.0);
    }
    let fr = foot - m;
    println!(
        "the FR foot centre is {:.1} cm below the floor plane, {:.1} cm along it from the mount (foot radius {:.0} cm): the foot touches the ground before the lip unless the floor slopes >= ~17 deg mouth-down",
        -fr.dot(n) * 100.0,
        fr.dot(d) * 100.0,
        geometry::FOOT_RADIUS * 100.0
    );
    // What-if: the mount further down the calf (floor direction kept).
    println!("\nwhat-if, MOUNT further down the calf (rigid kinematics, FR foot on the ground):");
    let phi_settled = q[FR + 1] + q[FR + 2] + pitch_deg(&w).to_radians();
    for depth in [0.17f32, 0.19, 0.21, 0.23] {
        let mount = Vec3::new(0.0, 0.0, -depth);
        let lipb = mount + d * scoop::SIDE_WIDTH - n * scoop_sim::physics::model::SCOOP_PLATE;
        let lipt = mount + d * scoop::SIDE_WIDTH;
        let h = |phi: f32, p: Vec3| {
            let r = Rotation::from_rotation_y(phi);
            (r * p).z - (r * foot).z + geometry::FOOT_RADIUS
        };
        // Flattest floor (smallest calf pitch) at which the lip's bottom
        // edge reaches the ground with the foot on it.
        let touch = (0..=1200).map(|i| -1.2 + i as f32 * 0.001).find(|&phi| h(phi, lipb) <= 0.0);
        println!(
            "  mount {:.2} m down the calf: lip on the ground from floor slope {}; at the settled stance (calf pitch {:.2}) lip top {:.1} cm",
            depth,
            touch
                .map_or("never".into(), |phi| format!("{:+.1} deg", (phi + core::f32::consts::FRAC_PI_4).to_degrees())),
            phi_settled,
            h(phi_settled, lipt) * 100.0
        );
    }
    // Reach: how far ahead of the FR hip the lip can be, trunk level, FR in
    // the sagittal plane, foot not below the ground.
    println!("\nlip reach ahead of the FR hip joint (trunk level, foot not below the ground):");
    println!(
        "  settled default stance (simulated): lip {:.1} cm ahead of the hip, cube centre d + that",
        lip_ahead_of_hip(&w) * 100.0
    );
    for hip_z in [0.30f32, 0.28, 0.25, 0.22] {
        let mut best = [f32::MIN; 2];
        for i in 0..=500 {
            let t = Q_MIN[FR + 1] + (2.5 - Q_MIN[FR + 1]) * i as f32 / 500.0;
            for j in 0..=300 {
                let c = Q_MIN[FR + 2] + (Q_MAX[FR + 2] - Q_MIN[FR + 2]) * j as f32 / 300.0;
                let knee = Rotation::from_rotation_y(t) * Vec3::new(0.0, 0.0, -geometry::THIGH_LENGTH);
                let r = Rotation::from_rotation_y(t + c);
                let at = |p: Vec3| knee + r * p + Vec3::new(0.0, 0.0, hip_z);
                if at(foot).z - geometry::FOOT_RADIUS < -0.001 {
                    continue;
                }
                let (lo, x) = (at(bottom).z, at(lip).x.max(at(bottom).x));
                for (k, range) in [(-0.002f32, 0.003f32), (0.034, 0.040)].iter().enumerate() {
                    if (range.0..range.1).contains(&lo) {
                        best[k] = best[k].max(x);
                    }
                }
            }
        }
        println!(
            "  hip {:.2} m up: lip on the ground at most {:.1} cm ahead; lip at the cube's top edge (3.4-4.0 cm) at most {:.1} cm ahead",
            hip_z,
            best[0] * 100.0,
            best[1] * 100.0
        );
    }
    // The in-scoop criterion on the two reference cases.
    let ins = scoop_sim::tasks::scripted::world_with_object_in_scoop(ObjectKind::Cube);
    let ov = plate_overlap(&calf_pose(&ins), ins.physics().bodies[ins.handles().objects[0].body].position());
    let front = world_with_cube_in_front(0.05);
    println!(
        "\ncriterion check: cube resting in the scoop -> in_scoop {} (plate overlap {:.1} mm); cube on the ground 5 cm ahead of the lip -> in_scoop {}",
        in_scoop(&ins, 0),
        ov * 1e3,
        in_scoop(&front, 0)
    );
    let base = w.snapshot();
    println!("\nsweep: FR thigh/calf targets held 1 s from the settled stance (other legs default):");
    println!(
        "{:>6} {:>6} | {:>7} {:>7} {:>6} | {:>7} {:>7} {:>7} {:>6} {:>7} {:>6}",
        "thigh", "calf", "trunk z", "pitch", "fallen", "lip low", "lip top", "slope", "roll", "FR foot", "on gnd"
    );
    let mut best_touch: Option<(f32, f32, f32)> = None;
    for ti in 0..10 {
        for ci in 0..10 {
            let thigh = -0.4 + 0.2 * ti as f32;
            let calf = -2.6 + 0.18 * ci as f32;
            w.restore(&base);
            let mut q = DEFAULT_POSE;
            q[FR + 1] = thigh;
            q[FR + 2] = calf;
            let mut fallen = false;
            for _ in 0..50 {
                fallen |= w.step(&action_for_targets(&q)).fallen;
            }
            let s = scoop_pose(&w);
            let touch = scoop_on_ground(&w);
            if touch && s.lip_top < 0.01 && !fallen && best_touch.is_none_or(|b| s.slope < b.2) {
                best_touch = Some((thigh, calf, s.slope));
            }
            println!(
                "{:>6.2} {:>6.2} | {:>7.3} {:>+7.1} {:>6} | {:>7.1} {:>7.1} {:>+7.1} {:>+6.1} {:>7.1} {:>6}",
                thigh,
                calf,
                w.trunk_pose().translation.z,
                pitch_deg(&w),
                fallen,
                s.lip_low * 100.0,
                s.lip_top * 100.0,
                s.slope,
                s.roll,
                fr_foot_height(&w) * 100.0,
                touch
            );
        }
    }
    match best_touch {
        Some((t, c, s)) => println!(
            "\nflattest floor with the lip (top face, mid-width) within 1 cm of the ground and the robot up: thigh {t:.2}, calf {c:.2}: slope {s:+.1} deg"
        ),
        None => println!("\nno swept pose puts the lip within 1 cm of the ground with the robot up"),
    }
    // The training scene: ScoopFront places the cube from the unsettled
    // default-pose kinematics; where is it once the robot has settled?
    let mut t = World::new(SceneConfig::default(), 0);
    settle(&mut t, 50);
    let lip = Vec3::from(scoop::MOUNT) + Vec3::from(scoop::FLOOR_DIR) * scoop::SIDE_WIDTH;
    let tip = calf_pose(&t).transform_point(lip);
    let f = t.trunk_pose().rotation * Vec3::X;
    let o = Vec3::from(t.object_position(0));
    println!(
        "training scene (ScoopFront radius 0) after 1 s: cube centre {:.1} cm ahead of the settled lip ({:+.1} cm sideways), back face gap {:.1} cm",
        (o - tip).dot(f) * 100.0,
        (o - tip).dot(Vec3::Z.cross(f)) * 100.0,
        ((o - tip).dot(f) - 0.02) * 100.0
    );
}

/// Policy steps per trial (2.6 s), the last `HOLD` judged.
const STEPS: usize = 130;
const HOLD: usize = 25;

/// Ranges of the keyframe values (inside the joint limits).
const LO: [f32; KEY] = [-0.5, -0.68, -2.7, 0.2, -2.4, 0.4, -2.4];
const HI: [f32; KEY] = [0.5, 1.8, -0.9, 1.5, -0.9, 1.6, -0.9];
/// Range of the ramp durations, steps.
const DUR: (f32, f32) = (2.0, 30.0);

fn clamp_params(p: &mut [f32; NP]) {
    for i in 0..NK * KEY {
        p[i] = p[i].clamp(LO[i % KEY], HI[i % KEY]);
    }
    for t in &mut p[NK * KEY..] {
        *t = t.clamp(DUR.0, DUR.1);
    }
}

fn random_params(rng: &mut Xoshiro256PlusPlus) -> [f32; NP] {
    let mut p = [0.0; NP];
    for i in 0..NK * KEY {
        p[i] = rng.random_range(LO[i % KEY]..HI[i % KEY]);
    }
    for t in &mut p[NK * KEY..] {
        *t = rng.random_range(DUR.0..DUR.1);
    }
    p
}

/// Outcome of one trial.
#[derive(Clone, Copy, Debug)]
struct Trial {
    score: f32,
    success: bool,
    fell: bool,
    max_height: f32,
}

fn run(w: &mut World, p: &[f32; NP]) -> Trial {
    let mut held = 0;
    let mut fell = false;
    let mut max_height = 0.0f32;
    let mut closest = f32::MAX;
    let mut end_dist = 0.0f32;
    let mut sink = 0.0f32;
    let mut overlap = 0.0f32;
    // The middle of the floor, a cube half-edge above it.
    let mid = Vec3::new(scoop::SIDE_WIDTH * 0.5, 0.0, 0.02);
    for k in 0..STEPS {
        let info = w.step(&action_for_targets(&targets(p, k)));
        if info.fallen {
            fell = true;
            break;
        }
        max_height = max_height.max(info.object_height);
        let cube = *w.physics().bodies[w.handles().objects[0].body].position();
        overlap = overlap.max(plate_overlap(&calf_pose(w), &cube));
        sink = sink.max(-cube_lowest(&cube));
        // Capped so that flinging the cube away is no shortcut; a cube under
        // the floor (the scoop put down over it) is far from success.
        let c = in_scoop_coords(w, 0);
        let dist = ((c - mid).length() + 4.0 * (-c.z).max(0.0)).min(0.5);
        closest = closest.min(dist);
        if k >= STEPS - HOLD {
            held += in_scoop(w, 0) as usize;
            end_dist += dist / HOLD as f32;
        }
    }
    let success = !fell && held == HOLD && sink < MAX_SINK && overlap < MAX_OVERLAP;
    // Success beats everything; then steps held at the end, then how close
    // the cube ends up (and came) to the floor's middle.
    let score = -end_dist - 0.5 * closest + held as f32 * 0.1 + if success { 10.0 } else { 0.0 };
    let score = if fell { score - 5.0 } else { score };
    Trial { score, success, fell, max_height }
}

/// Hand-made start of the search: the FR leg raised to hit the cube's top
/// edge, the rear legs and FL push the trunk forward (a dive onto the
/// scoop), the lip drops to the ground, then the scoop tilts mouth-up while
/// the legs return under the body.
const SEED: [f32; NP] = [
    0.0, 1.05, -1.8, 0.8, -1.5, 1.0, -1.5, // raise the scoop
    0.0, 1.05, -1.8, 1.3, -1.2, 1.5, -1.0, // dive
    0.0, 1.25, -1.7, 1.3, -1.2, 1.5, -1.0, // lip down
    0.0, 1.3, -2.5, 0.8, -1.5, 1.0, -1.5, // tilt up, legs back
    10.0, 15.0, 5.0, 20.0,
];

fn search(samples: usize, d: f32) {
    let base = world_with_cube_in_front(d);
    let snap = base.snapshot();
    let mut w = base;
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
    // `SCOOP_SEED`: the start motion, NP numbers separated by spaces.
    let seed: [f32; NP] = std::env::var("SCOOP_SEED").ok().map_or(SEED, |s| {
        let v: Vec<f32> = s.split_whitespace().map(|x| x.parse().expect("a number")).collect();
        v.try_into().expect("NP numbers")
    });
    let mut best = (seed, run(&mut w, &seed));
    println!("seed: score {:.3} success {}", best.1.score, best.1.success);
    let (mut successes, mut falls) = (best.1.success as usize, best.1.fell as usize);
    let mut first_success = best.1.success.then_some(0);
    // A quarter random exploration, the rest a (1+1)-ES around the best,
    // its step size shrinking while nothing improves (1/5th rule, loosely).
    let explore = samples / 4;
    let mut sigma = 0.1f32;
    for s in 1..samples {
        let p = if s < explore {
            random_params(&mut rng)
        } else {
            let mut p = best.0;
            for (i, x) in p.iter_mut().enumerate() {
                let scale = if i < NK * KEY { HI[i % KEY] - LO[i % KEY] } else { DUR.1 - DUR.0 };
                *x += sigma * scale * gauss(&mut rng);
            }
            clamp_params(&mut p);
            p
        };
        w.restore(&snap);
        let t = run(&mut w, &p);
        successes += t.success as usize;
        falls += t.fell as usize;
        if t.success && first_success.is_none() {
            first_success = Some(s);
        }
        if t.score > best.1.score {
            best = (p, t);
            if s >= explore {
                sigma = (sigma * 1.5).min(0.2);
            }
            println!("sample {s}: score {:.3} success {} max height {:.3} m", t.score, t.success, t.max_height);
        } else if s >= explore {
            sigma = (sigma * 0.98).max(0.01);
        }
    }
    println!(
        "\n{successes} of {samples} samples scooped the cube (d = {d} m; first at sample {first_success:?}); {falls} fell"
    );
    print_motion(&best.0, &best.1);
}

fn print_motion(p: &[f32; NP], t: &Trial) {
    println!(
        "best score {:.3} (success {}, fell {}, max cube height {:.3} m)",
        t.score, t.success, t.fell, t.max_height
    );
    let mut at = 0.0;
    for k in 0..NK {
        at += p[NK * KEY + k];
        let v = &p[k * KEY..(k + 1) * KEY];
        println!(
            "  key {} at step {:5.1}: FR hip {:+.3} thigh {:+.3} calf {:+.3} | FL thigh {:+.3} calf {:+.3} | rear thighs {:+.3} calves {:+.3}",
            k + 1,
            at,
            v[0],
            v[1],
            v[2],
            v[3],
            v[4],
            v[5],
            v[6]
        );
    }
    println!("  params {p:?}");
}

/// A standard normal sample (Box-Muller).
fn gauss(rng: &mut Xoshiro256PlusPlus) -> f32 {
    let u: f32 = rng.random_range(f32::EPSILON..1.0);
    let v: f32 = rng.random_range(0.0..1.0);
    (-2.0 * u.ln()).sqrt() * (core::f32::consts::TAU * v).cos()
}

/// Horizontal distance of the lip ahead of the FR hip joint, along the
/// trunk heading, m.
fn lip_ahead_of_hip(w: &World) -> f32 {
    let lip = Vec3::from(scoop::MOUNT) + Vec3::from(scoop::FLOOR_DIR) * scoop::SIDE_WIDTH;
    let tip = calf_pose(w).transform_point(lip);
    let hip = w.physics().bodies[w.handles().child[FR]].translation();
    let f = w.trunk_pose().rotation * Vec3::X;
    let f = Vec3::new(f.x, f.y, 0.0).normalize();
    (tip - hip).dot(f)
}

fn trace(d: f32, p: &[f32; NP]) {
    let mut w = world_with_cube_in_front(d);
    let lip = Vec3::from(scoop::MOUNT) + Vec3::from(scoop::FLOOR_DIR) * scoop::SIDE_WIDTH;
    println!(
        "{:>4} | {:>6} {:>6} {:>6} | {:>6} {:>6} {:>6} {:>6} {:>6} | {:>6} {:>6} {:>6} | {:>6} {:>6} {:>6} {:>5}",
        "step",
        "trunkx",
        "trunkz",
        "pitch",
        "lip x",
        "hip+",
        "liptop",
        "liplow",
        "slope",
        "cube x",
        "cube z",
        "tilt",
        "s.x",
        "s.y",
        "s.z",
        "in"
    );
    for k in 0..STEPS {
        let info = w.step(&action_for_targets(&targets(p, k)));
        if k % 4 == 3 || info.fallen {
            let s = scoop_pose(&w);
            let tip = calf_pose(&w).transform_point(lip);
            let o = w.object_position(0);
            let r = w.physics().bodies[w.handles().objects[0].body].rotation();
            let tilt = (r * Vec3::Z).z.clamp(-1.0, 1.0).acos().to_degrees();
            let c = in_scoop_coords(&w, 0);
            let t = w.trunk_pose().translation;
            println!(
                "{:>4} | {:>6.3} {:>6.3} {:>+6.1} | {:>6.3} {:>6.3} {:>6.3} {:>6.3} {:>+6.1} | {:>6.3} {:>6.3} {:>6.1} | {:>6.3} {:>6.3} {:>6.3} {:>5}",
                k,
                t.x,
                t.z,
                pitch_deg(&w),
                tip.x,
                lip_ahead_of_hip(&w),
                s.lip_top,
                s.lip_low,
                s.slope,
                o[0],
                o[2],
                tilt,
                c.x,
                c.y,
                c.z,
                in_scoop(&w, 0)
            );
        }
        if info.fallen {
            println!("fell at step {k}");
            break;
        }
    }
}

/// A scene with only the ground, the cube and the scoop plates on a
/// kinematic body that follows the lip path exactly: the best any
/// controller could do with this scoop, robot dynamics left out.
struct LipLab {
    bodies: RigidBodySet,
    colliders: ColliderSet,
    joints: ImpulseJointSet,
    multibody: MultibodyJointSet,
    soft: SoftBodySet,
    islands: IslandManager,
    broad: BroadPhaseBvh,
    narrow: NarrowPhase,
    ccd: CCDSolver,
    params: IntegrationParameters,
    pipeline: PhysicsPipeline,
    scoop: RigidBodyHandle,
    cube: RigidBodyHandle,
    /// The lip's lowest point in the calf frame.
    low: Vec3,
    verbose: bool,
}

/// The scoop's front edge in the lip lab.
#[derive(Clone, Copy, Debug)]
enum Lip {
    /// The model's 6 mm floor plate with its square front edge.
    AsBuilt,
    /// The floor plate only this thick (m), same top face.
    Thin(f32),
    /// The model's plate plus a wedge of this length (m) in front of it:
    /// the top face slopes down to a knife edge on the plate's bottom plane.
    Bevel(f32),
}

/// Floor-frame point (along the floor from the mount, across, along the
/// normal) in the calf frame.
fn floor_point(u: f32, w: f32, v: f32) -> Vec3 {
    Vec3::from(scoop::MOUNT) + Vec3::from(scoop::FLOOR_DIR) * u + Vec3::Y * w + Vec3::from(scoop::FLOOR_NORMAL) * v
}

impl Lip {
    /// The scoop's foremost bottom point (mid-width) in the calf frame: the
    /// point a path puts on the ground.
    fn low(self) -> Vec3 {
        let t = scoop_sim::physics::model::SCOOP_PLATE;
        match self {
            Lip::AsBuilt => floor_point(scoop::SIDE_WIDTH, 0.0, -t),
            Lip::Thin(th) => floor_point(scoop::SIDE_WIDTH, 0.0, -th),
            Lip::Bevel(len) => floor_point(scoop::SIDE_WIDTH + len, 0.0, -t),
        }
    }
}

/// Calf-frame pose that puts `low` (calf frame) at (`x`, 0, `h`) with the
/// floor at `slope` deg (+ = mouth down).
fn scoop_body_pose(low: Vec3, x: f32, h: f32, slope: f32) -> Pose {
    let r = Rotation::from_rotation_y(slope.to_radians() - core::f32::consts::FRAC_PI_4);
    Pose::from_parts(Vec3::new(x, 0.0, h) - r * low, r)
}

/// The simulator's solver settings; `LIP_PREDICTION` (m) overrides the
/// speculative-contact distance (rapier's default 2 cm) to test whether
/// predicted contacts stop a lip from passing under the cube.
fn lab_params() -> IntegrationParameters {
    let mut p = scoop_sim::physics::build::integration_parameters(scoop_sim::physics::model::SOLVER_ITERATIONS);
    if let Some(d) = std::env::var("LIP_PREDICTION").ok().and_then(|s| s.parse().ok()) {
        p.normalized_prediction_distance = d;
    }
    p
}

/// The cube's collider; `LIP_CUBE_ROUND` (m) rounds its edges with that
/// radius (same 4 cm outer size, mass and material) for what-if runs.
fn lab_cube() -> ColliderBuilder {
    let k = ObjectKind::Cube;
    match std::env::var("LIP_CUBE_ROUND").ok().and_then(|s| s.parse::<f32>().ok()) {
        Some(r) => {
            let (m, h) = (k.material(), 0.02 - r);
            ColliderBuilder::round_cuboid(h, h, h, r).mass(k.mass()).friction(m.friction).restitution(m.restitution)
        }
        None => k.collider(),
    }
}

impl LipLab {
    /// Scoop lip at x = 0 on the ground at `slope`, the cube's back face
    /// `gap` ahead of it.
    fn new(slope: f32, gap: f32, lip: Lip) -> Self {
        let mut bodies = RigidBodySet::new();
        let mut colliders = ColliderSet::new();
        let g = scoop_sim::physics::model::GROUND;
        colliders.insert(
            ColliderBuilder::cuboid(5.0, 5.0, 0.5)
                .translation(Vec3::new(0.0, 0.0, -0.5))
                .friction(g.friction)
                .restitution(g.restitution),
        );
        let pose = scoop_body_pose(lip.low(), 0.0, 0.0, slope);
        let scoop = bodies.insert(RigidBodyBuilder::kinematic_position_based().pose(pose));
        let rot = Rotation::from_rotation_y(scoop_sim::physics::model::scoop_rotation_angle());
        let mut m = scoop_sim::physics::model::SCOOP;
        // `LIP_SCOOP_FRICTION` overrides the scoop's friction (what-if runs).
        if let Some(f) = std::env::var("LIP_SCOOP_FRICTION").ok().and_then(|s| s.parse().ok()) {
            m.friction = f;
        }
        let mut plates = scoop_sim::physics::model::scoop_plates();
        if let Lip::Thin(th) = lip {
            plates[0].center = floor_point(scoop::SIDE_WIDTH * 0.5, 0.0, -th * 0.5).to_array();
            plates[0].half[2] = th * 0.5;
        }
        let mut shapes: Vec<ColliderBuilder> = plates
            .iter()
            .map(|p| {
                ColliderBuilder::cuboid(p.half[0], p.half[1], p.half[2])
                    .position(Pose::from_parts(Vec3::from(p.center), rot))
            })
            .collect();
        if let Lip::Bevel(len) = lip {
            let (u, t, w) = (scoop::SIDE_WIDTH, scoop_sim::physics::model::SCOOP_PLATE, scoop::FRONT_WIDTH * 0.5);
            let pts: Vec<Vec3> = [-w, w]
                .iter()
                .flat_map(|&y| [floor_point(u, y, 0.0), floor_point(u, y, -t), floor_point(u + len, y, -t)])
                .collect();
            shapes.push(ColliderBuilder::convex_hull(&pts).expect("a wedge"));
        }
        for c in shapes {
            colliders.insert_with_parent(c.friction(m.friction).restitution(m.restitution), scoop, &mut bodies);
        }
        // The cube's back face `gap` ahead of the scoop's foremost point.
        let front = [lip.low(), floor_point(scoop::SIDE_WIDTH, 0.0, 0.0)]
            .iter()
            .map(|&p| pose.transform_point(p).x)
            .fold(0.0f32, f32::max);
        let cube = bodies.insert(RigidBodyBuilder::dynamic().translation(Vec3::new(
            front + gap + 0.02,
            0.0,
            ObjectKind::Cube.rest_height(),
        )));
        colliders.insert_with_parent(lab_cube(), cube, &mut bodies);
        let mut lab = Self {
            bodies,
            colliders,
            joints: ImpulseJointSet::new(),
            multibody: MultibodyJointSet::new(),
            soft: SoftBodySet::new(),
            islands: IslandManager::new(),
            broad: BroadPhaseBvh::new(),
            narrow: NarrowPhase::new(),
            ccd: CCDSolver::new(),
            params: lab_params(),
            pipeline: PhysicsPipeline::new(),
            scoop,
            cube,
            low: lip.low(),
            verbose: false,
        };
        for _ in 0..40 {
            lab.step(None);
        }
        lab
    }

    fn step(&mut self, scoop_pose: Option<Pose>) {
        if let Some(p) = scoop_pose {
            self.bodies[self.scoop].set_next_kinematic_position(p);
        }
        self.pipeline.step(
            Vec3::new(0.0, 0.0, -scoop_sim::physics::world::GRAVITY),
            &self.params,
            &mut self.islands,
            &mut self.broad,
            &mut self.narrow,
            &mut self.bodies,
            &mut self.colliders,
            &mut self.joints,
            &mut self.multibody,
            &mut self.soft,
            &mut self.ccd,
            &(),
            &(),
        );
    }

    /// Cube centre in the scoop floor frame (as [`in_scoop_coords`]).
    fn cube_in_scoop(&self) -> Vec3 {
        let p = self.bodies[self.scoop].position().inverse_transform_point(self.bodies[self.cube].translation())
            - Vec3::from(scoop::MOUNT);
        Vec3::new(p.dot(Vec3::from(scoop::FLOOR_DIR)), p.y, p.dot(Vec3::from(scoop::FLOOR_NORMAL)))
    }

    fn cube_in(&self) -> bool {
        let c = self.cube_in_scoop();
        (0.0..scoop::SIDE_WIDTH).contains(&c.x)
            && c.y.abs() < scoop::FRONT_WIDTH * 0.5
            && (0.0..scoop::HEIGHT).contains(&c.z)
            && self.bodies[self.cube].translation().z > ObjectKind::Cube.rest_height() + 0.01
    }

    /// Follows lip waypoints `(t s, x m, h m, slope deg)` (linear between
    /// them), then holds the last one 0.5 s; whether the cube ends in the
    /// scoop, and the cube's last position in the scoop frame.
    fn run(&mut self, path: &[(f32, f32, f32, f32)]) -> (bool, Vec3) {
        let dt = scoop_toss::robot::PHYSICS_DT;
        let end = path.last().unwrap().0 + 0.5;
        let mut t = 0.0;
        let mut n = 0;
        let mut lowest = f32::MAX;
        let mut overlap = 0.0f32;
        while t < end {
            lowest = lowest.min(cube_lowest(self.bodies[self.cube].position()));
            overlap = overlap.max(plate_overlap(self.bodies[self.scoop].position(), self.bodies[self.cube].position()));
            t += dt;
            n += 1;
            if self.verbose && n % 4 == 0 {
                let c = self.bodies[self.cube].translation();
                let r = *self.bodies[self.cube].rotation();
                let tilt = (r * Vec3::Z).z.clamp(-1.0, 1.0).acos().to_degrees();
                let sp = self.bodies[self.scoop].position().transform_point(self.low);
                let s = self.cube_in_scoop();
                let cube_c = self.bodies[self.cube].colliders()[0];
                let touching: Vec<String> = self
                    .narrow
                    .contact_pairs_with(cube_c)
                    .filter(|p| p.total_impulse_magnitude() > 0.0)
                    .map(|p| {
                        let other = if p.collider1 == cube_c { p.collider2 } else { p.collider1 };
                        let n = p.manifolds().first().map(|m| m.data.normal).unwrap_or(Vec3::ZERO);
                        format!("{:?} n ({:.2} {:.2} {:.2})", other.into_raw_parts().0, n.x, n.y, n.z)
                    })
                    .collect();
                println!(
                    "  t {t:.3}: lip ({:.3}, {:.3}) cube ({:.3}, {:.3}) tilt {tilt:5.1} | s ({:.3}, {:.3}, {:.3}) | {}",
                    sp.x,
                    sp.z,
                    c.x,
                    c.z,
                    s.x,
                    s.y,
                    s.z,
                    touching.join(", ")
                );
            }
            let i = path.iter().position(|w| w.0 >= t).unwrap_or(path.len() - 1);
            let (a, b) = (path[i.saturating_sub(1)], path[i]);
            let s = if b.0 > a.0 { ((t - a.0) / (b.0 - a.0)).clamp(0.0, 1.0) } else { 1.0 };
            let l = |u: f32, v: f32| u + (v - u) * s;
            self.step(Some(scoop_body_pose(self.low, l(a.1, b.1), l(a.2, b.2), l(a.3, b.3))));
        }
        (self.cube_in() && lowest > -MAX_SINK && overlap < MAX_OVERLAP, self.cube_in_scoop())
    }
}

/// One tip-then-drop path of the lip lab (parameters as sampled in
/// [`lip_lab`]); `verbose` prints the cube's motion.
fn tip_then_drop(q: &[f32; 8], verbose: bool) -> (bool, Vec3) {
    let mut lab = LipLab::new(q[1], 0.01, Lip::AsBuilt);
    lab.verbose = verbose;
    let s0 = q[1];
    let d1 = 0.01 + q[3];
    let t1 = d1 / q[2];
    let t2 = t1 + q[6];
    let t3 = t2 + q[7] / q[2];
    let path = [
        (0.0, 0.0, q[0], s0),
        (t1, d1, q[0], s0),
        (t2, d1 + q[2] * q[6], q[4], q[5]),
        (t3, d1 + q[2] * q[6] + q[7], q[4], q[5]),
        (t3 + 0.3, d1 + q[2] * q[6] + q[7], q[4] + 0.05, -20.0),
    ];
    // Start at the push height: re-place the scoop before the cube is
    // touched (it starts 1 cm behind the cube).
    lab.step(Some(scoop_body_pose(lab.low, 0.0, q[0], s0)));
    lab.run(&path)
}

/// The lip lab: a straight push along the ground (slope x speed), then a
/// random search over "tip, then drop under" paths.
fn lip_lab(samples: usize) {
    println!(
        "kinematic scoop, lowest lip point pushed along the ground 12 cm into the cube (back face 1 cm ahead), then tilted mouth-up 20 deg and lifted 5 cm; cube in the scoop at the end, sunk < {} mm:",
        MAX_SINK * 1e3
    );
    let slopes = [0.0f32, 10.0, 20.0, 30.0, 45.0, 60.0];
    let speeds = [0.1f32, 0.5, 2.0];
    print!("{:>26} |", "lip, height \\ slope: speed");
    for s in slopes {
        print!(" {s:>3.0}:");
        for v in speeds {
            print!("{v:>4.1}");
        }
        print!(" |");
    }
    println!();
    let rest = LipLab::new(0.0, 0.01, Lip::AsBuilt);
    println!(
        "(the cube rests with its bottom {:.2} mm below z = 0: the contact's allowed penetration)",
        -cube_lowest(rest.bodies[rest.cube].position()) * 1e3
    );
    for (lip, h) in [
        (Lip::AsBuilt, 0.0),
        (Lip::AsBuilt, -0.001),
        (Lip::AsBuilt, -0.002),
        (Lip::Thin(0.001), 0.0),
        (Lip::Thin(0.001), -0.001),
        (Lip::Bevel(0.02), 0.0),
        (Lip::Bevel(0.02), -0.001),
        (Lip::Bevel(0.02), -0.002),
    ] {
        print!("{:>26} |", format!("{lip:?}, {:.0} mm", h * 1e3));
        for slope in slopes {
            print!("     ");
            for speed in speeds {
                let mut lab = LipLab::new(slope, 0.01, lip);
                let d = 0.12;
                let t1 = d / speed;
                let path = [(0.0, 0.0, h, slope), (t1, d, h, slope), (t1 + 0.3, d, h + 0.05, -20.0)];
                let (ok, _) = lab.run(&path);
                print!("{:>4}", if ok { "yes" } else { "no" });
            }
            print!(" |");
        }
        println!();
    }
    // Tip-then-drop: push the cube's back face high (it tips forward about
    // its front edge), drop the lip under the raised back edge, push on,
    // tilt up.
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
    let mut ok_count = 0;
    let mut first: Option<[f32; 8]> = None;
    for _ in 0..samples {
        let q = [
            rng.random_range(PUSH_H.0..PUSH_H.1), // push height
            rng.random_range(-10.0..40.0f32),     // push slope
            rng.random_range(PUSH_V.0..PUSH_V.1), // speed
            rng.random_range(0.005..0.04f32),     // push distance past contact
            rng.random_range(0.0..0.005f32),      // drop height
            rng.random_range(0.0..45.0f32),       // drop slope
            rng.random_range(0.02..0.1f32),       // drop duration
            rng.random_range(0.02..0.12f32),      // push on
        ];
        let (ok, _) = tip_then_drop(&q, false);
        if ok {
            ok_count += 1;
            first.get_or_insert(q);
            println!("  ok: {q:.3?}");
        }
    }
    println!("\ntip-then-drop paths: {ok_count} of {samples} put the cube in the scoop");
    // Free paths: four random waypoints (lip x, height, slope) over 0.2-1.6
    // s, the scoop never below the ground, then the tilt-up and lift.
    let mut free_ok = 0;
    for _ in 0..samples {
        let mut path = vec![(0.0f32, 0.0f32, 0.0f32, 0.0f32)];
        let mut t = 0.0;
        for _ in 0..4 {
            t += rng.random_range(0.05..0.4f32);
            let slope: f32 = rng.random_range(-30.0..60.0);
            // The back of the floor is the lowest point of a mouth-up scoop.
            let floor_min = (scoop::SIDE_WIDTH * (-slope.to_radians()).sin()).max(0.0);
            let h = floor_min + rng.random_range(0.0..0.06f32).powi(2) / 0.06;
            path.push((t, rng.random_range(-0.02..0.2f32), h, slope));
        }
        path[0] = (0.0, path[1].1.min(0.0), path[1].2, path[1].3);
        let last = *path.last().unwrap();
        path.push((t + 0.3, last.1, last.2 + 0.05, -20.0));
        let replay = |verbose: bool| {
            let mut lab = LipLab::new(path[0].3, 0.01, Lip::AsBuilt);
            lab.verbose = verbose;
            lab.step(Some(scoop_body_pose(lab.low, path[0].1, path[0].2, path[0].3)));
            lab.run(&path).0
        };
        if replay(false) {
            free_ok += 1;
            println!("  free path ok: {path:.3?}");
            if free_ok == 1 && std::env::var("LIP_VERBOSE").is_ok() {
                replay(true);
            }
        }
    }
    println!("free waypoint paths: {free_ok} of {samples} put the cube in the scoop");
    if let Some(q) = first
        && std::env::var("LIP_VERBOSE").is_ok()
    {
        tip_then_drop(&q, true);
    }
    if let Some(q) = first {
        println!(
            "  e.g. push at {:.1} cm, slope {:+.0} deg, {:.2} m/s, {:.1} cm past contact; drop to {:.1} cm at slope {:+.0} deg in {:.2} s; push on {:.1} cm",
            q[0] * 100.0,
            q[1],
            q[2],
            q[3] * 100.0,
            q[4] * 100.0,
            q[5],
            q[6],
            q[7] * 100.0
        );
    }
}
const PUSH_H: (f32, f32) = (0.01, 0.045);
const PUSH_V: (f32, f32) = (0.1, 1.5);
