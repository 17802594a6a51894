//! Physics-level tests of the simulator: standing, the tray holding a cube
//! through a shake, a scripted toss, each metric on a constructed case and
//! its negative, determinism (plain, parallel, snapshot/restore).
//!
//! One test binary on purpose: every binary links rapier3d again.

// Loops over joint indices read as the contract's joint table.
#![allow(clippy::needless_range_loop)]

use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};
use scoop_sim::physics::metrics;
use scoop_sim::tasks::scripted::{self, action_for_targets, settle};
use scoop_sim::{ObjectKind, Placement, SceneConfig, StepInfo, VecEnv, World};
use scoop_toss::robot::{CONTROL_DT, DEFAULT_POSE, NUM_JOINTS, Q_MAX, Q_MIN, tray};

const ZERO: [f32; NUM_JOINTS] = [0.0; NUM_JOINTS];

fn horiz(a: [f32; 3], b: [f32; 3]) -> f32 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

#[test]
fn stands_at_the_default_pose_for_ten_seconds() {
    let mut w = World::new(SceneConfig::robot_only(), 0);
    let start = w.trunk_pose().translation.to_array();
    let mut settled = start;
    for k in 0..500 {
        let info = w.step(&ZERO);
        let p = w.trunk_pose().translation;
        if k == 49 {
            settled = p.to_array();
        }
        if k >= 50 {
            assert!((0.26..0.33).contains(&p.z), "step {k}: trunk at {} m", p.z);
            let g = info.state.projected_gravity();
            let tilt = (-g[2]).clamp(-1.0, 1.0).acos().to_degrees();
            assert!(tilt < 5.0, "step {k}: tilt {tilt} deg");
            assert!(!info.fallen);
            // Joints hold the default pose within the PD sag (Kp 20: the
            // calves carry ~5 N*m, ~0.26 rad).
            for j in 0..NUM_JOINTS {
                assert!((info.state.q[j] - DEFAULT_POSE[j]).abs() < 0.35, "joint {j}: {}", info.state.q[j]);
            }
        }
    }
    let end = w.trunk_pose().translation.to_array();
    assert!(horiz(end, start) < 0.05, "drift {} m", horiz(end, start));
    // After the initial sag (the trunk settles ~4 cm lower and ~5 cm back),
    // it must not creep.
    assert!(horiz(end, settled) < 0.02, "creep {} m", horiz(end, settled));
    // IMU semantics when standing still: specific force ~ +g up, no rotation.
    let s = w.robot_state();
    assert!((s.accel[2] - 9.81).abs() < 0.3 && s.accel[0].abs() < 0.3, "{:?}", s.accel);
    assert!(s.gyro.iter().all(|g| g.abs() < 0.05), "{:?}", s.gyro);
}

#[test]
fn cube_in_the_tray_stays_through_a_shake() {
    let mut w = scripted::world_with_object_in_tray(ObjectKind::Cube);
    let mut info = w.step(&ZERO);
    assert!(info.loaded, "cube not in the tray at the start: {:?}", info.target_in_base);
    let mut moved = 0.0f32;
    let start = w.robot_state().q;
    for k in 0..100 {
        info = w.step(&scripted::shake_action(k));
        assert!(info.loaded, "cube left the tray at step {k}: {:?}", info.target_in_base);
        for j in 0..NUM_JOINTS {
            moved = moved.max((info.state.q[j] - start[j]).abs());
        }
    }
    assert!(moved > 0.1, "the shake did not move the joints ({moved} rad)");
    assert!(!info.fallen);
    assert!(info.metrics.load.is_some());
}

#[test]
fn scripted_swing_tosses_a_cube_from_the_scoop() {
    let mut w = scripted::world_with_object_in_scoop(ObjectKind::Cube);
    let info = w.step(&ZERO);
    // Resting in the scoop: scoop contact, approach (the object is at the
    // scoop centre), no toss, not loaded.
    assert!(info.scoop, "no scoop contact at rest: {} N", info.scoop_force);
    assert!(info.approach);
    assert!(!info.toss && !info.loaded);
    let tray_z = w.trunk_pose().transform_point(rapier3d::prelude::Vec3::from(tray::FLOOR_CENTER)).z;
    assert!(info.object_height < tray_z);
    let mut max_fk_body = 0.0f32;
    for k in 0..75 {
        w.step(&scripted::toss_action(k));
        max_fk_body = max_fk_body.max(metrics::dist(w.scoop_center_fk(), w.scoop_center_body()));
    }
    let m = w.metrics();
    assert!(m.toss.is_some(), "toss did not fire: {m:?}");
    assert!(m.toss_height > tray_z, "{m:?}");
    // The two ways of computing the scoop centre agree within the impulse
    // joints' anchor drift, even during the swing.
    println!("max FK-body scoop centre difference during the toss: {:.2} mm", max_fk_body * 1e3);
    assert!(max_fk_body < 0.01, "FK and body scoop centres differ by {max_fk_body} m");
}

