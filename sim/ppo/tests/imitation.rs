//! The auxiliary imitation loss pulls the actor's mean towards the
//! demonstrated actions, and refuses data that does not fit the actor.

use scoop_ppo::point_mass::PointMass;
use scoop_ppo::{Imitation, PpoConfig, Trainer, VecEnv};

fn cfg() -> PpoConfig {
    PpoConfig {
        seed: 4,
        actor_hidden: vec![16, 16],
        critic_hidden: vec![16],
        num_steps_per_env: 16,
        ..PpoConfig::default()
    }
}

/// Mean squared error of the actor's mean to `target` on `obs`.
fn error(t: &mut Trainer<PointMass>, obs: &[f32], target: f32) -> f32 {
    let n = obs.len() / t.env().obs_dim();
    let m = t.act_mean(obs, n);
    m.iter().map(|a| (a - target).powi(2)).sum::<f32>() / m.len() as f32
}

#[test]
fn imitation_pulls_the_actor_to_the_demonstration() {
    let env = PointMass::new(8, 1);
    let (od, ad) = (env.obs_dim(), env.act_dim());
    let obs: Vec<f32> = (0..64 * od).map(|i| ((i * 37 % 101) as f32 / 50.0) - 1.0).collect();
    let actions = vec![0.7; 64 * ad];
    let run = |coef: f32| {
        let mut t = Trainer::new(PointMass::new(8, 1), cfg()).unwrap();
        t.set_imitation(Imitation { obs: obs.clone(), actions: actions.clone(), coef, decay: 1.0 }).unwrap();
        let before = error(&mut t, &obs, 0.7);
        for _ in 0..10 {
            t.iterate();
        }
        (before, error(&mut t, &obs, 0.7))
    };
    let (b0, a0) = run(0.0);
    let (b1, a1) = run(20.0);
    assert_eq!(b0, b1, "same start");
    assert!(a1 < 0.3 * b1 && a1 < 0.3 * a0, "imitation: {b1} -> {a1}; without: {b0} -> {a0}");
}

#[test]
fn imitation_data_must_fit_the_actor() {
    let mut t = Trainer::new(PointMass::new(4, 1), cfg()).unwrap();
    let od = t.env().obs_dim();
    let bad = Imitation { obs: vec![0.0; od * 3], actions: vec![0.0; 5], coef: 1.0, decay: 1.0 };
    assert!(t.set_imitation(bad).is_err());
    let empty = Imitation { coef: 1.0, decay: 1.0, ..Imitation::default() };
    assert!(t.set_imitation(empty).is_err());
}
