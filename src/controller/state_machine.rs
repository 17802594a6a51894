//! The controller's state machine, all of it in this file.
//!
//! ```text
//!            fresh valid state (auto start) or a request
//!  Passive ─────────────────────────────────────────────▶ StandUp ──(2 s)──▶ Run(mode)
//!     ▲                                                      ▲                  │  ▲
//!     │ sit-down done                 fault cleared 5 ticks   │                  │  │ request auto /
//!  SitDown ◀── request sit ── Run     (auto start) or request │                  │  │ teleop / forced
//!                                                            │                  ▼  │
//!  any mode ── fault (stale > 3 ticks, NaN/Inf or out-of-range state,          Run(other)
//!               non-finite network output, e-stop) ──▶ Damping ─┘
//!  any mode ── request passive ──▶ Passive
//! ```
//!
//! Run modes: `Auto` (the meta-policy picks the expert), `Teleop` (the
//! paper's joystick mode), `Forced(expert)` (evaluation), `Hold` (stand at
//! the default pose). Damping is left only through StandUp, so the robot
//! never jumps from a limp pose straight into a policy.

use crate::policy::Expert;

/// Ticks the stand-up and sit-down interpolations take (2 s at 50 Hz).
pub const TRANSITION_TICKS: u32 = 100;

/// Consecutive good ticks before a cleared fault may stand the robot up again.
pub const FAULT_CLEAR_TICKS: u32 = 5;

/// What runs once the robot stands.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RunMode {
    /// Stand at the default pose.
    Hold,
    /// The meta-policy picks the expert every tick.
    Auto,
    /// Joystick: the stick direction makes the approach target; the scoop
    /// button collects the nearest object within reach
    /// ([`crate::controller::ASSIST_RADIUS`]), or runs scoop_toss in place.
    Teleop,
    /// One expert only.
    Forced(Expert),
}

/// The controller's mode.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Mode {
    /// Motors damped, waiting for a state and a reason to stand.
    Passive,
    /// Interpolating from the pose measured at entry to the default pose.
    StandUp {
        /// Ticks spent so far.
        tick: u32,
    },
    /// Standing and running a policy (or holding).
    Run(RunMode),
    /// Interpolating to the sitting pose, then Passive.
    SitDown {
        /// Ticks spent so far.
        tick: u32,
    },
    /// Entered on a fault: motors damped until the fault clears.
    Damping {
        /// Consecutive ticks without a fault.
        clear_ticks: u32,
    },
}

impl Mode {
    /// One mode of each kind (the data-carrying ones at their start), in
    /// code order: for documentation and tests that list every code.
    pub const KINDS: [Mode; 9] = [
        Mode::Passive,
        Mode::StandUp { tick: 0 },
        Mode::Run(RunMode::Hold),
        Mode::Run(RunMode::Auto),
        Mode::Run(RunMode::Teleop),
        Mode::Run(RunMode::Forced(Expert::Approach)),
        Mode::Run(RunMode::Forced(Expert::ScoopToss)),
        Mode::SitDown { tick: 0 },
        Mode::Damping { clear_ticks: 0 },
    ];

    /// Stable code used in messages and recordings.
    pub fn code(self) -> u8 {
        match self {
            Mode::Passive => 0,
            Mode::StandUp { .. } => 1,
            Mode::Run(RunMode::Hold) => 2,
            Mode::Run(RunMode::Auto) => 3,
            Mode::Run(RunMode::Teleop) => 4,
            Mode::Run(RunMode::Forced(Expert::Approach)) => 5,
            Mode::Run(RunMode::Forced(Expert::ScoopToss)) => 6,
            Mode::SitDown { .. } => 7,
            Mode::Damping { .. } => 8,
        }
    }

    /// Name for logs.
    pub fn name(self) -> &'static str {
        match self {
            Mode::Passive => "passive",
            Mode::StandUp { .. } => "stand-up",
            Mode::Run(RunMode::Hold) => "hold",
            Mode::Run(RunMode::Auto) => "auto",
            Mode::Run(RunMode::Teleop) => "teleop",
            Mode::Run(RunMode::Forced(Expert::Approach)) => "forced-approach",
            Mode::Run(RunMode::Forced(Expert::ScoopToss)) => "forced-scoop_toss",
            Mode::SitDown { .. } => "sit-down",
            Mode::Damping { .. } => "damping",
        }
    }
}

/// A mode request (from the teleop message or the command line).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ModeRequest {
    /// Damp the motors now.
    Passive,
    /// Stand (or stay standing) and run `RunMode`.
    Run(RunMode),
    /// Sit down, then Passive.
    Sit,
}