#[test]
fn scripted_toss_lands_the_cube_in_the_tray() {
    // End-to-end plausibility of the add-on geometry: an open-loop FR-leg
    // motion found by examples/toss_search.rs (re-run it if the model
    // changes) scoops-and-tosses the cube into the tray.
    let mut w = scripted::world_with_object_in_scoop(ObjectKind::Cube);
    for k in 0..75 {
        w.step(&scripted::load_toss_action(k));
    }
    let m = w.metrics();
    assert!(m.toss.is_some() && m.load.is_some() && !m.fell, "{m:?}");
    assert!(m.toss.unwrap() <= m.load.unwrap());
}

#[test]
fn metrics_fire_on_constructed_cases_and_not_on_their_negatives() {
    // Cube on the ground 1 m ahead: nothing fires.
    let mut far = World::new(SceneConfig::fixed(vec![(ObjectKind::Cube, [1.2, 0.0, 0.021])]), 0);
    settle(&mut far, 10);
    let i = far.step(&ZERO);
    assert!(!i.approach && !i.scoop && !i.toss && !i.loaded && !i.fallen, "{i:?}");
    assert!(i.scoop_distance > 0.5);
    assert_eq!(i.metrics.approach, None);
    // The same cube 8 cm above the scoop centre: approach fires.
    let sc = far.scoop_center_fk();
    far.set_object(0, [sc[0], sc[1], sc[2] + 0.08], [0.0; 3]);
    let i = far.step(&ZERO);
    assert!(i.approach, "scoop distance {}", i.scoop_distance);
    assert!(i.metrics.approach.is_some());
    // Observation target and distance: the object in the base frame, and the
    // distance to the FK scoop centre.
    let t = far.trunk_pose().inverse_transform_point(rapier3d::prelude::Vec3::from(far.object_position(0)));
    assert!((t - rapier3d::prelude::Vec3::from(i.target_in_base)).length() < 1e-5);
    assert!((i.observation.0[45] - t.x).abs() < 1e-5 && (i.observation.0[48] - i.scoop_distance).abs() < 1e-6);

    // Scoop: the lightest object resting on the floor fires it (the cube in
    // the toss test too); the ground cube above did not.
    let mut w = scripted::world_with_object_in_scoop(ObjectKind::FoamBrick);
    assert!(w.step(&ZERO).scoop, "foam brick in the scoop gives no contact");

    // Toss: a cube thrown up past the tray height fires it; the ground cube
    // above did not.
    let mut up = World::new(SceneConfig::fixed(vec![(ObjectKind::Cube, [1.0, 0.0, 0.021])]), 0);
    settle(&mut up, 5);
    up.set_object(0, [1.0, 0.0, 0.1], [0.0, 0.0, 3.5]);
    let mut fired = false;
    for _ in 0..25 {
        fired |= up.step(&ZERO).toss;
    }
    assert!(fired && up.metrics().toss_height > 0.5, "{:?}", up.metrics());

    // Fall: legs folded (thighs up to the limit, calves folded): the trunk
    // drops onto the ground.
    let mut fold = World::new(SceneConfig::robot_only(), 0);
    let mut q = DEFAULT_POSE;
    for j in 0..NUM_JOINTS {
        q[j] = match j % 3 {
            0 => DEFAULT_POSE[j],
            1 => 2.5f32.min(Q_MAX[j]),
            _ => Q_MIN[j],
        };
    }
    let mut fell = false;
    for _ in 0..100 {
        fell |= fold.step(&action_for_targets(&q)).fallen;
    }
    assert!(fell, "folded robot at {} m did not count as fallen", fold.trunk_pose().translation.z);
    assert!(fold.metrics().fell);
}

