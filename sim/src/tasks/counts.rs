//! Counts of ended episodes, by outcome and by where they started: what a
//! task's curriculum decides on and what the training log prints.

use crate::physics::world::StartKind;

/// Ended episodes of one start kind.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StartTally {
    /// Episodes that ended.
    pub episodes: u64,
    /// Of them, episodes in which the target entered the tray.
    pub loads: u64,
    /// Of them, episodes in which the robot fell.
    pub falls: u64,
}

impl StartTally {
    /// Load rate, if any episode ended.
    pub fn load_rate(&self) -> Option<f32> {
        (self.episodes > 0).then(|| self.loads as f32 / self.episodes as f32)
    }

    /// Fall rate, if any episode ended.
    pub fn fall_rate(&self) -> Option<f32> {
        (self.episodes > 0).then(|| self.falls as f32 / self.episodes as f32)
    }

    /// Adds one ended episode.
    pub fn add(&mut self, loaded: bool, fell: bool) {
        self.episodes += 1;
        self.loads += loaded as u64;
        self.falls += fell as u64;
    }

    /// The sum of two tallies.
    pub fn plus(self, o: StartTally) -> StartTally {
        StartTally { episodes: self.episodes + o.episodes, loads: self.loads + o.loads, falls: self.falls + o.falls }
    }
}

/// Ended episodes by where they started ([`StartKind`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ByStart {
    /// The cube on the ground (the placement).
    pub ground: StartTally,
    /// The cube in the scoop.
    pub in_scoop: StartTally,
    /// State k of the demonstration.
    pub demo: [StartTally; crate::tasks::scripted::DEMO_STATES],
    /// An STI state (e.g. where approach arrived).
    pub sti: StartTally,
}

impl ByStart {
    /// The tally of `kind`.
    pub fn get_mut(&mut self, kind: StartKind) -> &mut StartTally {
        match kind {
            StartKind::Ground => &mut self.ground,
            StartKind::InScoop => &mut self.in_scoop,
            StartKind::Demo(k) => &mut self.demo[(k as usize).min(crate::tasks::scripted::DEMO_STATES - 1)],
            StartKind::Sti => &mut self.sti,
        }
    }

    /// Demonstration states `first..end` (clamped to the states there are),
    /// pooled.
    pub fn demo_range(&self, first: usize, end: usize) -> StartTally {
        let end = end.min(self.demo.len());
        self.demo[first.min(end)..end].iter().fold(StartTally::default(), |a, t| a.plus(*t))
    }

    /// Every demonstration state, pooled.
    pub fn demo_all(&self) -> StartTally {
        self.demo_range(0, self.demo.len())
    }
}

/// Counts of the episodes that ended since the last [`crate::training::rl::TaskEnv::take_stats`].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EpisodeCounts {
    /// Episodes that ended.
    pub episodes: u64,
    /// Of them, successes.
    pub successes: u64,
    /// Of them, episodes in which the robot fell.
    pub falls: u64,
    /// Of them, time-outs.
    pub time_outs: u64,
    /// Sum of the successful episodes' durations, s.
    pub success_time_s: f64,
    /// Objects loaded (and retained) over the ended episodes.
    pub loaded_objects: u64,
    /// Policy steps taken (all worlds), and of them steps on which the
    /// meta-policy chose scoop_toss (with experts).
    pub steps: u64,
    /// See [`EpisodeCounts::steps`].
    pub scoop_toss_steps: u64,
    /// Of them, episodes in which the target was scooped (contact force on
    /// the scoop floor).
    pub scoops: u64,
    /// Of them, episodes in which the target entered the tray.
    pub loads: u64,
    /// The same episodes by start kind.
    pub by_start: ByStart,
}

impl EpisodeCounts {
    /// Success rate, if any episode ended.
    pub fn success_rate(&self) -> Option<f32> {
        (self.episodes > 0).then(|| self.successes as f32 / self.episodes as f32)
    }

    /// Fall rate, if any episode ended.
    pub fn fall_rate(&self) -> Option<f32> {
        (self.episodes > 0).then(|| self.falls as f32 / self.episodes as f32)
    }

    /// Fraction of episodes with a scoop.
    pub fn scoop_rate(&self) -> Option<f32> {
        (self.episodes > 0).then(|| self.scoops as f32 / self.episodes as f32)
    }

    /// Fraction of episodes with a load.
    pub fn load_rate(&self) -> Option<f32> {
        (self.episodes > 0).then(|| self.loads as f32 / self.episodes as f32)
    }

    /// Fraction of steps the meta-policy gave to scoop_toss.
    pub fn scoop_toss_share(&self) -> Option<f32> {
        (self.steps > 0).then(|| self.scoop_toss_steps as f32 / self.steps as f32)
    }

    /// Mean objects loaded per ended episode.
    pub fn loaded_per_episode(&self) -> Option<f32> {
        (self.episodes > 0).then(|| self.loaded_objects as f32 / self.episodes as f32)
    }

    /// Mean time to success, s.
    pub fn mean_success_time(&self) -> Option<f32> {
        (self.successes > 0).then(|| (self.success_time_s / self.successes as f64) as f32)
    }
}
