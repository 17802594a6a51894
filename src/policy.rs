//! The hierarchical policy of the paper: every tick the meta-policy's two
//! logits pick an expert (argmax: 0 = approach, 1 = scoop_toss) and that
//! expert maps the same observation to 12 joint actions.
//!
//! The selection can be forced to one expert (the joystick mode, the
//! "scoop_toss only" ablation, expert evaluation); then the meta network is
//! not run. Nothing here allocates after construction.

use std::path::Path;

use crate::mlp::bf16::MlpBf16;
use crate::mlp::cpu::Isa;
use crate::mlp::f32_kernel::MlpF32;
use crate::mlp::int8::MlpInt8;
use crate::mlp::{MlpKernel, Scratch};
use crate::model::{Model, ModelError, Role, Weights};
use crate::observation::{OBS_DIM, Observation, ObservationScales};
use crate::robot::NUM_JOINTS;

pub use crate::expert::Expert;

/// Who chooses the expert this tick.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Selection {
    /// The meta-policy (argmax of its logits).
    Meta,
    /// A fixed expert; the meta network is skipped.
    Forced(Expert),
    /// The hand-over selector ([`crate::handover`]; an option beside the
    /// paper's meta-policy); the meta network is skipped.
    Handover,
}

/// What one tick of the hierarchy produced.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PolicyOutput {
    /// The expert that ran.
    pub expert: Expert,
    /// Its action (not yet mapped to joint targets, see
    /// [`crate::robot::action_to_targets`]).
    pub action: [f32; NUM_JOINTS],
    /// The meta-policy's logits, when it ran.
    pub meta_logits: Option<[f32; 2]>,
}

impl PolicyOutput {
    /// Whether every number the networks produced is finite (a fault
    /// otherwise: the caller must not use the action).
    pub fn is_finite(&self) -> bool {
        self.action.iter().all(|a| a.is_finite()) && self.meta_logits.is_none_or(|l| l.iter().all(|v| v.is_finite()))
    }
}

/// Weights packed for inference in the file's precision.
#[derive(Clone, Debug)]
enum Kernel {
    F32(MlpF32),
    Int8(MlpInt8),
    Bf16(MlpBf16),
}

/// Runs `$body` with `$k` bound to whichever kernel `$kernel` holds, through
/// [`MlpKernel`]: the one place the three number formats are told apart.
macro_rules! with_kernel {
    ($kernel:expr, $k:ident => $body:expr) => {
        match $kernel {
            Kernel::F32($k) => $body,
            Kernel::Int8($k) => $body,
            Kernel::Bf16($k) => $body,
        }
    };
}

/// One network with its observation scaling and buffers.
#[derive(Clone, Debug)]
pub struct PolicyNetwork {
    kernel: Kernel,
    scales: ObservationScales,
    input: [f32; OBS_DIM],
    scratch: Scratch,
    role: Role,
}

impl PolicyNetwork {
    /// Packs `model` for the `role` slot on this CPU's best ISA, after
    /// checking it fits the slot and the robot.
    pub fn new(model: &Model, role: Role) -> Result<Self, ModelError> {
        Self::with_isa(model, role, Isa::detect())
    }

    /// As [`PolicyNetwork::new`] on a given ISA.
    pub fn with_isa(model: &Model, role: Role, isa: Isa) -> Result<Self, ModelError> {
        model.check_compatible(role)?;
        let unsupported = |e: crate::mlp::f32_kernel::UnsupportedIsa| ModelError::Incompatible(e.to_string());
        let kernel = match &model.weights {
            Weights::F32(n) => Kernel::F32(MlpF32::with_isa(n, isa).map_err(unsupported)?),
            Weights::Int8(n) => Kernel::Int8(MlpInt8::with_isa(n, isa).map_err(unsupported)?),
        };
        Ok(Self::assemble(model, role, kernel))
    }

    /// The network around a packed `kernel` of `model` (checked already).
    fn assemble(model: &Model, role: Role, kernel: Kernel) -> Self {
        let scratch = with_kernel!(&kernel, k => MlpKernel::scratch(k));
        Self { kernel, scales: model.meta.obs.clone(), input: [0.0; OBS_DIM], scratch, role }
    }

