//! The scoop-and-toss task (paper, section 3.2 "Scoop-and-Toss Policy",
//! appendices B and C): scoop one cube placed in front of the scoop and toss
//! it into the tray on the back. THE reward of `pi_scoop_toss` is
//! [`reward_terms`]; everything else in this file is its scene, its
//! curricula, its terminations and its options.
//!
//! ```text
//! r = r_toss + b_load + r_reg
//! r_toss = w1 * h_obj * exp(-w2 * d_obj)
//! r_reg  = w6 |joint acc|^2 + w7 |a_{t-1} - a_t|^2 + w8 |tau|^2
//! ```
//!
//! - `h_obj`: height of the object's centre above the ground, m;
//! - `d_obj`: distance of the object's centre from the centre of the tray
//!   floor, m;
//! - `b_load`: paid on every step the object's centre is inside the tray's
//!   interior volume (the paper: "a bonus if the object is successfully
//!   loaded"; the reward is per step, so a held load keeps earning it, which
//!   is what the 5 s retention asks for);
//! - r_reg as in the approach task, with this task's weights.
//!
//! Weights: b_load 100, w1 30, w2 4, w6 -1e-3, w7 -1e-4, w8 -3e-5
//! ([`ScoopTossWeights::PAPER`]).
//!
//! Episode (appendix B.2): success when the object has been loaded and
//! retained for 5 s; ends when it is not loaded within the curriculum's time
//! limit (1 s, +0.5 s per level), when the robot falls, or at 20 s.
//!
//! Curriculum (appendix B.1): the object starts 5 cm in front of the scoop
//! tip; the sampling radius around that point grows by 5 cm (and the load
//! time limit by 0.5 s) whenever the load success rate of the pooled
//! episodes (at least `min_episodes`) exceeds 80 %, up to 1.5 m.

use ::scoop_toss::robot::{CONTROL_DT, NUM_JOINTS};

use super::{Outcome, StepContext, Task};
use crate::physics::config::{EpisodeConfig, Placement, SceneConfig};
use crate::physics::objects::ObjectKind;
use crate::physics::world::DoneReason;

/// The reward weights of `pi_scoop_toss`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScoopTossWeights {
    /// Load bonus, per step loaded.
    pub b_load: f32,
    /// Toss weight.
    pub w1: f32,
    /// Toss sharpness in the distance to the tray, 1/m.
    pub w2: f32,
    /// Joint acceleration penalty weight.
    pub w6: f32,
    /// Action rate penalty weight.
    pub w7: f32,
    /// Torque penalty weight.
    pub w8: f32,
}

impl ScoopTossWeights {
    /// The paper's values (appendix C).
    pub const PAPER: Self = Self { b_load: 100.0, w1: 30.0, w2: 4.0, w6: -1e-3, w7: -1e-4, w8: -3e-5 };
}

impl Default for ScoopTossWeights {
    fn default() -> Self {
        Self::PAPER
    }
}

/// What the reward is computed from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RewardInputs {
    /// Object centre height above the ground, m.
    pub object_height: f32,
    /// Object centre to tray floor centre, m.
    pub object_tray_distance: f32,
    /// The object's centre is inside the tray now.
    pub loaded: bool,
    /// Joint velocities after the step, rad/s.
    pub dq: [f32; NUM_JOINTS],
    /// Joint velocities before the step, rad/s.
    pub prev_dq: [f32; NUM_JOINTS],
    /// Action of this step.
    pub action: [f32; NUM_JOINTS],
    /// Action of the previous step.
    pub prev_action: [f32; NUM_JOINTS],
    /// Joint torques, N*m.
    pub torques: [f32; NUM_JOINTS],
}

/// The reward's terms, each already weighted.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RewardTerms {
    /// `w1 * h_obj * exp(-w2 * d_obj)`.
    pub toss: f32,
    /// `b_load` when loaded, else 0.
    pub load: f32,
    /// `w6 * |joint acc|^2`.
    pub joint_acc: f32,
    /// `w7 * |a_{t-1} - a_t|^2`.
    pub action_rate: f32,
    /// `w8 * |tau|^2`.
    pub torque: f32,
}

