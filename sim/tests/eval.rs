//! The evaluation runners on untrained networks: plumbing and bookkeeping
//! (the trained numbers are in models/*_eval.md).

use scoop_sim::evaluation::meta::{MetaSummary, run_episodes};
use scoop_sim::evaluation::scoop_toss::{SECTORS, Stages, run_trials, sample_trials};
use scoop_sim::physics::objects::ObjectKind;
use scoop_toss::mlp::DenseMlp;
use scoop_toss::model::{Model, ModelMeta, Role, Weights};
use scoop_toss::policy::{Expert, HierarchicalPolicy, Selection};

fn model(role: Role) -> Model {
    let net = DenseMlp::random(&role.dims(), role as u64 + 11);
    Model { meta: ModelMeta::contract(role, "test: untrained"), weights: Weights::F32(net) }
}

#[test]
fn scoop_toss_trials_run_and_are_deterministic() {
    let trials = sample_trials(ObjectKind::Cube, SECTORS[0], 3, 5);
    let m = model(Role::ScoopToss);
    let a = run_trials(&m, &trials).unwrap();
    assert_eq!(a.len(), 3);
    assert_eq!(a, run_trials(&m, &trials).unwrap(), "same trials, same results");
    let s = Stages::of(&a);
    assert_eq!(s.n, 3);
    // Stages are nested in time only loosely, but a load needs the cube up.
    assert!(s.counts[3] <= s.counts[2] || s.counts[3] == 0);
    let wrong = run_trials(&model(Role::Approach), &trials).expect_err("another role's file is refused");
    assert!(matches!(wrong, scoop_sim::Error::Model { .. }), "{wrong:?}");
    assert!(wrong.to_string().contains("approach"), "{wrong}");
    assert!(run_trials(&model(Role::Meta), &trials).is_err());
}

#[test]
fn meta_episodes_count_loads_and_expert_shares() {
    let h = HierarchicalPolicy::new(&model(Role::Meta), &model(Role::Approach), &model(Role::ScoopToss)).unwrap();
    let forced = run_episodes(&h, Selection::Forced(Expert::Approach), 2, 2, 3);
    assert_eq!(forced.len(), 2);
    for e in &forced {
        assert_eq!(e.scoop_toss_steps.0, 0, "approach only");
        assert!(e.scoop_toss_steps.1 > 0);
        assert_eq!(e.loaded as usize, e.object_times.len());
    }
    let s = MetaSummary::of(&run_episodes(&h, Selection::Forced(Expert::ScoopToss), 2, 1, 3));
    assert_eq!(s.scoop_toss_share, 1.0);
}
