//! Checkpoint resume is bit-identical to an uninterrupted run, and training
//! is bit-reproducible for a seed.

use scoop_ppo::point_mass::PointMass;
use scoop_ppo::{PpoConfig, Trainer, TrainerState, VecEnv};

fn cfg() -> PpoConfig {
    PpoConfig {
        seed: 9,
        actor_hidden: vec![16, 16],
        critic_hidden: vec![16],
        num_steps_per_env: 16,
        ..PpoConfig::default()
    }
}

/// Exact bytes of a state: f32 compared by bits (so -0.0 != 0.0 and NaN
/// would be caught too).
fn bytes(s: &TrainerState) -> Vec<u8> {
    bincode::serde::encode_to_vec(s, bincode::config::standard()).unwrap()
}

#[test]
fn resume_continues_bit_for_bit() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("ckpt.bin");
    let mut a = Trainer::new(PointMass::new(32, 4), cfg()).unwrap();
    for _ in 0..3 {
        a.iterate();
    }
    a.save(&path).unwrap();
    assert!(!dir.path().join("ckpt.bin.tmp").exists(), "temporary file left behind");
    // A differently seeded environment: everything must come from the file.
    let mut b = Trainer::load(&path, PointMass::new(32, 999)).unwrap();
    assert_eq!(bytes(a.state()), bytes(b.state()));
    assert_eq!(b.iteration(), 3);
    let (sa, sb) = (a.iterate(), b.iterate());
    assert_eq!(bytes(a.state()), bytes(b.state()), "states diverged after resume");
    assert_eq!(a.env().save_state(), b.env().save_state());
    assert_eq!((sa.mean_reward, sa.kl, sa.value_loss), (sb.mean_reward, sb.kl, sb.value_loss));
}

#[test]
fn training_is_reproducible_for_a_seed() {
    let run = |seed| {
        let mut t = Trainer::new(PointMass::new(16, 1), PpoConfig { seed, ..cfg() }).unwrap();
        for _ in 0..3 {
            t.iterate();
        }
        bytes(t.state())
    };
    assert_eq!(run(5), run(5));
    assert_ne!(run(5), run(6));
}

#[test]
fn bad_files_are_refused_with_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("ckpt.bin");
    let t = Trainer::new(PointMass::new(4, 1), cfg()).unwrap();
    t.save(&path).unwrap();
    let good = std::fs::read(&path).unwrap();

    std::fs::write(&path, &good[..good.len() / 2]).unwrap();
    let e = Trainer::load(&path, PointMass::new(4, 1)).err().unwrap().to_string();
    assert!(e.contains("corrupt"), "{e}");

    std::fs::write(&path, b"not a checkpoint at all").unwrap();
    let e = Trainer::load(&path, PointMass::new(4, 1)).err().unwrap().to_string();
    assert!(e.contains("not a scoop-ppo checkpoint"), "{e}");

    std::fs::write(&path, &good).unwrap();
    let e = Trainer::load(&path, PointMass::new(5, 1)).err().unwrap().to_string();
    assert!(e.contains("worlds"), "{e}");
}

#[test]
fn critic_warm_up_keeps_the_actor_and_trains_the_critic() {
    let mut t = Trainer::new(PointMass::new(8, 3), cfg()).unwrap();
    t.freeze_actor_until(2);
    let (actor0, critic0, std0) =
        (t.state().ac.actor.params().to_vec(), t.state().ac.critic.params().to_vec(), t.state().ac.log_std.clone());
    t.iterate();
    t.iterate();
    assert_eq!(t.state().ac.actor.params(), &actor0[..], "actor frozen for two iterations");
    assert_eq!(t.state().ac.log_std, std0);
    assert_ne!(t.state().ac.critic.params(), &critic0[..], "the critic learns meanwhile");
    // Adam has seen the frozen actor's gradients: its first step divides by
    // a second moment that is not zero.
    let na = actor0.len();
    assert!(t.state().adam.v[..na].iter().any(|&v| v > 0.0));
    t.iterate();
    assert_ne!(t.state().ac.actor.params(), &actor0[..], "the actor trains from iteration 2 on");
}

#[test]
fn a_fixed_critic_rate_and_separate_clips_move_each_network_on_its_own() {
    // A critic rate of 0 leaves the critic as it was while the actor trains.
    let still = PpoConfig { critic_learning_rate: Some(0.0), separate_grad_clip: true, ..cfg() };
    let mut t = Trainer::new(PointMass::new(8, 3), still).unwrap();
    let (actor0, critic0) = (t.state().ac.actor.params().to_vec(), t.state().ac.critic.params().to_vec());
    t.iterate();
    assert_eq!(t.state().ac.critic.params(), &critic0[..]);
    assert_ne!(t.state().ac.actor.params(), &actor0[..]);
    // Separate clips give a different update than one shared clip.
    let mut a = Trainer::new(PointMass::new(8, 3), PpoConfig { separate_grad_clip: true, ..cfg() }).unwrap();
    let mut b = Trainer::new(PointMass::new(8, 3), cfg()).unwrap();
    a.iterate();
    b.iterate();
    assert_ne!(a.state().ac.actor.params(), b.state().ac.actor.params());
}