    /// Packs `model` in `precision`: `F32` and `Int8` run the file's own
    /// weights (and refuse a file of the other precision), `Bf16` rounds an
    /// f32 file's weights to bf16 (see [`crate::mlp::bf16`]).
    pub fn with_precision(model: &Model, role: Role, precision: Precision) -> Result<Self, ModelError> {
        match (precision, &model.weights) {
            (Precision::F32, Weights::F32(_)) | (Precision::Int8, Weights::Int8(_)) => Self::new(model, role),
            (Precision::Bf16, Weights::F32(n)) => {
                model.check_compatible(role)?;
                Ok(Self::assemble(model, role, Kernel::Bf16(MlpBf16::new(n))))
            }
            (p, w) => Err(ModelError::Incompatible(format!(
                "{} precision needs {} weights, the model holds {}",
                p.name(),
                p.file_weights(),
                w.precision()
            ))),
        }
    }

    /// The slot this network fills.
    pub fn role(&self) -> Role {
        self.role
    }

    /// `"f32"` or `"int8"`, and the ISA of the kernels.
    pub fn describe(&self) -> (&'static str, Isa) {
        let name = match &self.kernel {
            Kernel::F32(_) => "f32",
            Kernel::Int8(_) => "int8",
            Kernel::Bf16(_) => "bf16",
        };
        (name, with_kernel!(&self.kernel, k => MlpKernel::isa(k)))
    }

    /// Evicts the weights from the CPU caches (benchmarks: the cold case).
    pub fn flush_from_cache(&self) {
        with_kernel!(&self.kernel, k => MlpKernel::flush_from_cache(k))
    }

    /// Bytes of packed weights one forward reads.
    pub fn weight_bytes(&self) -> usize {
        with_kernel!(&self.kernel, k => MlpKernel::weight_bytes(k))
    }

    /// Scales and clips `obs` as the model was trained, then runs the
    /// network into `out` (its output width). Allocates nothing.
    pub fn run(&mut self, obs: &Observation, out: &mut [f32]) {
        self.scales.apply(obs, &mut self.input);
        with_kernel!(&self.kernel, k => MlpKernel::forward(k, &self.input, &mut self.scratch, out))
    }
}

/// Meta-policy plus the two experts.
#[derive(Clone, Debug)]
pub struct HierarchicalPolicy {
    meta: PolicyNetwork,
    approach: PolicyNetwork,
    scoop_toss: PolicyNetwork,
    handover: crate::handover::Handover,
    /// With the hand-over selector: an approach network that walks while
    /// the target is farther than [`crate::handover::WALK_DISTANCE`] from
    /// the ready point ([`HierarchicalPolicy::set_walk`]).
    walk: Option<PolicyNetwork>,
    /// With the hand-over selector: hold the default pose at the start of
    /// approach's turn after a hand-back while the trunk is tilted
    /// ([`HierarchicalPolicy::set_handback_settle`]).
    settle: Option<HandbackSettle>,
    /// Ticks over which the actions ramp up from 0 after a start
    /// ([`HierarchicalPolicy::set_start_ramp`]).
    start_ramp: Option<u32>,
    /// Ticks since the policy started ([`HierarchicalPolicy::restart`]).
    since_reset: u32,
    /// The expert of the last tick, and ticks since it changed.
    last: Expert,
    since_switch: u32,
    /// Whether the last change of expert was scoop_toss handing back.
    handed_back: bool,
}

/// With the hand-over selector, after scoop_toss hands back: approach's
/// first `ticks` ticks hold the default pose (action 0) on every tick the
/// trunk is tilted over `tilt`. Why: the toss leaves the robot rocking,
/// and approach starting to walk from there is where most of the main
/// job's falls begin. Not with the meta-policy: it switches expert tick by
/// tick, and a hold it was not cloned with keeps it switching.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HandbackSettle {
    /// Tilt of the trunk (angle of gravity from the base's -z), rad.
    pub tilt: f32,
    /// Ticks of approach's turn it applies to.
    pub ticks: u32,
}