impl ModeRequest {
    /// Decodes [`crate::messages::TeleopMsg::mode_request`]: 0 none,
    /// 1 passive, 2 hold, 3 auto, 4 teleop, 5 forced approach, 6 forced
    /// scoop_toss, 7 sit. Unknown codes are ignored.
    pub fn from_code(code: u32) -> Option<Self> {
        Some(match code {
            1 => ModeRequest::Passive,
            2 => ModeRequest::Run(RunMode::Hold),
            3 => ModeRequest::Run(RunMode::Auto),
            4 => ModeRequest::Run(RunMode::Teleop),
            5 => ModeRequest::Run(RunMode::Forced(Expert::Approach)),
            6 => ModeRequest::Run(RunMode::Forced(Expert::ScoopToss)),
            7 => ModeRequest::Sit,
            _ => return None,
        })
    }

    /// The mode the request leads to, by its name ([`Mode::name`]: the
    /// names the README's request table uses).
    pub fn name(self) -> &'static str {
        match self {
            ModeRequest::Passive => Mode::Passive.name(),
            ModeRequest::Sit => Mode::SitDown { tick: 0 }.name(),
            ModeRequest::Run(r) => Mode::Run(r).name(),
        }
    }
}

/// What the state machine reacts to each tick.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Events {
    /// The faults detected this tick.
    pub fault: super::Faults,
    /// A new request, if any.
    pub request: Option<ModeRequest>,
}

/// Mode plus the run mode to enter after standing up.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StateMachine {
    /// Current mode.
    pub mode: Mode,
    /// The run mode the robot goes to once standing.
    pub desired: RunMode,
    /// Stand up by itself when a good state arrives (simulator pairing,
    /// re-pairing after a crash); otherwise only on request.
    pub auto_start: bool,
}

/// What happened in a step, for the command generator.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Entered {
    /// Nothing new.
    Nothing,
    /// Just entered StandUp: capture the measured pose.
    StandUp,
    /// Just entered SitDown: capture the current targets.
    SitDown,
}

impl StateMachine {
    /// Starts in Passive.
    pub fn new(desired: RunMode, auto_start: bool) -> Self {
        Self { mode: Mode::Passive, desired, auto_start }
    }

