//! Changed worlds (`scoop_sim::physics::dynamics`): each change does what it says,
//! nominal changes nothing, randomisation draws per episode seed.

use scoop_sim::physics::dynamics::{Dynamics, Push, Randomization};
use scoop_sim::{SceneConfig, World};
use scoop_toss::robot::NUM_JOINTS;

fn world(d: Dynamics, seed: u64) -> World {
    World::new(SceneConfig { dynamics: d, ..SceneConfig::default() }, seed)
}

fn run(w: &mut World, action: [f32; NUM_JOINTS], steps: usize) -> scoop_sim::StepInfo {
    let mut info = w.current_info();
    for _ in 0..steps {
        info = w.step(&action);
    }
    info
}

#[test]
fn nominal_is_the_default_world() {
    let mut a = World::new(SceneConfig::default(), 4);
    let mut b = world(Dynamics::NOMINAL, 4);
    let (x, y) = (run(&mut a, [0.3; NUM_JOINTS], 30), run(&mut b, [0.3; NUM_JOINTS], 30));
    assert_eq!(x.observation.0, y.observation.0);
    assert_eq!(a.dynamics(), Dynamics::NOMINAL);
}

#[test]
fn friction_and_mass_change_the_build() {
    let d = Dynamics { foot_friction: Some(0.6), mass_scale: 1.2, payload_kg: 0.5, ..Dynamics::NOMINAL };
    let (mut w, mut n) = (world(d, 1), world(Dynamics::NOMINAL, 1));
    // Mass properties are gathered at the first step.
    run(&mut w, [0.0; NUM_JOINTS], 1);
    run(&mut n, [0.0; NUM_JOINTS], 1);
    let h = w.handles();
    for f in h.feet {
        let c = &w.physics().colliders[f];
        assert_eq!(c.friction(), 0.6);
        assert_eq!(c.friction_combine_rule(), rapier3d::prelude::CoefficientCombineRule::Multiply);
    }
    let m = |w: &World| w.physics().bodies[w.handles().trunk].mass();
    // The trunk's body carries the tray (0.4 kg) and the scoop mount
    // besides the trunk's own inertial, which alone is scaled.
    let trunk = scoop_sim::physics::model::TRUNK.mass;
    let want = m(&n) + 0.2 * trunk + 0.5;
    assert!((m(&w) - want).abs() < 1e-3, "{} vs {want}", m(&w));
}

#[test]
fn latency_delays_the_targets_and_weak_motors_move_less() {
    let kick = [0.0, 1.0, -1.0, 0.0, 1.0, -1.0, 0.0, 1.0, -1.0, 0.0, 1.0, -1.0];
    let moved = |d: Dynamics| {
        let mut w = world(d, 2);
        let q0 = w.current_info().state.q;
        let q = w.step(&kick).state.q;
        (0..NUM_JOINTS).map(|j| (q[j] - q0[j]).abs()).sum::<f32>()
    };
    let nominal = moved(Dynamics::NOMINAL);
    let late = moved(Dynamics { latency_substeps: 4, ..Dynamics::NOMINAL });
    let weak = moved(Dynamics { motor_strength: 0.5, ..Dynamics::NOMINAL });
    assert!(late < 0.5 * nominal, "20 ms late: {late} vs {nominal}");
    assert!(weak < nominal, "half the torque: {weak} vs {nominal}");
}

#[test]
fn sensor_noise_is_seeded_and_leaves_the_state_alone() {
    let d = Dynamics { obs_noise: 1.0, ..Dynamics::NOMINAL };
    let (mut a, mut b, mut clean) = (world(d, 3), world(d, 3), world(Dynamics::NOMINAL, 3));
    let (x, y, z) =
        (run(&mut a, [0.0; NUM_JOINTS], 5), run(&mut b, [0.0; NUM_JOINTS], 5), run(&mut clean, [0.0; NUM_JOINTS], 5));
    assert_eq!(x.observation.0, y.observation.0, "same seed, same noise");
    assert_ne!(x.observation.0, z.observation.0, "noisy");
    assert_eq!(x.state.q, z.state.q, "the physics is not changed by sensor noise");
    assert_eq!(a.current_info().observation.0, x.observation.0, "reading again gives the same observation");
}

#[test]
fn pushes_kick_the_trunk_at_their_interval() {
    let d = Dynamics { push: Some(Push { interval_s: 0.1, max_speed: 1.0 }), ..Dynamics::NOMINAL };
    let speed = |w: &World| {
        let v = w.physics().bodies[w.handles().trunk].linvel();
        v.x.hypot(v.y)
    };
    let (mut p, mut n) = (world(d, 5), world(Dynamics::NOMINAL, 5));
    run(&mut p, [0.0; NUM_JOINTS], 6);
    run(&mut n, [0.0; NUM_JOINTS], 6);
    assert!(speed(&p) > speed(&n) + 0.05, "{} vs {}", speed(&p), speed(&n));
}

#[test]
fn randomisation_draws_per_episode() {
    let cfg = SceneConfig { randomization: Some(Randomization::standard()), ..SceneConfig::default() };
    let (a, b) = (World::new(cfg.clone(), 10), World::new(cfg.clone(), 11));
    assert_ne!(a.dynamics(), b.dynamics());
    let mut c = World::new(cfg, 10);
    assert_eq!(c.dynamics(), a.dynamics());
    c.reset(11);
    assert_eq!(c.dynamics(), b.dynamics(), "a reset draws for its seed");
}
