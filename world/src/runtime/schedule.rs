//! The real-time schedule of a run: tick k starts at t0 + k T (T = 1/rate)
//! on CLOCK_MONOTONIC. A tick that starts a whole period or more late
//! re-phases the schedule: the periods it overran are skipped and counted,
//! not made up by running ticks back to back (which would make every agent
//! miss every deadline until the loop caught up, and at a loaded N it never
//! does).

use safeswarm_os::clock::{now_ns, sleep_until_ns};

/// A fixed-rate schedule with re-phasing.
#[derive(Debug, Clone)]
pub struct Schedule {
    t0: u64,
    period: u64,
    shift: u64,
    /// Whole periods skipped so far.
    pub skipped: u64,
}

impl Schedule {
    /// A schedule of period `period_ns` starting 1 ms from now.
    #[must_use]
    pub fn new(period_ns: u64) -> Self {
        Self::starting_at(now_ns() + 1_000_000, period_ns)
    }

    /// A schedule of period `period_ns` whose tick 0 starts at `t0_ns`.
    #[must_use]
    pub fn starting_at(t0_ns: u64, period_ns: u64) -> Self {
        Self { t0: t0_ns, period: period_ns, shift: 0, skipped: 0 }
    }

    /// When tick k is due [ns].
    #[must_use]
    pub fn due(&self, k: u64) -> u64 {
        self.t0 + k * self.period + self.shift
    }

    /// Sleeps until tick k is due and returns (its scheduled start, how
    /// late it began) [ns]; the lateness is below one period.
    pub fn wait(&mut self, k: u64) -> (u64, u64) {
        sleep_until_ns(self.due(k));
        self.started(k, now_ns())
    }

    /// Tick k began at `now_ns`: re-phases if that is a period or more after
    /// it was due. Returns (its scheduled start, lateness) [ns].
    pub fn started(&mut self, k: u64, now_ns: u64) -> (u64, u64) {
        let mut start = self.due(k);
        if self.period > 0 && now_ns >= start + self.period {
            let behind = (now_ns - start) / self.period;
            self.shift += behind * self.period;
            self.skipped += behind;
            start += behind * self.period;
        }
        (start, now_ns.saturating_sub(start))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;

    #[test]
    fn a_late_tick_skips_the_overrun_periods() {
        let mut s = Schedule::starting_at(10 * MS, MS);
        assert_eq!(s.started(0, 10 * MS + 200), (10 * MS, 200), "on time: no re-phase");
        assert_eq!(s.started(1, 11 * MS + 999_999), (11 * MS, 999_999), "late, but under a period");
        // Tick 2 (due at 12 ms) begins at 15.5 ms: 3 periods are skipped.
        assert_eq!(s.started(2, 15 * MS + MS / 2), (15 * MS, MS / 2));
        assert_eq!(s.skipped, 3);
        assert_eq!(s.due(3), 16 * MS, "the next tick is one period after the re-phased one");
        assert_eq!(s.started(3, 16 * MS + 5), (16 * MS, 5));
        assert_eq!(s.skipped, 3);
    }

    #[test]
    fn waits_for_the_due_time() {
        let mut s = Schedule::new(MS);
        let (start, _) = s.wait(0);
        assert!(now_ns() >= start, "woke no earlier than due");
    }
}