#[test]
fn load_fires_in_the_tray_only() {
    let mut w = scripted::world_with_object_in_tray(ObjectKind::PottedMeatCan);
    assert!(w.step(&ZERO).loaded);
    // Retained for the 5 s retain time: collected, episode done (loaded).
    let mut done = None;
    for _ in 0..260 {
        let i = w.step(&ZERO);
        if i.done.is_some() {
            done = i.done;
            break;
        }
    }
    assert_eq!(done, Some(scoop_sim::DoneReason::Loaded));
    assert_eq!(w.metrics().loaded_objects, 1);
    // The object next to the robot on the ground: not loaded.
    let mut g = World::new(SceneConfig::fixed(vec![(ObjectKind::PottedMeatCan, [-0.02, 0.3, 0.03])]), 0);
    settle(&mut g, 10);
    let i = g.step(&ZERO);
    assert!(!i.loaded && i.metrics.load.is_none());
}

fn random_actions(seed: u64, n: usize) -> Vec<[f32; NUM_JOINTS]> {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    (0..n).map(|_| core::array::from_fn(|_| rng.random_range(-0.5..0.5))).collect()
}

fn bits(i: &StepInfo) -> Vec<u32> {
    i.observation.0.iter().map(|x| x.to_bits()).collect()
}

#[test]
fn same_seed_gives_bit_identical_trajectories() {
    let cfg = SceneConfig { placement: Placement::ScoopFront { radius: 0.3 }, ..SceneConfig::default() };
    let actions = random_actions(3, 60);
    let run = |seed: u64| {
        let mut w = World::new(cfg.clone(), seed);
        actions.iter().map(|a| bits(&w.step(a))).collect::<Vec<_>>()
    };
    assert_eq!(run(11), run(11));
    assert_ne!(run(11), run(12), "the seed must matter (object placement)");
}

#[test]
fn parallel_stepping_is_deterministic_across_thread_counts() {
    let cfg = SceneConfig { placement: Placement::ScoopFront { radius: 0.5 }, ..SceneConfig::default() };
    let n = 4;
    let per_step: Vec<Vec<[f32; NUM_JOINTS]>> = (0..40).map(|k| random_actions(100 + k, n)).collect();
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            let mut env = VecEnv::new(cfg.clone(), n, 5);
            per_step.iter().map(|a| env.step(a).iter().map(bits).collect::<Vec<_>>()).collect::<Vec<_>>()
        })
    };
    let one = run(1);
    assert_eq!(one, run(2));
    // Worlds differ from each other (distinct seeds).
    assert_ne!(one[0][0], one[0][1]);
    // A world of the vector env equals a lone world with its derived seed.
    let mut lone = World::new(cfg.clone(), scoop_sim::physics::vec_env::episode_seed(5, 2, 0));
    for (k, a) in per_step.iter().enumerate() {
        assert_eq!(bits(&lone.step(&a[2])), one[k][2], "step {k}");
    }
}

#[test]
fn snapshot_restore_is_bit_identical() {
    let cfg = SceneConfig { placement: Placement::ScoopFront { radius: 0.2 }, ..SceneConfig::default() };
    let actions = random_actions(9, 80);
    let mut w = World::new(cfg.clone(), 21);
    for a in &actions[..40] {
        w.step(a);
    }
    let snap = w.snapshot();
    let robot = w.robot_snapshot();
    let a: Vec<_> = actions[40..].iter().map(|a| bits(&w.step(a))).collect();
    // Restore into a different world (other seed, other history).
    let mut other = World::new(cfg.clone(), 99);
    for a in &actions[..7] {
        other.step(a);
    }
    other.restore(&snap);
    let b: Vec<_> = actions[40..].iter().map(|a| bits(&other.step(a))).collect();
    assert_eq!(a, b);
    // Robot-only snapshot (STI): the restored robot has the saved joint
    // state, and restoring the same snapshot twice replays bit-identically.
    let run = |w: &mut World| {
        let first = w.reset_to(&robot, 4);
        let mut out = vec![bits(&first)];
        out.extend(actions[40..60].iter().map(|a| bits(&w.step(a))));
        (first, out)
    };
    let (first, r1) = run(&mut other);
    let (_, r2) = run(&mut World::new(cfg, 1));
    assert_eq!(r1, r2);
    let saved = snap_q(&robot);
    for j in 0..NUM_JOINTS {
        assert!((first.state.q[j] - saved[j]).abs() < 1e-4, "joint {j}");
    }
}

