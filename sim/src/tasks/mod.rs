//! Training tasks: what a world's step is worth (reward), when an episode
//! succeeds, and which scene it runs in. Each task's reward lives in ONE
//! file ([`approach`], [`scoop_toss`]); [`crate::training::rl::TaskEnv`] turns a task plus the
//! vectorized simulator into a `scoop_ppo::VecEnv`. [`scripted`] holds the
//! scripted scoop and toss motions, whose states scoop_toss episodes may
//! start from.

use ::scoop_toss::robot::NUM_JOINTS;

use crate::physics::config::SceneConfig;
use crate::physics::world::{StepInfo, World};

pub mod approach;
pub mod counts;
pub mod meta;
pub mod motion_search;
pub mod scoop_toss;
pub mod scripted;

/// Everything a task may look at after one policy step of one world.
pub struct StepContext<'a> {
    /// What the step produced (observation, torques, metrics, done).
    pub info: &'a StepInfo,
    /// The world after the step (poses, velocities).
    pub world: &'a World,
    /// The action applied this step (clipped to the contract's clip).
    pub action: &'a [f32; NUM_JOINTS],
    /// The action applied the step before (zero at an episode's start).
    pub prev_action: &'a [f32; NUM_JOINTS],
    /// Joint velocities before this step, rad/s.
    pub prev_dq: &'a [f32; NUM_JOINTS],
    /// Objects loaded (and retained) before this step.
    pub prev_loaded_objects: u32,
}

/// A task's verdict on one step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Outcome {
    /// The reward of the step.
    pub reward: f32,
    /// The task was achieved: the episode ends here as a success.
    pub success: bool,
}

/// A task's curriculum as the training log records it.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ProgressFields {
    /// Curriculum level (0 without a curriculum).
    pub level: u32,
    /// Placement radius, m ([`Task::curriculum_level`]).
    pub radius: f32,
    /// Load time limit, s (0 when the task has none).
    pub load_time_limit: f32,
    /// First demonstration state starts draw (backplay), if the task uses
    /// demonstration starts.
    pub demo_first_state: Option<usize>,
}

/// A training task.
pub trait Task: Sync {
    /// Short name (`approach`), used for file names.
    fn name(&self) -> &'static str;
    /// The scene every world runs (depends on the curriculum state).
    fn scene(&self) -> SceneConfig;
    /// The start states the scene's start options draw from (default:
    /// none; the STI buffer of a fine-tuning run is added by its
    /// environment).
    fn start_states(&self) -> crate::physics::world::StartStates {
        crate::physics::world::StartStates::default()
    }
    /// Reward and success of one step.
    fn evaluate(&self, ctx: &StepContext<'_>) -> Outcome;
    /// Which of the ended episodes count as successes for the curriculum
    /// (default: the task's successes).
    fn curriculum_successes(&self, counts: &counts::EpisodeCounts) -> u64 {
        counts.successes
    }
    /// How many of the ended episodes the curriculum decision pools (default
    /// all; a task whose episodes start in several ways counts only the
    /// start it gates).
    fn curriculum_episodes(&self, counts: &counts::EpisodeCounts) -> u64 {
        counts.episodes
    }
    /// Whether an episode cut by the load time limit ends as a failure
    /// (terminal: no value beyond it) rather than as a time-out whose return
    /// is bootstrapped (default).
    fn load_limit_terminal(&self) -> bool {
        false
    }
    /// Update of the task's start states between iterations (backplay);
    /// returns whether the scene changed.
    fn update_starts(&mut self, _counts: &counts::EpisodeCounts) -> bool {
        false
    }
    /// Curriculum update between iterations from the episodes that ended
    /// in it (`episodes`, of which `successes` count, see
    /// [`Task::curriculum_successes`]); returns whether the scene changed.
    fn update_curriculum(&mut self, _episodes: u64, _successes: u64) -> bool {
        false
    }
    /// The curriculum's level as one number for logs (a placement radius,
    /// m).
    fn curriculum_level(&self) -> f32 {
        0.0
    }
    /// The curriculum's state for the training log.
    fn progress_fields(&self) -> ProgressFields {
        ProgressFields { radius: self.curriculum_level(), ..ProgressFields::default() }
    }
    /// Curriculum state, saved in checkpoints.
    fn curriculum_state(&self) -> Vec<f32> {
        Vec::new()
    }
    /// Restores [`Task::curriculum_state`].
    fn set_curriculum_state(&mut self, _state: &[f32]) -> crate::Result<()> {
        Ok(())
    }
    /// One line describing the options in force (provenance, model card).
    fn describe(&self) -> String;
}

/// r_reg of the paper (appendix C), the same form for every policy, with
/// `w = [w6, w7, w8]`: `[w6 |joint acc|^2, w7 |a_{t-1} - a_t|^2, w8 |tau|^2]`,
/// the joint acceleration a finite difference over the policy period.
pub fn regularization(
    w: [f32; 3],
    dq: &[f32; NUM_JOINTS],
    prev_dq: &[f32; NUM_JOINTS],
    action: &[f32; NUM_JOINTS],
    prev_action: &[f32; NUM_JOINTS],
    torques: &[f32; NUM_JOINTS],
) -> [f32; 3] {
    let sq = |f: &dyn Fn(usize) -> f32| (0..NUM_JOINTS).map(|j| f(j).powi(2)).sum::<f32>();
    [
        w[0] * sq(&|j| (dq[j] - prev_dq[j]) / ::scoop_toss::robot::CONTROL_DT),
        w[1] * sq(&|j| prev_action[j] - action[j]),
        w[2] * sq(&|j| torques[j]),
    ]
}

/// Adds an iteration's ended episodes to a curriculum's pool `(episodes,
/// successes)`; once it holds at least `min_episodes` (and one), empties it
/// and returns the pooled success rate for the decision.
pub fn pooled_rate(pool: &mut (u64, u64), episodes: u64, successes: u64, min_episodes: u64) -> Option<f32> {
    pool.0 += episodes;
    pool.1 += successes;
    if pool.0 < min_episodes.max(1) {
        return None;
    }
    let rate = pool.1 as f32 / pool.0 as f32;
    *pool = (0, 0);
    Some(rate)
}

/// The observation scales every task's training environment applies (and every
/// exported model file therefore records).
pub fn training_scales() -> ::scoop_toss::observation::ObservationScales {
    ::scoop_toss::observation::ObservationScales::default()
}
