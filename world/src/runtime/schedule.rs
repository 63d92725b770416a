//! The real-time schedule of a run: tick k starts at t0 + k T (T = 1/rate)
//! on CLOCK_MONOTONIC. A tick that starts a whole period or more late
//! re-phases the schedule: the periods it overran are skipped and counted,
//! not made up by running ticks back to back (which would make every agent
//! miss every deadline until the loop caught up, and at a loaded N it never
//! does).

use safeswarm_interfaces::clock::{now_ns, sleep_until_ns};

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
        Self { t0: now_ns() + 1_000_000, period: period_ns, shift: 0, skipped: 0 }
    }

    /// Sleeps until tick k's start and returns (its scheduled start, how
    /// late it began) [ns]; the lateness is below one period.
    pub fn wait(&mut self, k: u64) -> (u64, u64) {
        let mut start = self.t0 + k * self.period + self.shift;
        sleep_until_ns(start);
        let now = now_ns();
        if self.period > 0 && now >= start + self.period {
            let behind = (now - start) / self.period;
            self.shift += behind * self.period;
            self.skipped += behind;
            start += behind * self.period;
        }
        (start, now.saturating_sub(start))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_late_tick_skips_the_overrun_periods() {
        let mut s = Schedule::new(1_000_000);
        let (a, late) = s.wait(0);
        assert!(late < 1_000_000);
        // Overrun by ~3.5 periods before tick 1.
        sleep_until_ns(a + 4_500_000);
        let (b, late) = s.wait(1);
        assert!(late < 1_000_000, "re-phased: {late} ns late");
        assert!(s.skipped >= 3, "skipped {}", s.skipped);
        assert_eq!((b - a) % 1_000_000, 0, "still on the period grid");
        let (c, _) = s.wait(2);
        assert_eq!(c - b, 1_000_000, "the next tick is one period later");
    }
}