impl HandbackSettle {
    /// 8 degrees, 25 ticks (0.5 s): measured with
    /// `sim/examples/handover_episodes.rs` (`--no-handback-settle` against
    /// the default), 96 int8 episodes at each of the seeds 900, 2000 and
    /// 3000: falls 125 -> 92, objects loaded 1683 -> 1717; 8 degrees and 50
    /// ticks, or 12 degrees and 25, loaded fewer.
    pub const MEASURED: Self = Self { tilt: 0.139_626_34, ticks: 25 };

    /// Whether it holds the pose `since_switch` ticks into approach's turn
    /// after a hand-back, at the observation's tilt. A non-finite gravity
    /// never holds (the controller's own checks deal with such a state).
    pub fn holds(&self, obs: &Observation, since_switch: u32) -> bool {
        let g = &obs.0[crate::observation::GRAVITY];
        let norm = (g[0] * g[0] + g[1] * g[1] + g[2] * g[2]).sqrt();
        since_switch < self.ticks && norm > 0.0 && (-g[2] / norm).clamp(-1.0, 1.0).acos() > self.tilt
    }
}

/// Precision of a set of model files.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum Precision {
    /// `*.f32.safetensors`.
    F32,
    /// `*.int8.safetensors`.
    Int8,
    /// The `*.f32.safetensors` files with weights rounded to bf16 at load.
    Bf16,
}

impl Precision {
    /// The file name of `role`'s model in this precision
    /// (`approach.f32.safetensors`, ...).
    pub fn file_name(self, role: Role) -> String {
        format!("{}.{}.safetensors", role.name(), self.file_weights())
    }

    /// The file name of the optional walk network in this precision
    /// (`approach_walk.f32.safetensors`, ...;
    /// [`HierarchicalPolicy::set_walk`]).
    pub fn walk_file_name(self) -> String {
        format!("approach_walk.{}.safetensors", self.file_weights())
    }

    /// The walk model of directory `dir` in this precision, `None` when the
    /// directory has no such file.
    pub fn load_walk(self, dir: &Path) -> Result<Option<Model>, ModelError> {
        let path = dir.join(self.walk_file_name());
        if path.exists() { Model::load(&path).map(Some) } else { Ok(None) }
    }

    /// The weights its files hold ([`crate::model::Weights::precision`]):
    /// `"f32"` (f32 and bf16) or `"int8"`.
    pub fn file_weights(self) -> &'static str {
        match self {
            Precision::F32 | Precision::Bf16 => "f32",
            Precision::Int8 => "int8",
        }
    }

    /// `"f32"`, `"int8"` or `"bf16"`.
    pub fn name(self) -> &'static str {
        match self {
            Precision::F32 => "f32",
            Precision::Int8 => "int8",
            Precision::Bf16 => "bf16",
        }
    }
}

impl HierarchicalPolicy {
    /// Builds the hierarchy from three loaded models.
    pub fn new(meta: &Model, approach: &Model, scoop_toss: &Model) -> Result<Self, ModelError> {
        Self::with_isa(meta, approach, scoop_toss, Isa::detect())
    }

    /// As [`HierarchicalPolicy::new`] on a given ISA.
    pub fn with_isa(meta: &Model, approach: &Model, scoop_toss: &Model, isa: Isa) -> Result<Self, ModelError> {
        Ok(Self::from_networks(
            PolicyNetwork::with_isa(meta, Role::Meta, isa)?,
            PolicyNetwork::with_isa(approach, Role::Approach, isa)?,
            PolicyNetwork::with_isa(scoop_toss, Role::ScoopToss, isa)?,
        ))
    }

    /// Builds the hierarchy in one precision (see
    /// [`PolicyNetwork::with_precision`]).
    pub fn with_precision(
        meta: &Model,
        approach: &Model,
        scoop_toss: &Model,
        precision: Precision,
    ) -> Result<Self, ModelError> {
        Ok(Self::from_networks(
            PolicyNetwork::with_precision(meta, Role::Meta, precision)?,
            PolicyNetwork::with_precision(approach, Role::Approach, precision)?,
            PolicyNetwork::with_precision(scoop_toss, Role::ScoopToss, precision)?,
        ))
    }