impl RewardTerms {
    /// r_reg.
    pub fn regularization(&self) -> f32 {
        self.joint_acc + self.action_rate + self.torque
    }

    /// The paper's reward: all terms summed.
    pub fn total(&self) -> f32 {
        self.toss + self.load + self.regularization()
    }
}

/// r_toss alone (the meta-policy's reward reuses it).
pub fn toss_term(w: &ScoopTossWeights, object_height: f32, object_tray_distance: f32) -> f32 {
    w.w1 * object_height * (-w.w2 * object_tray_distance).exp()
}

/// The scoop-and-toss reward's terms (the paper's formula, nothing added).
pub fn reward_terms(w: &ScoopTossWeights, x: &RewardInputs) -> RewardTerms {
    let [joint_acc, action_rate, torque] =
        super::regularization([w.w6, w.w7, w.w8], &x.dq, &x.prev_dq, &x.action, &x.prev_action, &x.torques);
    RewardTerms {
        toss: toss_term(w, x.object_height, x.object_tray_distance),
        load: if x.loaded { w.b_load } else { 0.0 },
        joint_acc,
        action_rate,
        torque,
    }
}

/// The paper's reward ablations (Table 3): one factor of the reward removed.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum, serde::Serialize, serde::Deserialize)]
pub enum Ablation {
    /// The full reward.
    #[default]
    None,
    /// "No Height Reward": `r_toss = w1 exp(-w2 d_obj)`.
    NoHeight,
    /// "No ExpDist Reward": `r_toss = w1 h_obj`.
    NoExpDist,
    /// "No Load Bonus": `b_load = 0`.
    NoLoadBonus,
}

impl Ablation {
    /// Applies the ablation to the paper's terms.
    pub fn apply(self, t: RewardTerms, w: &ScoopTossWeights, x: &RewardInputs) -> RewardTerms {
        match self {
            Ablation::None => t,
            Ablation::NoHeight => RewardTerms { toss: w.w1 * (-w.w2 * x.object_tray_distance).exp(), ..t },
            Ablation::NoExpDist => RewardTerms { toss: w.w1 * x.object_height, ..t },
            Ablation::NoLoadBonus => RewardTerms { load: 0.0, ..t },
        }
    }
}

/// The paper's curriculum (appendix B.1 and B.2): placement radius and load
/// time limit grow together, one level at a time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Curriculum {
    /// Radius increment per level, m (paper: 0.05).
    pub radius_step: f32,
    /// Largest radius, m (paper: 1.5).
    pub radius_max: f32,
    /// Load time limit at level 0, s (paper: 1).
    pub time_limit_start: f32,
    /// Load time limit increment per level, s (paper: 0.5).
    pub time_limit_step: f32,
    /// Success rate above which the level grows (paper: 0.8).
    pub threshold: f32,
    /// Episodes pooled before each decision (paper: 10).
    pub min_episodes: u64,
}

impl Curriculum {
    /// The paper's values.
    pub const PAPER: Self = Self {
        radius_step: 0.05,
        radius_max: 1.5,
        time_limit_start: 1.0,
        time_limit_step: 0.5,
        threshold: 0.8,
        min_episodes: 10,
    };

    /// The highest level (radius at its maximum).
    pub fn max_level(&self) -> u32 {
        (self.radius_max / self.radius_step).round() as u32
    }
}

/// Backplay over the demonstration's states (a reverse curriculum, Salimans
/// & Chen 2018; not in the paper): ground-scoop starts first draw only the
/// last states of the demonstration, and the first state drawn moves back
/// by `step` whenever episodes from the newest `step` states load at more
/// than `threshold` (pooled over at least `min_episodes`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Backplay {
    /// Load rate of the newest states above which the window grows.
    pub threshold: f32,
    /// Episodes from the newest states pooled per decision.
    pub min_episodes: u64,
    /// States added per decision (and the size of the first window).
    pub step: usize,
}

