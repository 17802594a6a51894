//! Rollout storage (`num_steps_per_env x num_envs` transitions) and GAE, as
//! rsl_rl's `RolloutStorage`. Transition `(t, e)` sits at flat index
//! `t * num_envs + e`, the order rsl_rl flattens in before shuffling.

/// One iteration's transitions.
#[derive(Clone, Debug)]
pub struct RolloutStorage {
    /// Worlds.
    pub num_envs: usize,
    /// Steps per world.
    pub num_steps: usize,
    /// Observation width.
    pub obs_dim: usize,
    /// Action width.
    pub act_dim: usize,
    /// Observations `[T*N][obs_dim]`.
    pub obs: Vec<f32>,
    /// Actions `[T*N][act_dim]`.
    pub actions: Vec<f32>,
    /// Rewards `[T*N]`, time-outs already bootstrapped.
    pub rewards: Vec<f32>,
    /// Episode ended after the step `[T*N]`.
    pub dones: Vec<bool>,
    /// Critic values at the observations `[T*N]`.
    pub values: Vec<f32>,
    /// Log-probabilities of the actions `[T*N]`.
    pub log_probs: Vec<f32>,
    /// Action means `[T*N][act_dim]`.
    pub means: Vec<f32>,
    /// Action std of the rollout policy `[act_dim]` (state independent).
    pub std: Vec<f32>,
    /// GAE returns `[T*N]`.
    pub returns: Vec<f32>,
    /// Advantages `[T*N]` (normalized if asked).
    pub advantages: Vec<f32>,
}

impl RolloutStorage {
    /// Zeroed storage.
    pub fn new(num_envs: usize, num_steps: usize, obs_dim: usize, act_dim: usize) -> Self {
        let n = num_envs * num_steps;
        Self {
            num_envs,
            num_steps,
            obs_dim,
            act_dim,
            obs: vec![0.0; n * obs_dim],
            actions: vec![0.0; n * act_dim],
            rewards: vec![0.0; n],
            dones: vec![false; n],
            values: vec![0.0; n],
            log_probs: vec![0.0; n],
            means: vec![0.0; n * act_dim],
            std: vec![0.0; act_dim],
            returns: vec![0.0; n],
            advantages: vec![0.0; n],
        }
    }

    /// Number of transitions.
    pub fn len(&self) -> usize {
        self.num_envs * self.num_steps
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// GAE(gamma, lambda) backwards over each world's steps, bootstrapping
    /// the last step with `last_values` `[N]` (the critic at the
    /// observation after the rollout), then `advantages = returns - values`,
    /// normalized to zero mean and unit (unbiased) std when asked.
    pub fn compute_returns(&mut self, last_values: &[f32], gamma: f32, lam: f32, normalize: bool) {
        let (ne, nt) = (self.num_envs, self.num_steps);
        assert_eq!(last_values.len(), ne, "one last value per world");
        for (e, &last) in last_values.iter().enumerate() {
            let mut advantage = 0.0f32;
            for t in (0..nt).rev() {
                let k = t * ne + e;
                let next_values = if t + 1 == nt { last } else { self.values[k + ne] };
                let not_terminal = if self.dones[k] { 0.0 } else { 1.0 };
                let delta = self.rewards[k] + not_terminal * gamma * next_values - self.values[k];
                advantage = delta + not_terminal * gamma * lam * advantage;
                self.returns[k] = advantage + self.values[k];
            }
        }
        for ((a, r), v) in self.advantages.iter_mut().zip(&self.returns).zip(&self.values) {
            *a = r - v;
        }
        if normalize && self.len() > 1 {
            let n = self.len() as f64;
            let mean = self.advantages.iter().map(|&a| a as f64).sum::<f64>() / n;
            let var = self.advantages.iter().map(|&a| (a as f64 - mean).powi(2)).sum::<f64>() / (n - 1.0);
            let (mean, denom) = (mean as f32, var.sqrt() as f32 + 1e-8);
            for a in &mut self.advantages {
                *a = (*a - mean) / denom;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gae_matches_a_hand_computation() {
        // One world, three steps, done after step 1.
        let mut s = RolloutStorage::new(1, 3, 1, 1);
        s.rewards = vec![1.0, 2.0, 3.0];
        s.values = vec![0.5, 0.25, 0.125];
        s.dones = vec![false, true, false];
        let (g, l) = (0.9f32, 0.8f32);
        s.compute_returns(&[1.0], g, l, false);
        let d2 = 3.0 + g * 1.0 - 0.125;
        let d1 = 2.0 - 0.25;
        let d0 = 1.0 + g * 0.25 - 0.5;
        let a = [d0 + g * l * d1, d1, d2];
        for (t, &want) in a.iter().enumerate() {
            assert!((s.advantages[t] - want).abs() < 1e-6, "t {t}: {} vs {want}", s.advantages[t]);
            assert!((s.returns[t] - (want + s.values[t])).abs() < 1e-6);
        }
        s.compute_returns(&[1.0], g, l, true);
        let mean: f32 = s.advantages.iter().sum::<f32>() / 3.0;
        let var: f32 = s.advantages.iter().map(|a| (a - mean).powi(2)).sum::<f32>() / 2.0;
        assert!(mean.abs() < 1e-6 && (var - 1.0).abs() < 1e-5);
    }
}