    /// The hierarchy over three built networks: the default hand-over
    /// rule, no walk network, no hold after a hand-back, approach's turn.
    fn from_networks(meta: PolicyNetwork, approach: PolicyNetwork, scoop_toss: PolicyNetwork) -> Self {
        Self {
            meta,
            approach,
            scoop_toss,
            handover: crate::handover::Handover::new(Default::default()),
            walk: None,
            settle: None,
            start_ramp: None,
            since_reset: 0,
            last: Expert::Approach,
            since_switch: 0,
            handed_back: false,
        }
    }

    /// Replaces the meta-policy network (`meta` in `precision`, see
    /// [`PolicyNetwork::with_precision`]); the experts, the walk network and
    /// the selector stay.
    pub fn set_meta(&mut self, meta: &Model, precision: Precision) -> Result<(), ModelError> {
        self.meta = PolicyNetwork::with_precision(meta, Role::Meta, precision)?;
        Ok(())
    }

    /// Loads `meta`, `approach` and `scoop_toss` files of one precision from
    /// a directory (see [`Precision::file_name`]).
    pub fn load_dir(dir: impl AsRef<Path>, precision: Precision) -> Result<Self, ModelError> {
        let dir = dir.as_ref();
        let load = |role| Model::load(dir.join(precision.file_name(role)));
        let mut p =
            Self::with_precision(&load(Role::Meta)?, &load(Role::Approach)?, &load(Role::ScoopToss)?, precision)?;
        if let Some(m) = precision.load_walk(dir)? {
            p.set_walk_with_hold(Some(PolicyNetwork::with_precision(&m, Role::Approach, precision)?));
        }
        Ok(p)
    }

    /// The walk network beside approach (`None`: approach alone). With the
    /// hand-over selector or the meta-policy (not a forced expert) it runs
    /// in approach's turn while the target lies
    /// farther than [`crate::handover::WALK_DISTANCE`] from the ready point:
    /// an approach fine-tuned from the states approach takes over in (STI)
    /// walks away from a hand-back without the falls and stalls of the
    /// original, but stops in a stance the scoop_toss clone loads from less
    /// often, so the original makes the last 0.3 m.
    pub fn set_walk(&mut self, walk: Option<PolicyNetwork>) {
        self.walk = walk;
    }

    /// The walk network with the hold after a hand-back it was measured
    /// with ([`HandbackSettle::MEASURED`] when `walk` is set, none without):
    /// how the loaders ([`HierarchicalPolicy::load_dir`],
    /// `controller::load`) set up the main job's set.
    pub fn set_walk_with_hold(&mut self, walk: Option<PolicyNetwork>) {
        self.settle = walk.as_ref().map(|_| HandbackSettle::MEASURED);
        self.walk = walk;
    }

    /// The hand-over selector's hold after a hand-back (`None`: approach
    /// runs at once). The loaders ([`HierarchicalPolicy::load_dir`],
    /// `controller::load`) set [`HandbackSettle::MEASURED`] with the walk
    /// network, the hand-over set it was measured on; the paper has no such
    /// hold.
    pub fn set_handback_settle(&mut self, settle: Option<HandbackSettle>) {
        self.settle = settle;
    }

    /// Scale the actions of the first `ticks` ticks after a start (a fresh
    /// policy, [`Self::restart`]) from 1/`ticks` up to 1 (`None`: the
    /// networks' actions as they are). Why: from the controller's stand-up
    /// (the robot still at the default pose) the walk network's first steps
    /// towards a cube can throw it over (`controller::START_RAMP` has the
    /// measurement; off unless set).
    pub fn set_start_ramp(&mut self, ticks: Option<u32>) {
        self.start_ramp = ticks;
    }

    /// Whether a walk network is set.
    pub fn has_walk(&self) -> bool {
        self.walk.is_some()
    }