/// The task's options. `Default` is the paper's task exactly.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScoopTossOptions {
    /// Reward weights.
    pub weights: ScoopTossWeights,
    /// Curriculum.
    pub curriculum: Curriculum,
    /// Time the object must stay loaded, s (paper: 5).
    pub retain: f32,
    /// Hard timeout, s (paper: 20).
    pub timeout: f32,
    /// End the episode when the robot falls (paper: yes).
    pub terminate_on_fall: bool,
    /// Added to the reward of the step the robot falls in (paper: 0).
    pub fall_penalty: f32,
    /// Factor on r_reg (paper: 1).
    pub reg_scale: f32,
    /// Multiply the whole reward by the policy period 0.02 s (legged_gym's
    /// convention; paper: not said).
    pub dt_scale: bool,
    /// Fraction of episodes that start with the cube resting in the scoop
    /// (paper: 0). The toss half of the task then has a reward signal from
    /// the first iteration instead of only after a scoop was found.
    pub in_scoop_fraction: f32,
    /// Fraction of episodes that start mid-way through the scripted ground
    /// scoop (paper: 0; [`SceneConfig::ground_scoop_fraction`]).
    pub ground_scoop_fraction: f32,
    /// Solver iterations (default the sim's).
    pub solver_iterations: usize,
    /// Reward ablation (Table 3; default none).
    pub ablation: Ablation,
    /// Backplay over the demonstration (default off: every state drawn).
    pub backplay: Option<Backplay>,
    /// Ground starts from the settled robot, the cube placed relative to
    /// the settled scoop tip at a random yaw ([`SceneConfig::settled_start`];
    /// paper: not said; default off).
    pub settled_start: bool,
    /// An episode cut by the load time limit is a failure, not bootstrapped
    /// (paper: not said; default off, a time-out). Bootstrapped, holding the
    /// cube in the scoop until the limit is worth as much as tossing it.
    pub load_limit_terminal: bool,
}

impl Default for ScoopTossOptions {
    fn default() -> Self {
        Self {
            weights: ScoopTossWeights::PAPER,
            curriculum: Curriculum::PAPER,
            retain: 5.0,
            timeout: 20.0,
            terminate_on_fall: true,
            fall_penalty: 0.0,
            reg_scale: 1.0,
            dt_scale: false,
            in_scoop_fraction: 0.0,
            ground_scoop_fraction: 0.0,
            solver_iterations: crate::physics::model::SOLVER_ITERATIONS,
            ablation: Ablation::None,
            backplay: None,
            load_limit_terminal: false,
            settled_start: false,
        }
    }
}

/// The scoop-and-toss task.
#[derive(Clone, Debug, PartialEq)]
pub struct ScoopToss {
    /// Options.
    pub options: ScoopTossOptions,
    /// Curriculum level (radius = level * step).
    pub level: u32,
    /// Episodes and successes pooled toward the next curriculum decision.
    pub pooled: (u64, u64),
    /// First demonstration state ground-scoop starts draw (backplay).
    pub demo_first: usize,
    /// Episodes and loads from the newest backplay states, pooled.
    pub backplay_pooled: (u64, u64),
}

impl ScoopToss {
    /// The task with `options`, at curriculum level 0 (with backplay, only
    /// the last `step` demonstration states drawn).
    pub fn new(options: ScoopTossOptions) -> Self {
        let n = crate::tasks::scripted::DEMO_STATES;
        let demo_first = options.backplay.map_or(0, |b| n.saturating_sub(b.step.max(1)));
        Self { options, level: 0, pooled: (0, 0), demo_first, backplay_pooled: (0, 0) }
    }

    /// Current placement radius, m.
    pub fn radius(&self) -> f32 {
        let c = &self.options.curriculum;
        (self.level as f32 * c.radius_step).min(c.radius_max)
    }

