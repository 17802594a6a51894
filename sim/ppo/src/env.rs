//! The environment interface the trainer drives: `N` worlds stepped
//! together, observations and actions as flat row-major `[N][dim]` arrays.

/// How one episode ended, reported by the environment for logging.
#[derive(Clone, Debug, PartialEq)]
pub struct EpisodeEnd {
    /// Which world.
    pub env: usize,
    /// Whether the task was achieved, where the task defines it.
    pub success: Option<bool>,
    /// Any other per-episode numbers worth logging (name, value).
    pub metrics: Vec<(&'static str, f32)>,
}

/// What [`VecEnv::step`] fills in. The trainer owns one, sized by
/// [`StepOut::new`], and clears [`StepOut::episodes`] before every step.
#[derive(Clone, Debug)]
pub struct StepOut {
    /// Next observations `[N][obs_dim]`; for a world whose episode just
    /// ended, the first observation of its new episode (auto-reset).
    pub obs: Vec<f32>,
    /// Rewards `[N]` of the step just taken.
    pub rewards: Vec<f32>,
    /// Whether the step ended the episode `[N]`, for any reason (failure or
    /// time limit).
    pub dones: Vec<bool>,
    /// Whether the episode was cut by the time limit `[N]` (a subset of
    /// `dones`): the trainer then bootstraps its return with the value of
    /// the state it was cut in instead of treating it as terminal.
    pub time_outs: Vec<bool>,
    /// Observation of the state a timed-out episode was cut in
    /// `[N][obs_dim]`, rows of the other worlds unspecified. Empty when the
    /// environment does not provide them: the trainer then bootstraps with
    /// the value of the step's starting state, as rsl_rl does (a close
    /// approximation when one step changes the state little).
    pub terminal_obs: Vec<f32>,
    /// Episodes that ended on this step.
    pub episodes: Vec<EpisodeEnd>,
}

impl StepOut {
    /// Buffers for `num_envs` worlds; `terminal_obs` is allocated only when
    /// the environment will provide it.
    pub fn new(num_envs: usize, obs_dim: usize, with_terminal_obs: bool) -> Self {
        Self {
            obs: vec![0.0; num_envs * obs_dim],
            rewards: vec![0.0; num_envs],
            dones: vec![false; num_envs],
            time_outs: vec![false; num_envs],
            terminal_obs: if with_terminal_obs { vec![0.0; num_envs * obs_dim] } else { Vec::new() },
            episodes: Vec::new(),
        }
    }
}

/// A vectorized environment with auto-reset.
///
/// Determinism is the environment's part of the contract: given the same
/// seed, state and actions it must produce the same outputs whatever the
/// thread count (e.g. per-world random streams, results written by index).
pub trait VecEnv {
    /// Number of worlds `N`.
    fn num_envs(&self) -> usize;
    /// Observation width.
    fn obs_dim(&self) -> usize;
    /// Action width.
    fn act_dim(&self) -> usize;
    /// Whether [`StepOut::terminal_obs`] is filled for time-outs.
    fn provides_terminal_obs(&self) -> bool {
        false
    }
    /// Starts a new episode in every world and writes the first
    /// observations `[N][obs_dim]`.
    fn reset_all(&mut self, obs: &mut [f32]);
    /// Applies `actions` (`[N][act_dim]`, unclipped policy samples: clip or
    /// scale them as the task defines), advances every world one step and
    /// fills `out`, resetting worlds whose episode ended.
    fn step(&mut self, actions: &[f32], out: &mut StepOut);
    /// The environment's full state (worlds, random streams, counters), for
    /// checkpoints; `None` if it cannot be saved, in which case a resumed
    /// trainer starts fresh episodes (and is no longer bit-identical to an
    /// uninterrupted run).
    fn save_state(&self) -> Option<Vec<u8>> {
        None
    }
    /// Restores a state from [`VecEnv::save_state`].
    fn load_state(&mut self, _state: &[u8]) -> Result<(), String> {
        Err("this environment cannot restore a saved state".into())
    }
}