fn snap_q(r: &scoop_sim::RobotSnapshot) -> [f32; NUM_JOINTS] {
    let mut w = World::new(SceneConfig::robot_only(), 0);
    w.reset_to(r, 0).state.q
}

#[test]
fn scoop_front_placement_and_time_limit() {
    let cfg = SceneConfig {
        episode: scoop_sim::EpisodeConfig { load_time_limit: 1.0, ..Default::default() },
        ..SceneConfig::default()
    };
    let mut w = World::new(cfg, 0);
    let tip = scoop_sim::physics::world::default_scoop_tip_in_base();
    let o = w.object_position(0);
    assert!((o[0] - (tip[0] + 0.05)).abs() < 1e-4 && (o[1] - tip[1]).abs() < 1e-4, "{o:?} vs tip {tip:?}");
    let mut steps = 0;
    loop {
        steps += 1;
        if let Some(d) = w.step(&ZERO).done {
            assert_eq!(d, scoop_sim::DoneReason::LoadTimeLimit);
            break;
        }
        assert!(steps < 100);
    }
    assert_eq!(steps as f32 * CONTROL_DT, 1.0);
}

#[test]
fn urdf_asset_is_up_to_date() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/go1_scoop.urdf");
    let on_disk = std::fs::read_to_string(path).expect("sim/assets/go1_scoop.urdf");
    assert!(
        on_disk == scoop_sim::physics::urdf::to_urdf(),
        "sim/assets/go1_scoop.urdf is stale: run `cargo run -p scoop-sim --release -- urdf`"
    );
}

#[test]
fn accelerometer_reads_specific_force() {
    // Dropped from 1 m: in free fall the accelerometer reads ~0, not -g.
    let cfg = SceneConfig { start_height: 1.0, ..SceneConfig::robot_only() };
    let mut w = World::new(cfg, 0);
    let first = w.robot_state();
    assert_eq!(first.accel, [0.0, 0.0, 9.81], "at rest before the first step: +g up");
    let s = w.step(&ZERO).state;
    assert!(s.accel.iter().all(|a| a.abs() < 0.2), "free fall: {:?}", s.accel);
}

#[test]
fn every_test_object_rests_in_the_scoop_and_in_the_tray() {
    for kind in ObjectKind::ALL {
        let mut s = scripted::world_with_object_in_scoop(kind);
        let mut contact = false;
        for _ in 0..10 {
            contact |= s.step(&ZERO).scoop;
        }
        assert!(contact, "{kind:?}: no scoop-floor contact at rest");
        let mut t = scripted::world_with_object_in_tray(kind);
        for _ in 0..10 {
            assert!(t.step(&ZERO).loaded, "{kind:?} not inside the tray");
        }
    }
}

#[test]
fn in_scoop_start_rests_the_cube_on_the_scoop_floor() {
    // The scoop_toss option: the reset puts the cube in the scoop of the
    // default-pose robot; it must still lie there once the robot has landed
    // and settled (1 s), pressing on the floor, and the scripted toss must
    // then load it as it does from the settled placement.
    let cfg = SceneConfig { in_scoop_fraction: 1.0, ..SceneConfig::default() };
    let mut w = World::new(cfg.clone(), 4);
    let mut pressed = 0;
    for _ in 0..50 {
        pressed += w.step(&[0.0; NUM_JOINTS]).scoop as u32;
    }
    let i = w.step(&[0.0; NUM_JOINTS]);
    assert!(i.scoop_distance < 0.05, "cube left the scoop: {i:?}");
    assert!(pressed > 40, "contact on {pressed} of 50 steps");
    assert!(i.object_height > 0.04 && !i.fallen, "{i:?}");
    // A fraction of 0 never does; 0.5 does for some seeds and not others.
    let ground = World::new(SceneConfig::default(), 4).reset(4);
    assert!(ground.object_height < 0.03, "{ground:?}");
    let half = SceneConfig { in_scoop_fraction: 0.5, ..SceneConfig::default() };
    let heights: Vec<bool> = (0..16).map(|s| World::new(half.clone(), s).reset(s).object_height > 0.04).collect();
    assert!(heights.iter().any(|&h| h) && heights.iter().any(|&h| !h), "{heights:?}");
}

