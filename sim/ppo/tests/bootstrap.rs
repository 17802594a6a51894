//! Time-out bootstrapping: a time-out adds gamma * V(cut state) to the last
//! reward (V of the reported terminal observation, else of the step's start
//! state, as rsl_rl); a failure adds nothing.

use scoop_ppo::{EpisodeEnd, PpoConfig, StepOut, Trainer, VecEnv};

/// One-step episodes with reward 1: odd steps end by time-out, even ones
/// by failure. Observations count the steps.
struct Flip {
    t: u32,
    terminal: bool,
}

impl VecEnv for Flip {
    fn num_envs(&self) -> usize {
        1
    }
    fn obs_dim(&self) -> usize {
        2
    }
    fn act_dim(&self) -> usize {
        1
    }
    fn provides_terminal_obs(&self) -> bool {
        self.terminal
    }
    fn reset_all(&mut self, obs: &mut [f32]) {
        obs.copy_from_slice(&[0.0, 1.0]);
    }
    fn step(&mut self, _actions: &[f32], out: &mut StepOut) {
        self.t += 1;
        out.rewards[0] = 1.0;
        out.dones[0] = true;
        out.time_outs[0] = self.t % 2 == 1;
        if self.terminal {
            out.terminal_obs.copy_from_slice(&[5.0, -3.0]);
        }
        out.obs.copy_from_slice(&[self.t as f32 * 0.1, 1.0]);
        out.episodes.push(EpisodeEnd { env: 0, success: None, metrics: vec![] });
    }
}

fn run(terminal: bool) {
    let cfg = PpoConfig {
        num_steps_per_env: 6,
        num_mini_batches: 2,
        actor_hidden: vec![4],
        critic_hidden: vec![4],
        ..PpoConfig::default()
    };
    let mut t = Trainer::new(Flip { t: 0, terminal }, cfg).unwrap();
    let before = t.actor_critic().clone();
    t.iterate();
    let s = t.storage();
    let mut cache = scoop_ppo::mlp::MlpCache::default();
    let v_terminal = before.critic.forward(&[5.0, -3.0], 1, &mut cache)[0];
    for k in 0..6 {
        let timed_out = k % 2 == 0; // step k + 1 is odd
        let boot = if terminal { v_terminal } else { s.values[k] };
        let want = if timed_out { 1.0 + 0.99 * boot } else { 1.0 };
        assert_eq!(s.rewards[k], want, "step {k} (terminal obs: {terminal})");
        assert!(s.dones[k]);
    }
}

#[test]
fn time_outs_bootstrap_from_the_terminal_observation() {
    run(true);
}

#[test]
fn time_outs_bootstrap_from_the_start_state_without_one() {
    run(false);
}
