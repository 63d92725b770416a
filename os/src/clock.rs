//! The host's monotonic clock, shared by every process: stamps in the wire
//! messages are comparable across processes.

/// CLOCK_MONOTONIC now [ns].
#[must_use]
pub fn now_ns() -> u64 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: `ts` is a valid, writable timespec; CLOCK_MONOTONIC always exists on Linux.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &raw mut ts) };
    debug_assert_eq!(rc, 0);
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

/// Sleeps until CLOCK_MONOTONIC reaches `deadline_ns` (an absolute deadline:
/// no drift however late the caller was woken before; docs/runtime.md §14, fact 3).
/// Returns early when a termination signal was recorded
/// ([`crate::signals::requested`]): a long deadline never delays Ctrl-C.
pub fn sleep_until_ns(deadline_ns: u64) {
    let ts = libc::timespec {
        tv_sec: (deadline_ns / 1_000_000_000) as libc::time_t,
        tv_nsec: (deadline_ns % 1_000_000_000) as libc::c_long,
    };
    while crate::signals::requested().is_none() {
        // SAFETY: `ts` is a valid timespec; a null remainder is allowed with TIMER_ABSTIME.
        let rc = unsafe {
            libc::clock_nanosleep(libc::CLOCK_MONOTONIC, libc::TIMER_ABSTIME, &raw const ts, std::ptr::null_mut())
        };
        if rc != libc::EINTR {
            return;
        }
    }
}

/// A duration or a stamp on the shared monotonic clock [ns]: latencies are
/// kept as integer nanoseconds and turned into microseconds only for reports.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Nanos(pub u64);

impl Nanos {
    /// The time from `earlier` to `later` [ns], 0 if `later` is not after it.
    #[must_use]
    pub const fn between(earlier: u64, later: u64) -> Self {
        Self(later.saturating_sub(earlier))
    }

    /// In microseconds [µs] (1 µs = 1000 ns).
    #[must_use]
    pub fn as_micros_f64(self) -> f64 {
        self.0 as f64 / 1_000.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn monotonic_and_sleeps_to_the_deadline() {
        let a = now_ns();
        sleep_until_ns(a + 2_000_000);
        let b = now_ns();
        assert!(b >= a + 2_000_000, "woke {} ns early", a + 2_000_000 - b);
        sleep_until_ns(a); // in the past: returns at once
    }

    #[test]
    fn nanos_are_differences_and_convert_to_micros() {
        assert_eq!(Nanos::between(1_000, 3_500), Nanos(2_500));
        assert_eq!(Nanos::between(3_500, 1_000), Nanos(0), "a stamp before the start is no time");
        assert!((Nanos(2_500).as_micros_f64() - 2.5).abs() < 1e-12);
    }
}
