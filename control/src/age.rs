//! The agent's estimate of its samples' age and its commands' hold, from
//! the tick numbers of the samples it reads (docs/design.md §18, (S12)): no
//! clock, no wire field.
//!
//! The agent answers the newest sample it finds. If the sample of tick k'
//! was already waiting when the agent had sent the command of tick k, that
//! command reached the world during tick k' or later: it applies from tick
//! k' on, age k' − k. If the agent had to wait for k', the command was in
//! time for tick k' − 1: age k' − k − 1. Successive commands then replace
//! each other every k' − k ticks: the hold. Lockstep is age 0, hold 1 by
//! construction (the world waits for every command).

use crate::Vec3;
use crate::hold::MAX_TICKS;

/// Samples over which the largest age and hold are kept: one late sample
/// (jitter) keeps the estimate up for this many commands.
pub const WINDOW: usize = 4;

/// The age and hold the agent assumes for the command it is computing.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Timing {
    /// Ticks from the sample to the tick its command starts to apply.
    pub age_ticks: u32,
    /// Ticks the command stays in force (≥ 1).
    pub hold_ticks: u32,
}

impl Timing {
    /// Sensing and actuation in the same tick, one tick held.
    pub const ON_TIME: Self = Self { age_ticks: 0, hold_ticks: 1 };
}

/// The estimator of one agent.
#[derive(Debug, Clone)]
pub struct AgeEstimator {
    /// Real time: measure; lockstep: always [`Timing::ON_TIME`].
    realtime: bool,
    last_tick: Option<u64>,
    /// The last [`WINDOW`] measurements, newest last.
    seen: Vec<Timing>,
    /// The agent's last command, in force until its next one applies.
    u_in_force: Vec3,
}

impl AgeEstimator {
    /// An estimator for a real-time (`true`) or lockstep run.
    #[must_use]
    pub fn new(realtime: bool) -> Self {
        Self { realtime, last_tick: None, seen: Vec::with_capacity(WINDOW), u_in_force: Vec3::zeros() }
    }

    /// The sample of `tick` is read; `waited`: the agent blocked for it
    /// after its last command. Returns the timing to assume for this
    /// sample's command: the largest age and hold of the window.
    pub fn on_sample(&mut self, tick: u64, waited: bool) -> Timing {
        let last = self.last_tick.replace(tick);
        if !self.realtime {
            return Timing::ON_TIME;
        }
        if let Some(last) = last.filter(|&l| l < tick) {
            let gap = u32::try_from(tick - last).unwrap_or(u32::MAX).min(MAX_TICKS);
            let age = gap - u32::from(waited);
            if self.seen.len() == WINDOW {
                self.seen.remove(0);
            }
            self.seen.push(Timing { age_ticks: age, hold_ticks: gap });
        }
        self.seen.iter().fold(Timing::ON_TIME, |a, t| Timing {
            age_ticks: a.age_ticks.max(t.age_ticks),
            hold_ticks: a.hold_ticks.max(t.hold_ticks),
        })
    }

    /// Whether it measures (a real-time run).
    #[must_use]
    pub fn is_realtime(&self) -> bool {
        self.realtime
    }

    /// The agent sent `u` (a computed control) as its command.
    pub fn on_reply(&mut self, u: Vec3) {
        self.u_in_force = u;
    }

    /// The control in force while the current sample ages [m/s²].
    #[must_use]
    pub fn u_in_force(&self) -> Vec3 {
        self.u_in_force
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lockstep_is_always_on_time() {
        let mut e = AgeEstimator::new(false);
        for (k, waited) in [(0, true), (1, false), (50, false), (51, true)] {
            assert_eq!(e.on_sample(k, waited), Timing::ON_TIME);
        }
    }

    #[test]
    fn an_agent_that_waits_each_tick_is_on_time() {
        let mut e = AgeEstimator::new(true);
        for k in 0..10 {
            assert_eq!(e.on_sample(k, true), Timing::ON_TIME);
        }
    }

    #[test]
    fn a_slow_agent_measures_its_gap() {
        // A 100-tick delay: every sample it reads was waiting, 100 ticks on.
        let mut e = AgeEstimator::new(true);
        assert_eq!(e.on_sample(0, true), Timing::ON_TIME, "no history yet");
        assert_eq!(e.on_sample(100, false), Timing { age_ticks: 100, hold_ticks: 100 });
        assert_eq!(e.on_sample(201, false), Timing { age_ticks: 101, hold_ticks: 101 });
        // Had it waited for 301, its command of 201 was in time for 300.
        assert_eq!(e.on_sample(301, true), Timing { age_ticks: 101, hold_ticks: 101 }, "the window keeps the max");
    }

    #[test]
    fn the_window_forgets_after_its_length() {
        let mut e = AgeEstimator::new(true);
        e.on_sample(0, true);
        e.on_sample(40, false);
        let mut k = 40;
        for _ in 0..WINDOW {
            k += 1;
            e.on_sample(k, true);
        }
        assert_eq!(e.on_sample(k + 1, true), Timing::ON_TIME);
    }

    #[test]
    fn a_replayed_or_huge_gap_is_bounded() {
        let mut e = AgeEstimator::new(true);
        e.on_sample(10, true);
        assert_eq!(e.on_sample(10, false), Timing::ON_TIME, "no gap, no measurement");
        let t = e.on_sample(u64::MAX, false);
        assert_eq!((t.age_ticks, t.hold_ticks), (MAX_TICKS, MAX_TICKS));
    }
}