    /// Current load time limit, s.
    pub fn load_time_limit(&self) -> f32 {
        let c = &self.options.curriculum;
        (c.time_limit_start + self.level as f32 * c.time_limit_step).min(self.options.timeout)
    }

    /// The scene with objects within `radius` of the point 5 cm in front of
    /// the scoop tip and the given load time limit (evaluation: no limit
    /// but the timeout, no in-scoop starts).
    pub fn scene_with(&self, radius: f32, load_time_limit: f32, in_scoop_fraction: f32) -> SceneConfig {
        SceneConfig {
            objects: vec![ObjectKind::Cube],
            placement: Placement::ScoopFront { radius },
            episode: EpisodeConfig {
                load_time_limit,
                retain: self.options.retain,
                timeout: self.options.timeout,
                terminate_on_fall: self.options.terminate_on_fall,
                down_limit: f32::INFINITY,
            },
            solver_iterations: self.options.solver_iterations,
            in_scoop_fraction,
            ground_scoop_fraction: self.options.ground_scoop_fraction,
            demo_first_state: self.demo_first,
            settled_start: self.options.settled_start,
            ..SceneConfig::default()
        }
    }

    /// Reward inputs of a step.
    pub fn inputs(ctx: &StepContext<'_>) -> RewardInputs {
        RewardInputs {
            object_height: ctx.info.object_height,
            object_tray_distance: ctx.info.object_tray_distance,
            loaded: ctx.info.loaded,
            dq: ctx.info.state.dq,
            prev_dq: *ctx.prev_dq,
            action: *ctx.action,
            prev_action: *ctx.prev_action,
            torques: ctx.info.torques,
        }
    }

    /// The full shaped reward of a step: the paper's terms with the options
    /// applied.
    pub fn shaped_reward(&self, terms: &RewardTerms, fell: bool) -> f32 {
        let o = &self.options;
        let mut r = terms.toss + terms.load + o.reg_scale * terms.regularization();
        if fell {
            r += o.fall_penalty;
        }
        if o.dt_scale {
            r *= CONTROL_DT;
        }
        r
    }
}

