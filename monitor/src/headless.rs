//! The headless display (`monitor --headless`, and whenever stderr is not a
//! terminal): one status line a second on stderr, and a final report.
//!
//! Figures marked "now" are this tick's; "min" figures are minima over the
//! ticks this monitor has seen, counted from the first one ("since tick N":
//! a monitor attached mid-run saw nothing before). Deadline misses are the
//! world's own counts since the run began.

use std::time::{Duration, Instant};

use crate::attach::{Display, End, Snapshot};
use safeswarm_verify::Summary;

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

/// What a monitor says while no world runs its run.
#[must_use]
pub fn waiting_line(run: &str, wait: Duration) -> String {
    format!(
        "monitor: waiting for run {run:?} (up to {} s; start it with `world run SCENARIO --run-name {run}`; Ctrl-C to stop)",
        wait.as_secs_f64()
    )
}

/// The first tick the figures count from.
fn since(sum: &Summary) -> String {
    sum.first_tick.map_or_else(|| "-".into(), |t| t.to_string())
}

/// One status line.
#[must_use]
pub fn status_line(s: &Snapshot<'_>) -> String {
    let sum = s.summary;
    format!(
        "monitor: tick {} t={:.3} s | {:.0} ticks/s rt {:.0} µs | now: d {} ln H {} margin {} | min since tick {}: d {} obst {} margin {} (undefined at {} ticks) | {} safety / {} certificate violations | near Assumption 1: {} now, {} agents | world: {} misses, {} faults",
        s.tick,
        s.t,
        s.rate_hz,
        s.round_trip_us,
        fmt(Some(s.record.min_agent_distance.min(s.record.min_obstacle_distance)).filter(|d| d.is_finite())),
        fmt(s.record.ln_h),
        fmt(s.record.margin),
        since(sum),
        fmt(sum.min_agent_distance),
        fmt(sum.min_obstacle_distance),
        fmt(sum.min_certificate_margin),
        sum.certificate_undefined_ticks,
        sum.safety_violations,
        sum.certificate_violations,
        s.record.agents.iter().filter(|a| a.near_assumption1).count(),
        sum.beyond.near_assumption1.agents.len(),
        sum.deadline_misses,
        sum.faults.len(),
    )
}

/// The final report's near-Assumption-1 line (docs/design.md §15, (S6)):
/// every flagged agent with its first tick, or that none was.
#[must_use]
pub fn near_report(summary: &Summary) -> String {
    let near = &summary.beyond.near_assumption1;
    if near.agents.is_empty() {
        return "monitor: near Assumption 1: no agent flagged".into();
    }
    let agents: Vec<String> = near.agents.iter().map(|a| format!("{} from tick {}", a.agent, a.first_tick)).collect();
    format!("monitor: near Assumption 1: {} agent-ticks flagged, agents {}", near.ticks, agents.join(", "))
}

/// The final report: how the attachment ended, the ticks the figures cover,
/// the minima (and where the margin was undefined), the verdict.
#[must_use]
pub fn final_report(end: End, summary: &Summary) -> String {
    let how = match end {
        End::RunEnded => "the run ended",
        End::WorldGone => "the world is gone (it died without ending the run)",
        End::Interrupted => "interrupted",
    };
    let span = match (summary.first_tick, summary.last_tick) {
        (Some(a), Some(b)) => format!("ticks {a}–{b}"),
        _ => "no ticks".into(),
    };
    format!(
        "monitor: {how}; figures over {span} ({} seen): min d agents {} obstacles {}, min c {}, min margin {} \
         (over the ticks where H > 0; undefined at {} ticks); {} safety / {} certificate violations → {}\n\
         monitor: deadline misses are the world's whole-run counts; stale and rejected commands are counted by the world only\n{}",
        summary.ticks,
        fmt(summary.min_agent_distance),
        fmt(summary.min_obstacle_distance),
        fmt(summary.min_c),
        fmt(summary.min_certificate_margin),
        summary.certificate_undefined_ticks,
        summary.safety_violations,
        summary.certificate_violations,
        summary.verdict,
        near_report(summary),
    )
}

impl Display for Headless {
    fn waiting(&mut self, run: &str, wait: Duration) {
        eprintln!("{}", waiting_line(run, wait));
    }

    fn tick(&mut self, s: &Snapshot<'_>) {
        let now = Instant::now();
        let last = *self.last.get_or_insert(now);
        if now.duration_since(last) >= INTERVAL {
            eprintln!("{}", status_line(s));
            self.last = Some(now);
        }
    }

    fn finish(&mut self, end: End, summary: &Summary) {
        eprintln!("{}", final_report(end, summary));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_final_report_says_which_ticks_and_where_the_margin_is_undefined() {
        let mut s = Summary::empty("swap-r1.8");
        (s.first_tick, s.last_tick, s.ticks) = (Some(120), Some(15_000), 14_881);
        (s.min_certificate_margin, s.certificate_undefined_ticks, s.certificate_violations) = (Some(25.8), 45, 45);
        s.verdict = "violated".into();
        let r = final_report(End::RunEnded, &s);
        assert!(r.contains("the run ended; figures over ticks 120–15000 (14881 seen)"), "{r}");
        assert!(r.contains("min margin 25.8000 (over the ticks where H > 0; undefined at 45 ticks)"), "{r}");
        assert!(r.contains("45 certificate violations → violated"), "{r}");
        assert!(r.contains("deadline misses are the world's whole-run counts"), "{r}");
        assert!(final_report(End::WorldGone, &Summary::empty("x")).contains("the world is gone"));
        assert!(r.ends_with("monitor: near Assumption 1: no agent flagged"), "{r}");
        s.beyond.near_assumption1.flag(6, 10311);
        s.beyond.near_assumption1.flag(6, 10312);
        s.beyond.near_assumption1.flag(1, 10320);
        let r = final_report(End::RunEnded, &s);
        assert!(
            r.ends_with("near Assumption 1: 3 agent-ticks flagged, agents 6 from tick 10311, 1 from tick 10320"),
            "{r}"
        );
    }

    #[test]
    fn the_waiting_line_names_the_run_and_how_to_stop() {
        let l = waiting_line("demo", Duration::from_secs(60));
        assert!(l.starts_with("monitor: waiting for run \"demo\" (up to 60 s;"), "{l}");
        let short = waiting_line("demo", Duration::from_millis(300));
        assert!(short.contains("(up to 0.3 s;"), "--wait-s 0.3 is not shown as 0 s: {short}");
        assert!(l.contains("`world run SCENARIO --run-name demo`") && l.ends_with("Ctrl-C to stop)"), "{l}");
    }
}
