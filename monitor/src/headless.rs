//! The headless display (`monitor --headless`, and whenever stderr is not a
//! terminal): one status line a second on stderr.

use std::time::{Duration, Instant};

use crate::Summary;
use crate::attach::{Display, End, Snapshot};

/// Interval between status lines.
pub const INTERVAL: Duration = Duration::from_secs(1);

/// Status lines on stderr.
#[derive(Debug)]
pub struct Headless {
    last: Option<Instant>,
}

impl Headless {
    /// A display that prints its first line after a second.
    #[must_use]
    pub fn new() -> Self {
        Self { last: None }
    }
}

impl Default for Headless {
    fn default() -> Self {
        Self::new()
    }
}

fn fmt(v: Option<f64>) -> String {
    v.map_or_else(|| "-".into(), |x| format!("{x:.4}"))
}

/// One status line.
#[must_use]
pub fn status_line(s: &Snapshot<'_>) -> String {
    let sum = s.summary;
    format!(
        "monitor: tick {} t={:.3} s | {:.0} ticks/s rt {:.0} µs | min d {} obst {} | ln H {} margin {} | {} safety / {} certificate violations, {} misses, {} faults",
        s.tick,
        s.t,
        s.rate_hz,
        s.round_trip_us,
        fmt(sum.min_agent_distance),
        fmt(sum.min_obstacle_distance),
        fmt(s.record.ln_h),
        fmt(s.record.margin),
        sum.safety_violations,
        sum.certificate_violations,
        sum.deadline_misses,
        sum.faults.len(),
    )
}

impl Display for Headless {
    fn tick(&mut self, s: &Snapshot<'_>) {
        let now = Instant::now();
        let last = *self.last.get_or_insert(now);
        if now.duration_since(last) >= INTERVAL {
            eprintln!("{}", status_line(s));
            self.last = Some(now);
        }
    }

    fn finish(&mut self, end: End, summary: &Summary) {
        let how = match end {
            End::RunEnded => "the run ended",
            End::WorldGone => "the world is gone (it died without ending the run)",
            End::Interrupted => "interrupted",
        };
        eprintln!(
            "monitor: {how}; saw {} ticks: {} safety / {} certificate violations → {}",
            summary.ticks, summary.safety_violations, summary.certificate_violations, summary.verdict
        );
    }
}
