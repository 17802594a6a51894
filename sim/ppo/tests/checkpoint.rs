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