#[test]
fn scripted_motion_scoops_a_cube_from_the_ground() {
    // The scene allows a ground scoop: the found open-loop motion gets the
    // cube from the ground into the scoop and keeps it there, no fall.
    let mut w = scripted::world_with_cube_in_front(0.05);
    assert!(!scripted::object_in_scoop(&w, 0), "starts on the ground");
    let mut held = 0;
    for k in 0..130 {
        let info = w.step(&action_for_targets(&scripted::keyframe_targets(&scripted::GROUND_SCOOP, k)));
        assert!(!info.fallen, "fell at step {k}");
        if k >= 105 {
            held += scripted::object_in_scoop(&w, 0) as usize;
        }
    }
    assert_eq!(held, 25, "in the scoop for the last 0.5 s");
    // The cube really rests on the floor (no solver artefact): its centre
    // half an edge above the floor's top face, give or take its tilt.
    let c = scripted::object_in_scoop_coords(&w, 0);
    assert!((0.01..0.04).contains(&c.z), "{c:?}");
}

#[test]
fn scripted_demonstration_loads_a_cube_from_the_ground() {
    // The whole demonstration (ground scoop, then toss) loads the cube and
    // keeps it in the tray, no fall; the demonstration states all come
    // before the load.
    let mut w = scripted::world_with_cube_in_front(0.05);
    let mut loaded_at = None;
    for k in 0..scripted::DEMO_STEPS + 100 {
        let info = w.step(&action_for_targets(&scripted::demo_targets(k)));
        assert!(!info.fallen, "fell at step {k}");
        if info.loaded && loaded_at.is_none() {
            loaded_at = Some(k);
        }
    }
    let k = loaded_at.expect("loaded");
    assert!(k > scripted::DEMO_STATES * scripted::DEMO_STRIDE, "loaded at step {k}, inside the start states");
    let info = w.current_info();
    assert!(info.loaded, "still in the tray at the end");
}

#[test]
fn scripted_demonstration_loads_across_the_level0_disc() {
    // Not one lucky contact: the demonstration loads cubes placed off its
    // own spot (+-2 cm ahead and sideways, turned), as
    // `examples/robust_demo_search.rs` measured it (91% of 200 placements;
    // the first demonstration, `Motion::FIRST`, loaded 12%).
    let mut loads = Vec::new();
    // The centre, then 8 points 1.5 cm around it, each cube turned.
    for i in 0..9 {
        let a = i as f32 * core::f32::consts::FRAC_PI_4;
        let r = if i == 0 { 0.0 } else { 0.015 };
        let (ahead, lateral, yaw) = (0.05 + r * a.cos(), r * a.sin(), ((i * 37) % 90) as f32);
        let mut w = scripted::world_with_cube_at(ahead, lateral, yaw.to_radians());
        let loaded = (0..scripted::DEMO_STEPS + 20).any(|k| {
            let info = w.step(&action_for_targets(&scripted::demo_targets(k)));
            assert!(!info.fallen, "fell at step {k} (cube {ahead} {lateral} {yaw})");
            info.loaded
        });
        loads.push((ahead, lateral, yaw, loaded));
    }
    let n = loads.iter().filter(|l| l.3).count();
    assert!(n >= 8, "{n} of 9 loaded: {loads:?}");
}