    /// Advances one tick. Faults win over requests; Damping is left only
    /// through StandUp.
    pub fn step(&mut self, ev: Events) -> Entered {
        if !ev.fault.is_empty() {
            if !matches!(self.mode, Mode::Passive) {
                self.mode = Mode::Damping { clear_ticks: 0 };
            }
            return Entered::Nothing;
        }
        if let Some(r) = ev.request {
            match r {
                ModeRequest::Passive => {
                    self.mode = Mode::Passive;
                    return Entered::Nothing;
                }
                ModeRequest::Run(m) => {
                    self.desired = m;
                    match self.mode {
                        Mode::Run(_) => {
                            self.mode = Mode::Run(m);
                            return Entered::Nothing;
                        }
                        Mode::Passive | Mode::SitDown { .. } => {
                            self.mode = Mode::StandUp { tick: 0 };
                            return Entered::StandUp;
                        }
                        // A request does not cut a fault's cool-down short.
                        Mode::Damping { clear_ticks } if clear_ticks >= FAULT_CLEAR_TICKS => {
                            self.mode = Mode::StandUp { tick: 0 };
                            return Entered::StandUp;
                        }
                        Mode::Damping { .. } | Mode::StandUp { .. } => {}
                    }
                }
                ModeRequest::Sit => {
                    if matches!(self.mode, Mode::Run(_) | Mode::StandUp { .. }) {
                        self.mode = Mode::SitDown { tick: 0 };
                        return Entered::SitDown;
                    }
                }
            }
        }
        match self.mode {
            Mode::Passive if self.auto_start => {
                self.mode = Mode::StandUp { tick: 0 };
                Entered::StandUp
            }
            Mode::Passive => Entered::Nothing,
            Mode::StandUp { tick } if tick + 1 >= TRANSITION_TICKS => {
                self.mode = Mode::Run(self.desired);
                Entered::Nothing
            }
            Mode::StandUp { tick } => {
                self.mode = Mode::StandUp { tick: tick + 1 };
                Entered::Nothing
            }
            Mode::SitDown { tick } if tick + 1 >= TRANSITION_TICKS => {
                self.mode = Mode::Passive;
                self.auto_start = false; // sat down on purpose: stay down
                Entered::Nothing
            }
            Mode::SitDown { tick } => {
                self.mode = Mode::SitDown { tick: tick + 1 };
                Entered::Nothing
            }
            Mode::Damping { clear_ticks } => {
                let clear_ticks = clear_ticks.saturating_add(1);
                if clear_ticks >= FAULT_CLEAR_TICKS && self.auto_start {
                    self.mode = Mode::StandUp { tick: 0 };
                    Entered::StandUp
                } else {
                    self.mode = Mode::Damping { clear_ticks };
                    Entered::Nothing
                }
            }
            Mode::Run(_) => Entered::Nothing,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const NONE: Events = Events { fault: crate::controller::Faults::empty(), request: None };
    const FAULT: Events = Events { fault: crate::controller::Faults::STALE, request: None };

    fn run_until_standing(sm: &mut StateMachine) {
        for _ in 0..TRANSITION_TICKS {
            sm.step(NONE);
        }
    }

    #[test]
    fn auto_start_stands_up_then_runs() {
        let mut sm = StateMachine::new(RunMode::Auto, true);
        assert_eq!(sm.step(NONE), Entered::StandUp);
        assert!(matches!(sm.mode, Mode::StandUp { tick: 0 }));
        run_until_standing(&mut sm);
        assert_eq!(sm.mode, Mode::Run(RunMode::Auto));
    }

    #[test]
    fn without_auto_start_it_waits_for_a_request() {
        let mut sm = StateMachine::new(RunMode::Auto, false);
        for _ in 0..500 {
            sm.step(NONE);
        }
        assert_eq!(sm.mode, Mode::Passive);
        let e = sm.step(Events {
            fault: crate::controller::Faults::empty(),
            request: Some(ModeRequest::Run(RunMode::Teleop)),
        });
        assert_eq!(e, Entered::StandUp);
        run_until_standing(&mut sm);
        assert_eq!(sm.mode, Mode::Run(RunMode::Teleop));
    }

    #[test]
    fn fault_damps_at_once_and_resumes_only_through_stand_up() {
        let mut sm = StateMachine::new(RunMode::Auto, true);
        sm.step(NONE);
        run_until_standing(&mut sm);
        sm.step(FAULT);
        assert_eq!(sm.mode, Mode::Damping { clear_ticks: 0 });
        // A run request during the cool-down is remembered but does not skip
        // it (the request's tick is the first good tick).
        sm.step(Events {
            fault: crate::controller::Faults::empty(),
            request: Some(ModeRequest::Run(RunMode::Forced(Expert::ScoopToss))),
        });
        assert_eq!(sm.mode, Mode::Damping { clear_ticks: 1 });
        for _ in 0..FAULT_CLEAR_TICKS - 2 {
            assert_eq!(sm.step(NONE), Entered::Nothing);
        }
        assert_eq!(sm.step(NONE), Entered::StandUp);
        run_until_standing(&mut sm);
        assert_eq!(sm.mode, Mode::Run(RunMode::Forced(Expert::ScoopToss)));
    }

    #[test]
    fn repeated_faults_keep_it_damped() {
        let mut sm = StateMachine::new(RunMode::Auto, true);
        sm.step(NONE);
        for i in 0..50 {
            sm.step(if i % 3 == 0 { FAULT } else { NONE });
            assert!(matches!(sm.mode, Mode::Damping { .. }), "tick {i}: {:?}", sm.mode);
        }
    }

    #[test]
    fn run_modes_switch_directly_and_sit_ends_passive() {
        let mut sm = StateMachine::new(RunMode::Hold, true);
        sm.step(NONE);
        run_until_standing(&mut sm);
        assert_eq!(sm.mode, Mode::Run(RunMode::Hold));
        sm.step(Events { fault: crate::controller::Faults::empty(), request: Some(ModeRequest::Run(RunMode::Auto)) });
        assert_eq!(sm.mode, Mode::Run(RunMode::Auto));
        assert_eq!(
            sm.step(Events { fault: crate::controller::Faults::empty(), request: Some(ModeRequest::Sit) }),
            Entered::SitDown
        );
        for _ in 0..TRANSITION_TICKS {
            sm.step(NONE);
        }
        assert_eq!(sm.mode, Mode::Passive);
        for _ in 0..10 {
            sm.step(NONE);
        }
        assert_eq!(sm.mode, Mode::Passive, "after sitting on purpose it stays down");
    }

    #[test]
    fn passive_request_wins_everywhere() {
        let mut sm = StateMachine::new(RunMode::Auto, true);
        sm.step(NONE);
        sm.step(Events { fault: crate::controller::Faults::empty(), request: Some(ModeRequest::Passive) });
        assert_eq!(sm.mode, Mode::Passive);
    }

    #[test]
    fn codes_are_distinct_and_requests_decode() {
        let modes = Mode::KINDS;
        let codes: std::collections::HashSet<u8> = modes.iter().map(|m| m.code()).collect();
        assert_eq!(codes.len(), modes.len());
        assert!(modes.iter().enumerate().all(|(i, m)| m.code() as usize == i), "in code order");
        // A mode's data does not change its code.
        assert_eq!(Mode::StandUp { tick: 3 }.code(), Mode::StandUp { tick: 0 }.code());
        assert_eq!(Mode::Damping { clear_ticks: 2 }.code(), Mode::Damping { clear_ticks: 0 }.code());
        assert_eq!(ModeRequest::from_code(3), Some(ModeRequest::Run(RunMode::Auto)));
        assert_eq!(ModeRequest::from_code(0), None);
        assert_eq!(ModeRequest::from_code(99), None);
    }
}