impl Task for ScoopToss {
    fn name(&self) -> &'static str {
        "scoop_toss"
    }

    fn scene(&self) -> SceneConfig {
        self.scene_with(self.radius(), self.load_time_limit(), self.options.in_scoop_fraction)
    }

    fn start_states(&self) -> crate::physics::world::StartStates {
        let o = &self.options;
        if o.settled_start || o.ground_scoop_fraction > 0.0 {
            crate::tasks::scripted::demonstration_starts()
        } else {
            crate::physics::world::StartStates::default()
        }
    }

    fn evaluate(&self, ctx: &StepContext<'_>) -> Outcome {
        let (w, x) = (&self.options.weights, Self::inputs(ctx));
        let terms = self.options.ablation.apply(reward_terms(w, &x), w, &x);
        let success = ctx.info.done == Some(DoneReason::Loaded);
        Outcome { reward: self.shaped_reward(&terms, ctx.info.fallen), success }
    }

    /// Load success drives the curriculum (the paper, section 4.2: the
    /// "curriculum progression, structured around load outcomes"), not the
    /// 5 s retention that ends an episode as a success.
    /// Only the episodes that start as the paper's do (the cube on the
    /// ground where the curriculum placed it) count: in-scoop and
    /// demonstration starts would pass the gate for a policy that never
    /// scoops from the ground.
    fn curriculum_successes(&self, counts: &crate::tasks::counts::EpisodeCounts) -> u64 {
        counts.by_start.ground.loads
    }

    fn curriculum_episodes(&self, counts: &crate::tasks::counts::EpisodeCounts) -> u64 {
        counts.by_start.ground.episodes
    }

    fn load_limit_terminal(&self) -> bool {
        self.options.load_limit_terminal
    }

    fn update_starts(&mut self, counts: &crate::tasks::counts::EpisodeCounts) -> bool {
        let Some(b) = self.options.backplay else { return false };
        if self.demo_first == 0 || self.options.ground_scoop_fraction <= 0.0 {
            return false;
        }
        let step = b.step.max(1);
        let newest = counts.by_start.demo_range(self.demo_first, self.demo_first + step);
        let Some(rate) = super::pooled_rate(&mut self.backplay_pooled, newest.episodes, newest.loads, b.min_episodes)
        else {
            return false;
        };
        if rate > b.threshold {
            self.demo_first = self.demo_first.saturating_sub(step);
            true
        } else {
            false
        }
    }

    fn update_curriculum(&mut self, episodes: u64, successes: u64) -> bool {
        let c = self.options.curriculum;
        let Some(rate) = super::pooled_rate(&mut self.pooled, episodes, successes, c.min_episodes) else {
            return false;
        };
        if rate > c.threshold && self.level < c.max_level() {
            self.level += 1;
            true
        } else {
            false
        }
    }

    fn curriculum_level(&self) -> f32 {
        self.radius()
    }

    fn progress_fields(&self) -> super::ProgressFields {
        super::ProgressFields {
            level: self.level,
            radius: self.radius(),
            load_time_limit: self.load_time_limit(),
            demo_first_state: (self.options.ground_scoop_fraction > 0.0).then_some(self.demo_first),
        }
    }

    fn curriculum_state(&self) -> Vec<f32> {
        vec![
            self.level as f32,
            self.pooled.0 as f32,
            self.pooled.1 as f32,
            self.demo_first as f32,
            self.backplay_pooled.0 as f32,
            self.backplay_pooled.1 as f32,
        ]
    }

    /// Accepts the six values of [`Task::curriculum_state`], or the first
    /// three alone (checkpoints written before backplay existed).
    fn set_curriculum_state(&mut self, state: &[f32]) -> crate::Result<()> {
        let ok = |v: &[f32]| v.iter().all(|x| x.is_finite() && *x >= 0.0);
        if !(state.len() == 3 || state.len() == 6) || !ok(state) {
            return Err(crate::Error::State(format!(
                "scoop_toss curriculum state {state:?}: expected level, episodes, successes[, first demonstration state, episodes, loads]"
            )));
        }
        self.level = (state[0] as u32).min(self.options.curriculum.max_level());
        self.pooled = (state[1] as u64, state[2] as u64);
        if state.len() == 6 {
            self.demo_first = (state[3] as usize).min(crate::tasks::scripted::DEMO_STATES - 1);
            self.backplay_pooled = (state[4] as u64, state[5] as u64);
        }
        Ok(())
    }

    fn describe(&self) -> String {
        let o = &self.options;
        let c = &o.curriculum;
        format!(
            "scoop_toss: weights {:?}, curriculum radius +{} m to {} m and load time limit {} s +{} s per level at ground-start load rate > {} over >= {} episodes, retain {} s, timeout {} s, terminate_on_fall {}, fall_penalty {}, reg_scale {}, dt_scale {}, in_scoop_fraction {}, ground_scoop_fraction {}, solver_iterations {}, ablation {:?}, backplay {:?} (first demonstration state {}), load limit terminal {}, settled start {}",
            o.weights,
            c.radius_step,
            c.radius_max,
            c.time_limit_start,
            c.time_limit_step,
            c.threshold,
            c.min_episodes,
            o.retain,
            o.timeout,
            o.terminate_on_fall,
            o.fall_penalty,
            o.reg_scale,
            o.dt_scale,
            o.in_scoop_fraction,
            o.ground_scoop_fraction,
            o.solver_iterations,
            o.ablation,
            o.backplay,
            self.demo_first,
            o.load_limit_terminal,
            o.settled_start
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const W: ScoopTossWeights = ScoopTossWeights::PAPER;

    fn still() -> RewardInputs {
        RewardInputs {
            object_height: 0.02,
            object_tray_distance: 0.6,
            loaded: false,
            dq: [0.0; NUM_JOINTS],
            prev_dq: [0.0; NUM_JOINTS],
            action: [0.0; NUM_JOINTS],
            prev_action: [0.0; NUM_JOINTS],
            torques: [0.0; NUM_JOINTS],
        }
    }

    fn close(a: f32, b: f32) -> bool {
        (a - b).abs() < 1e-5 * (1.0 + b.abs())
    }

    #[test]
    fn toss_term_grows_with_height_and_falls_with_distance() {
        let t = reward_terms(&W, &still());
        assert!(close(t.toss, 30.0 * 0.02 * (-2.4f32).exp()), "{}", t.toss);
        assert_eq!(t.load, 0.0);
        assert_eq!(t.regularization(), 0.0);
        let high = reward_terms(&W, &RewardInputs { object_height: 0.4, ..still() });
        assert!(high.toss > 10.0 * t.toss);
        let near = reward_terms(&W, &RewardInputs { object_tray_distance: 0.1, ..still() });
        assert!(close(near.toss / t.toss, (4.0f32 * 0.5).exp()));
        // Lifted high but far from the tray is worth less than lower and
        // above it: the multiplicative form.
        let far_high = reward_terms(&W, &RewardInputs { object_height: 1.0, object_tray_distance: 1.0, ..still() });
        let tray = reward_terms(&W, &RewardInputs { object_height: 0.35, object_tray_distance: 0.03, ..still() });
        assert!(tray.toss > far_high.toss);
    }

    #[test]
    fn load_bonus_is_paid_while_loaded() {
        let t = reward_terms(&W, &RewardInputs { loaded: true, ..still() });
        assert_eq!(t.load, 100.0);
        assert!(close(t.total(), 100.0 + t.toss));
    }

    #[test]
    fn regularization_uses_this_tasks_weights() {
        let mut x = still();
        x.dq[4] = 1.0;
        x.action[0] = 0.5;
        x.prev_action[0] = -0.5;
        x.torques[2] = 10.0;
        let t = reward_terms(&W, &x);
        assert!(close(t.joint_acc, -1e-3 * 2500.0));
        assert!(close(t.action_rate, -1e-4));
        assert!(close(t.torque, -3e-5 * 100.0));
    }

    #[test]
    fn ablations_remove_one_factor() {
        let x = RewardInputs { object_height: 0.3, object_tray_distance: 0.2, loaded: true, ..still() };
        let t = reward_terms(&W, &x);
        let nh = Ablation::NoHeight.apply(t, &W, &x);
        assert!(close(nh.toss, 30.0 * (-0.8f32).exp()) && nh.load == 100.0);
        let nd = Ablation::NoExpDist.apply(t, &W, &x);
        assert!(close(nd.toss, 9.0) && nd.load == 100.0);
        let nl = Ablation::NoLoadBonus.apply(t, &W, &x);
        assert!(nl.toss == t.toss && nl.load == 0.0);
        assert_eq!(Ablation::None.apply(t, &W, &x), t);
    }

    #[test]
    fn options_shape_the_reward() {
        let t = RewardTerms { toss: 1.0, load: 100.0, joint_acc: -2.0, action_rate: 0.0, torque: 0.0 };
        let paper = ScoopToss::new(ScoopTossOptions::default());
        assert!(close(paper.shaped_reward(&t, true), t.total()));
        let o = ScoopTossOptions { reg_scale: 0.5, fall_penalty: -10.0, dt_scale: true, ..Default::default() };
        let s = ScoopToss::new(o);
        assert!(close(s.shaped_reward(&t, false), 100.0 * 0.02));
        assert!(close(s.shaped_reward(&t, true), 90.0 * 0.02));
    }

    #[test]
    fn curriculum_grows_radius_and_time_limit_together() {
        let mut s = ScoopToss::new(ScoopTossOptions::default());
        assert_eq!((s.radius(), s.load_time_limit()), (0.0, 1.0));
        assert!(!s.update_curriculum(10, 8), "80% is not more than 80%");
        assert!(!s.update_curriculum(5, 5), "too few episodes pooled");
        assert!(s.update_curriculum(5, 5));
        assert!(close(s.radius(), 0.05) && close(s.load_time_limit(), 1.5));
        let scene = s.scene();
        assert!(matches!(scene.placement, Placement::ScoopFront { radius } if close(radius, 0.05)));
        assert!(close(scene.episode.load_time_limit, 1.5));
        assert_eq!(scene.episode.retain, 5.0);
        assert!(scene.episode.terminate_on_fall);
        let mut b = ScoopToss::new(ScoopTossOptions::default());
        b.set_curriculum_state(&s.curriculum_state()).unwrap();
        assert_eq!(b, s);
        for _ in 0..100 {
            s.update_curriculum(10, 10);
        }
        assert_eq!(s.level, 30);
        assert!(close(s.radius(), 1.5));
        assert_eq!(s.load_time_limit(), 16.0);
        assert!(b.set_curriculum_state(&[f32::NAN, 0.0, 0.0]).is_err());
    }

    fn counts_with(f: impl FnOnce(&mut crate::tasks::counts::ByStart)) -> crate::tasks::counts::EpisodeCounts {
        let mut c = crate::tasks::counts::EpisodeCounts::default();
        f(&mut c.by_start);
        c
    }

    #[test]
    fn curriculum_gate_counts_only_ground_starts() {
        let s = ScoopToss::new(ScoopTossOptions::default());
        let c = counts_with(|b| {
            b.in_scoop = crate::tasks::counts::StartTally { episodes: 100, loads: 100, falls: 0 };
            b.demo[3] = crate::tasks::counts::StartTally { episodes: 50, loads: 50, falls: 0 };
            b.ground = crate::tasks::counts::StartTally { episodes: 20, loads: 1, falls: 2 };
        });
        assert_eq!((s.curriculum_episodes(&c), s.curriculum_successes(&c)), (20, 1));
    }

    #[test]
    fn backplay_moves_back_when_the_newest_states_load() {
        let n = crate::tasks::scripted::DEMO_STATES;
        let o = ScoopTossOptions {
            ground_scoop_fraction: 0.8,
            backplay: Some(Backplay { threshold: 0.5, min_episodes: 100, step: 2 }),
            ..Default::default()
        };
        let mut s = ScoopToss::new(o);
        assert_eq!(s.demo_first, n - 2);
        assert_eq!(s.scene().demo_first_state, n - 2);
        let tally = |e, l| crate::tasks::counts::StartTally { episodes: e, loads: l, falls: 0 };
        // Loads from older states do not count, too few episodes pool.
        let c = counts_with(|b| {
            b.demo[n - 1] = tally(60, 50);
            b.demo[3] = tally(500, 500);
        });
        assert!(!s.update_starts(&c));
        assert_eq!(s.backplay_pooled, (60, 50));
        // Pooled 120 episodes at 83%: the window grows by two states.
        assert!(s.update_starts(&counts_with(|b| b.demo[n - 2] = tally(60, 50))));
        assert_eq!((s.demo_first, s.scene().demo_first_state), (n - 4, n - 4));
        // At or under the threshold it stays.
        assert!(!s.update_starts(&counts_with(|b| b.demo[n - 4] = tally(100, 50))));
        assert_eq!(s.demo_first, n - 4);
        // Saved and restored with the curriculum; a three-value state of an
        // older checkpoint still loads.
        let mut r = ScoopToss::new(o);
        r.set_curriculum_state(&s.curriculum_state()).unwrap();
        assert_eq!(r, s);
        r.set_curriculum_state(&[2.0, 0.0, 0.0]).unwrap();
        assert_eq!((r.level, r.demo_first), (2, n - 4));
        assert!(r.set_curriculum_state(&[0.0, 0.0, 0.0, -1.0, 0.0, 0.0]).is_err());
        // Without demonstration starts backplay does nothing.
        let mut off = ScoopToss::new(ScoopTossOptions { ground_scoop_fraction: 0.0, ..o });
        assert!(!off.update_starts(&counts_with(|b| b.demo[n - 1] = tally(500, 500))));
    }
}
