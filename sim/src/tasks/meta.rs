//! The meta-policy task (paper, section 3.3 and appendix E): five cubes
//! within 5 m of the base, the target is the nearest uncollected cube (a new
//! one once the current one has been loaded and retained), and every step
//! the meta-policy picks the expert that acts. THE reward of `pi_meta` is
//! [`reward_terms`]:
//!
//! ```text
//! r_meta = r_toss + b_load_objs + r_reg,   b_load_objs = 100 * N_loaded
//! ```
//!
//! - r_toss of the current target (as in the scoop_toss task);
//! - `N_loaded`: objects loaded (and retained 5 s) so far in the episode,
//!   paid on every step, so each load raises the reward of every later step;
//! - r_reg with the scoop_toss weights ("based on r_scoop_toss").
//!
//! The action the policy learns is the expert choice; the experts' joint
//! actions are what the world receives ([`crate::training::rl::TaskEnv::with_experts`]).
//! The episode ends when all cubes are collected, at a fall, or at the time
//! limit (a time-out, bootstrapped).

use ::scoop_toss::robot::CONTROL_DT;

use super::scoop_toss::{ScoopTossWeights, toss_term};
use super::{Outcome, StepContext, Task};
use crate::physics::config::{Placement, SceneConfig};
use crate::physics::world::DoneReason;

/// Per-object bonus of b_load_objs (paper: 100).
pub const LOAD_OBJS_BONUS: f32 = 100.0;

/// The reward's terms, each already weighted.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RewardTerms {
    /// r_toss of the current target.
    pub toss: f32,
    /// `100 * N_loaded`.
    pub load_objs: f32,
    /// r_reg.
    pub regularization: f32,
}

impl RewardTerms {
    /// The paper's reward: all terms summed.
    pub fn total(&self) -> f32 {
        self.toss + self.load_objs + self.regularization
    }
}

/// The meta reward's terms.
pub fn reward_terms(
    w: &ScoopTossWeights,
    object_height: f32,
    object_tray_distance: f32,
    loaded_objects: u32,
    reg: f32,
) -> RewardTerms {
    RewardTerms {
        toss: toss_term(w, object_height, object_tray_distance),
        load_objs: LOAD_OBJS_BONUS * loaded_objects as f32,
        regularization: reg,
    }
}

/// The task's options. `Default` is the paper's setup.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MetaOptions {
    /// Cubes in the scene (paper: 5).
    pub objects: usize,
    /// Placement radius around the base, m (paper: 5).
    pub radius: f32,
    /// Episode time limit, s (paper: not stated for training; the
    /// evaluation runs 100 s).
    pub timeout: f32,
    /// Factor on r_reg (paper: 1).
    pub reg_scale: f32,
    /// Multiply the reward by the policy period 0.02 s.
    pub dt_scale: bool,
    /// Added to the reward of a fall step (paper: 0).
    pub fall_penalty: f32,
    /// Pay the load bonus once per load instead of `100 * N_loaded` every
    /// step: the paper's "No Extra Bonus" ablation (Table 4).
    pub single_load_bonus: bool,
    /// Solver iterations.
    pub solver_iterations: usize,
}

impl Default for MetaOptions {
    fn default() -> Self {
        Self {
            objects: 5,
            radius: 5.0,
            timeout: 100.0,
            reg_scale: 1.0,
            dt_scale: false,
            fall_penalty: 0.0,
            single_load_bonus: false,
            solver_iterations: crate::physics::model::SOLVER_ITERATIONS,
        }
    }
}

/// The meta-policy task.
#[derive(Clone, Debug, PartialEq)]
pub struct Meta {
    /// Options.
    pub options: MetaOptions,
    /// Which expert files the environment runs (names and content hashes),
    /// for the provenance.
    pub experts: String,
}

impl Meta {
    /// The task with `options`.
    pub fn new(options: MetaOptions) -> Self {
        Self { options, experts: String::new() }
    }

    /// The scene: the evaluation's ([`crate::physics::config::collect_scene`]: cubes
    /// within 5 m, at least 0.5 m from the base, a load counts once the
    /// cube stayed 0.5 s in the tray) with `objects` cubes and the time
    /// limit of the options.
    pub fn scene_with(options: &MetaOptions) -> SceneConfig {
        let mut s = crate::physics::config::collect_scene(options.objects);
        s.placement = Placement::AroundBase { radius: options.radius, min: 0.5 };
        s.episode.timeout = options.timeout;
        s.episode.load_time_limit = f32::INFINITY;
        s.solver_iterations = options.solver_iterations;
        s
    }
}

impl Task for Meta {
    fn name(&self) -> &'static str {
        "meta"
    }

    fn scene(&self) -> SceneConfig {
        Self::scene_with(&self.options)
    }

    fn evaluate(&self, ctx: &StepContext<'_>) -> Outcome {
        let o = &self.options;
        let w = ScoopTossWeights::PAPER;
        let info = ctx.info;
        let reg: f32 = super::regularization(
            [w.w6, w.w7, w.w8],
            &info.state.dq,
            ctx.prev_dq,
            ctx.action,
            ctx.prev_action,
            &info.torques,
        )
        .iter()
        .sum();
        let loaded = if o.single_load_bonus {
            // Paid on the step a load completes: the count went up.
            u32::from(info.metrics.loaded_objects > ctx.prev_loaded_objects)
        } else {
            info.metrics.loaded_objects
        };
        // Without a target left (all collected) there is no toss term.
        let (h, d) = if info.target.is_some() { (info.object_height, info.object_tray_distance) } else { (0.0, 0.0) };
        let terms = reward_terms(&w, h, d, loaded, reg);
        let mut r = terms.toss + terms.load_objs + o.reg_scale * terms.regularization;
        if info.fallen {
            r += o.fall_penalty;
        }
        if o.dt_scale {
            r *= CONTROL_DT;
        }
        Outcome { reward: r, success: info.done == Some(DoneReason::Loaded) }
    }

    fn describe(&self) -> String {
        let o = &self.options;
        format!(
            "meta: {} cubes within {} m, timeout {} s, b_load_objs {} x N_loaded {}, reg_scale {}, dt_scale {}, fall_penalty {}, solver_iterations {}, experts {}",
            o.objects,
            o.radius,
            o.timeout,
            LOAD_OBJS_BONUS,
            if o.single_load_bonus { "once per load (No Extra Bonus ablation)" } else { "per step" },
            o.reg_scale,
            o.dt_scale,
            o.fall_penalty,
            o.solver_iterations,
            if self.experts.is_empty() { "-" } else { &self.experts }
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::objects::ObjectKind;

    #[test]
    fn bonus_grows_with_the_objects_loaded() {
        let w = ScoopTossWeights::PAPER;
        let a = reward_terms(&w, 0.02, 0.6, 0, 0.0);
        let b = reward_terms(&w, 0.02, 0.6, 3, -0.5);
        assert_eq!(a.load_objs, 0.0);
        assert_eq!(b.load_objs, 300.0);
        assert!((b.total() - (a.toss + 300.0 - 0.5)).abs() < 1e-4);
        assert_eq!(a.toss, toss_term(&w, 0.02, 0.6));
    }

    #[test]
    fn paper_scene() {
        let s = Meta::new(MetaOptions::default()).scene();
        assert_eq!(s.objects, vec![ObjectKind::Cube; 5]);
        assert_eq!(s.placement, Placement::AroundBase { radius: 5.0, min: 0.5 });
        assert_eq!(s.episode.retain, crate::physics::config::collect_scene(10).episode.retain);
        assert!(s.episode.terminate_on_fall);
    }
}