    /// One tick: choose the expert, run it.
    pub fn step(&mut self, obs: &Observation, selection: Selection) -> PolicyOutput {
        let (expert, meta_logits) = match selection {
            Selection::Forced(e) => (e, None),
            Selection::Handover => (self.handover.choose(obs), None),
            Selection::Meta => {
                let mut logits = [0.0f32; 2];
                self.meta.run(obs, &mut logits);
                (Expert::choose(&logits), Some(logits))
            }
        };
        if expert != self.last {
            self.handed_back = self.last == Expert::ScoopToss;
            (self.last, self.since_switch) = (expert, 0);
        } else {
            self.since_switch = self.since_switch.saturating_add(1);
        }
        let mut action = [0.0f32; NUM_JOINTS];
        let hold = expert == Expert::Approach
            && self.handed_back
            && matches!(selection, Selection::Handover)
            && self.settle.is_some_and(|s| s.holds(obs, self.since_switch));
        match (expert, &mut self.walk) {
            _ if hold => {}
            (Expert::Approach, Some(walk))
                if !matches!(selection, Selection::Forced(_)) && crate::handover::walk_turn(obs) =>
            {
                walk.run(obs, &mut action)
            }
            (Expert::Approach, _) => self.approach.run(obs, &mut action),
            (Expert::ScoopToss, _) => self.scoop_toss.run(obs, &mut action),
        }
        if let Some(n) = self.start_ramp.filter(|&n| self.since_reset < n) {
            let s = (self.since_reset + 1) as f32 / n as f32;
            action.iter_mut().for_each(|a| *a *= s);
        }
        self.since_reset = self.since_reset.saturating_add(1);
        PolicyOutput { expert, action, meta_logits }
    }

    /// The hand-over selector's rule ([`Selection::Handover`]); its state
    /// starts over.
    pub fn set_handover_rule(&mut self, rule: crate::handover::HandoverRule) {
        self.handover = crate::handover::Handover::new(rule);
    }

    /// Puts the hand-over selector back to approach's turn (a new episode,
    /// a fault, a mode change).
    pub fn reset_handover(&mut self) {
        self.handover.reset();
        (self.last, self.since_switch, self.handed_back) = (Expert::Approach, 0, false);
    }

    /// Starts over from standing (the controller's run after its stand-up,
    /// or after a hold): the hand-over state as [`Self::reset_handover`],
    /// and the start ramp ([`Self::set_start_ramp`]) from its first tick.
    pub fn restart(&mut self) {
        self.reset_handover();
        self.since_reset = 0;
    }

    /// Evicts all the networks' weights (the walk network's too) from the
    /// CPU caches (benchmarks).
    pub fn flush_from_cache(&self) {
        self.meta.flush_from_cache();
        self.approach.flush_from_cache();
        self.scoop_toss.flush_from_cache();
        if let Some(w) = &self.walk {
            w.flush_from_cache();
        }
    }

    /// The network in a slot (for inspection and benches).
    pub fn network(&self, role: Role) -> &PolicyNetwork {
        match role {
            Role::Meta => &self.meta,
            Role::Approach => &self.approach,
            Role::ScoopToss => &self.scoop_toss,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tilted(deg: f32) -> Observation {
        let mut o = Observation([0.0; crate::observation::OBS_DIM]);
        let r = deg.to_radians();
        o.0[crate::observation::GRAVITY.start] = r.sin();
        o.0[crate::observation::GRAVITY.start + 2] = -r.cos();
        o
    }

    #[test]
    fn the_handback_settle_holds_only_early_and_only_when_tilted() {
        let s = HandbackSettle::MEASURED;
        assert!(s.holds(&tilted(10.0), 0));
        assert!(s.holds(&tilted(10.0), 24));
        assert!(!s.holds(&tilted(10.0), 25), "past its ticks");
        assert!(!s.holds(&tilted(6.0), 0), "level enough");
        let mut nan = tilted(10.0);
        nan.0[crate::observation::GRAVITY.start + 2] = f32::NAN;
        assert!(!s.holds(&nan, 0), "a NaN gravity never holds");
    }
}
