//! Fixed-memory latency statistics: one histogram over integer nanoseconds,
//! so that memory does not grow with a run's length (a 1 h run at 1 kHz with
//! 64 agents would otherwise hold ~230 M samples). Used by the world's per-stage
//! timing and by the bridge's link figures.

use hdrhistogram::Histogram;
use safeswarm_os::clock::Nanos;
use safeswarm_verify::Percentiles;

/// Significant decimal digits a latency histogram keeps: a reported
/// percentile is within 0.1 % of the sample it stands for.
pub const SIGNIFICANT_DIGITS: u8 = 3;

/// Longest latency a histogram tells apart (1 h); a longer one is counted
/// as 1 h. The histogram holds ~33 k counters (~260 KiB) at this range.
pub const MAX_TRACKED: Nanos = Nanos(3_600_000_000_000);

/// The latencies of one stage: a histogram at [`SIGNIFICANT_DIGITS`] and
/// the exact maximum.
#[derive(Debug, Clone)]
pub struct Latency {
    histogram: Histogram<u64>,
    max: Nanos,
}

impl Default for Latency {
    fn default() -> Self {
        Self::new()
    }
}

impl Latency {
    /// An empty histogram from 1 ns to [`MAX_TRACKED`].
    #[must_use]
    pub fn new() -> Self {
        // Constant bounds (1 ≤ low, high ≥ 2 low, digits ≤ 5) never fail;
        // the unit tests construct one.
        let histogram = Histogram::new_with_bounds(1, MAX_TRACKED.0, SIGNIFICANT_DIGITS)
            .unwrap_or_else(|e| unreachable!("constant histogram bounds: {e}"));
        Self { histogram, max: Nanos(0) }
    }

    /// Counts one sample (at most [`MAX_TRACKED`]).
    pub fn record(&mut self, t: Nanos) {
        let t = t.min(MAX_TRACKED);
        self.histogram.saturating_record(t.0);
        self.max = self.max.max(t);
    }

    /// Samples counted.
    #[must_use]
    pub fn len(&self) -> u64 {
        self.histogram.len()
    }

    /// No sample counted.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The sample at quantile `q` in [0, 1]: the smallest value that at
    /// least a fraction q of the samples do not exceed, to
    /// [`SIGNIFICANT_DIGITS`] and never above the exact maximum.
    #[must_use]
    pub fn quantile(&self, q: f64) -> Nanos {
        Nanos(self.histogram.value_at_quantile(q)).min(self.max)
    }

    /// p50/p90/p99/p99.9 [µs] to [`SIGNIFICANT_DIGITS`], and the exact
    /// maximum; zeros when empty.
    #[must_use]
    pub fn percentiles(&self) -> Percentiles {
        if self.is_empty() {
            return Percentiles::default();
        }
        let at = |q| self.quantile(q).as_micros_f64();
        Percentiles { p50: at(0.5), p90: at(0.9), p99: at(0.99), p999: at(0.999), max: self.max.as_micros_f64() }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const US: u64 = 1_000;

    #[test]
    fn percentiles_keep_three_digits_and_the_exact_max() {
        let mut l = Latency::new();
        assert_eq!(l.percentiles(), Percentiles::default(), "empty: zeros");
        // 1..=1000 µs, one sample each.
        for v in 1..=1000 {
            l.record(Nanos(v * US));
        }
        l.record(Nanos(123_456_789));
        assert_eq!(l.len(), 1001);
        let p = l.percentiles();
        let near = |got: f64, want: f64| (got - want).abs() <= want * 1e-3;
        assert!(near(p.p50, 501.0), "{p:?}");
        assert!(near(p.p90, 901.0), "{p:?}");
        assert!(near(p.p99, 991.0), "{p:?}");
        assert!(near(p.p999, 1000.0), "{p:?}");
        assert!((p.max - 123_456.789).abs() < 1e-9, "the max is exact: {p:?}");
    }

    #[test]
    fn memory_is_fixed_and_huge_samples_saturate() {
        let mut l = Latency::new();
        let before = l.histogram.distinct_values();
        for v in 0..200_000u64 {
            l.record(Nanos(v * 7_919));
        }
        l.record(Nanos(u64::MAX));
        assert_eq!(l.histogram.distinct_values(), before, "no growth with the samples");
        assert_eq!(l.len(), 200_001);
        assert_eq!(l.quantile(1.0), MAX_TRACKED, "a sample beyond the range counts as the range's end");
    }
}