#[test]
fn ground_scoop_starts_begin_mid_motion_with_full_time() {
    let starts = scripted::ground_scoop_starts();
    assert_eq!(starts.len(), scripted::DEMO_STATES);
    let scene = SceneConfig { ground_scoop_fraction: 1.0, ..SceneConfig::default() };
    let plain = World::new(SceneConfig::default(), 5);
    let mut w = World::with_starts(scene.clone(), scripted::demonstration_starts(), 5);
    let mut moved = 0;
    for seed in 0..12 {
        let info = w.reset(seed);
        let m = info.metrics;
        assert!(m.approach.is_none() && m.scoop.is_none() && m.toss.is_none() && m.load.is_none(), "{m:?}");
        assert!(info.done.is_none() && !info.loaded);
        let scoop_sim::StartKind::Demo(k) = w.start_kind() else { panic!("{:?}", w.start_kind()) };
        // Not the placement's cube: the demo's, near the scoop until the
        // toss throws it.
        moved += (w.object_position(0) != plain.object_position(0)) as usize;
        if (k as usize) < scripted::SCOOP_STEPS / scripted::DEMO_STRIDE {
            assert!(horiz(w.scoop_center_fk(), w.object_position(0)) < 0.3, "state {k}: the cube is at the scoop");
        }
    }
    assert!(moved >= 11, "{moved}");
    // Backplay: only the states from the first one asked for.
    let late = SceneConfig { demo_first_state: 20, ..scene.clone() };
    let mut w = World::with_starts(late, scripted::demonstration_starts(), 1);
    for seed in 0..12 {
        w.reset(seed);
        assert!(matches!(w.start_kind(), scoop_sim::StartKind::Demo(k) if k >= 20), "{:?}", w.start_kind());
    }
    // Off: the placement's stream is untouched.
    let mut a =
        World::with_starts(SceneConfig { ground_scoop_fraction: 0.0, ..scene }, scripted::demonstration_starts(), 9);
    let mut b = World::new(SceneConfig::default(), 9);
    assert_eq!(a.reset(3).target, b.reset(3).target);
    assert_eq!(a.object_position(0), b.object_position(0));
}

#[test]
fn settled_ground_starts_place_the_cube_around_the_demonstrations_first_state() {
    let demo = {
        let mut w = World::with_starts(SceneConfig::default(), scripted::demonstration_starts(), 0);
        w.start_from_demo(0);
        (w.object_position(0), w.trunk_pose().translation.z)
    };
    let scene = SceneConfig {
        settled_start: true,
        placement: Placement::ScoopFront { radius: 0.02 },
        ..SceneConfig::default()
    };
    let mut w = World::with_starts(scene.clone(), scripted::demonstration_starts(), 1);
    let mut spread = 0.0f32;
    for seed in 0..16 {
        let info = w.reset(seed);
        assert_eq!(w.start_kind(), scoop_sim::StartKind::Ground);
        assert!(info.done.is_none() && info.metrics.load.is_none());
        assert!((w.trunk_pose().translation.z - demo.1).abs() < 1e-6, "the settled robot, not the drop");
        let d = horiz(w.object_position(0), demo.0);
        assert!(d <= 0.02 + 1e-4, "{d}");
        spread = spread.max(d);
    }
    assert!(spread > 0.01, "the disc is sampled: {spread}");
    // Off: the robot starts at the start height as before.
    let mut plain = World::new(SceneConfig { settled_start: false, ..scene }, 1);
    plain.reset(0);
    assert!(plain.trunk_pose().translation.z > demo.1 + 0.01);
}

/// Start states are data a world is given: a world asked to start along
/// the demonstration but given none says so instead of quietly starting
/// from the placement.
#[test]
#[should_panic(expected = "SceneConfig::ground_scoop_fraction needs the demonstration's states")]
fn a_demonstration_start_without_the_demonstration_is_refused() {
    World::new(SceneConfig { ground_scoop_fraction: 1.0, ..SceneConfig::default() }, 5);
}

/// A robot resting tilted between 30 and 60 degrees (on a thigh, say)
/// counts as fallen once the episode's `down_limit` has passed, and only
/// with one set: the trunk criteria alone do not see it in that time.
#[test]
fn a_robot_down_on_its_side_falls_after_the_down_limit() {
    let tilted = |down_limit: f32| {
        let mut cfg = SceneConfig::default();
        cfg.episode.down_limit = down_limit;
        let mut w = World::new(cfg, 4);
        // The whole robot rolled 40 degrees about the trunk's x axis.
        let mut r = w.robot_snapshot();
        use rapier3d::prelude::{Pose, Rotation};
        let pivot = r.bodies[0].pose.translation;
        let roll = Rotation::from_rotation_x(40f32.to_radians());
        for b in &mut r.bodies {
            let p = pivot + roll * (b.pose.translation - pivot);
            b.pose = Pose::from_parts(p, roll * b.pose.rotation);
        }
        w.reset_to(&r, 4);
        let hold = DEFAULT_POSE.map(|_| 0.0);
        (0..6).map(|_| w.step(&hold).fallen).collect::<Vec<bool>>()
    };
    let with = tilted(0.1);
    assert!(!with[0] && *with.last().unwrap(), "falls once 0.1 s of tilt have passed: {with:?}");
    assert!(tilted(f32::INFINITY).iter().all(|f| !f), "the trunk criteria alone wait longer");
}
