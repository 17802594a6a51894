//! The trained actor runs identically in the runtime: export ->
//! `Model` -> file bytes -> `PolicyNetwork`; and imports back exactly.

use scoop_ppo::{EpisodeEnd, PpoConfig, StepOut, Trainer, VecEnv};
use scoop_toss::model::{Model, ModelMeta, Role};
use scoop_toss::observation::{OBS_DIM, Observation, ObservationScales};
use scoop_toss::policy::PolicyNetwork;
use scoop_toss::robot::NUM_JOINTS;

/// A stand-in with the robot's widths: observations follow a deterministic
/// pseudo-random walk, reward favours small actions. Only here to give the
/// trainer something to update on.
struct Dummy {
    n: usize,
    t: u32,
}

impl Dummy {
    fn obs(&self, out: &mut [f32]) {
        for (k, o) in out.iter_mut().enumerate() {
            *o = ((k as f32 * 0.37 + self.t as f32 * 0.11).sin()) * 2.0;
        }
    }
}

impl VecEnv for Dummy {
    fn num_envs(&self) -> usize {
        self.n
    }
    fn obs_dim(&self) -> usize {
        OBS_DIM
    }
    fn act_dim(&self) -> usize {
        NUM_JOINTS
    }
    fn reset_all(&mut self, obs: &mut [f32]) {
        self.t = 0;
        self.obs(obs);
    }
    fn step(&mut self, actions: &[f32], out: &mut StepOut) {
        self.t += 1;
        self.obs(&mut out.obs);
        for (i, a) in actions.chunks_exact(NUM_JOINTS).enumerate() {
            out.rewards[i] = -a.iter().map(|x| x * x).sum::<f32>() * 0.01;
            out.dones[i] = self.t.is_multiple_of(10);
            out.time_outs[i] = out.dones[i];
            if out.dones[i] {
                out.episodes.push(EpisodeEnd { env: i, success: None, metrics: vec![] });
            }
        }
    }
}

fn trained() -> Trainer<Dummy> {
    let cfg = PpoConfig { num_steps_per_env: 8, ..PpoConfig::default() };
    let mut t = Trainer::new(Dummy { n: 8, t: 0 }, cfg).unwrap();
    t.iterate();
    t
}

fn observations() -> Vec<[f32; OBS_DIM]> {
    (0..16).map(|s| std::array::from_fn(|k| ((k * 7 + s * 13) as f32 * 0.29).sin() * 3.0)).collect()
}

fn max_diff(trainer: &mut Trainer<Dummy>, net: &mut PolicyNetwork, scales: &ObservationScales) -> f32 {
    let mut worst = 0.0f32;
    for raw in observations() {
        let mut out = [0.0f32; NUM_JOINTS];
        net.run(&Observation(raw), &mut out);
        // The trainer sees what the runtime feeds its network: scaled,
        // clipped observations.
        let mut scaled = [0.0f32; OBS_DIM];
        scales.apply(&Observation(raw), &mut scaled);
        let mean = trainer.act_mean(&scaled, 1);
        for (a, b) in out.iter().zip(&mean) {
            worst = worst.max((a - b).abs());
        }
    }
    worst
}

#[test]
fn exported_actor_matches_in_the_runtime() {
    let mut trainer = trained();
    // Both with unit scales and with the contract's scales.
    for scales in [ObservationScales { scale: vec![1.0; OBS_DIM], clip: 100.0 }, ObservationScales::default()] {
        let mut meta = ModelMeta::contract(Role::Approach, "scoop-ppo export test");
        meta.obs = scales.clone();
        let bytes = trainer.export_model(meta).to_bytes().unwrap();
        let model = Model::from_bytes(&bytes).unwrap();
        let mut net = PolicyNetwork::new(&model, Role::Approach).unwrap();
        let worst = max_diff(&mut trainer, &mut net, &scales);
        assert!(worst < 1e-5, "runtime vs trainer actor mean differ by {worst}");
    }
}

#[test]
fn warm_start_imports_the_exported_actor_exactly() {
    let a = trained();
    let model = a.export_model(ModelMeta::contract(Role::Approach, "warm start"));
    let mut b = Trainer::new(Dummy { n: 8, t: 0 }, PpoConfig { seed: 77, ..PpoConfig::default() }).unwrap();
    assert_ne!(b.actor_critic().actor, a.actor_critic().actor);
    b.warm_start_from_model(&model).unwrap();
    assert_eq!(b.actor_critic().actor, a.actor_critic().actor);
    let small = Trainer::new(Dummy { n: 2, t: 0 }, PpoConfig { actor_hidden: vec![8], ..PpoConfig::default() });
    assert!(small.unwrap().warm_start_from_model(&model).is_err());
}
