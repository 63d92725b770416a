//! The run summary, written as JSON by `world run --summary`,
//! `monitor --summary` and `world stress --json`.

use serde::Serialize;

use crate::event::EventKind;

/// One recorded violation or fault.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Event {
    /// Tick.
    pub tick: u64,
    /// Time [s].
    pub t: f64,
    /// What (serialized as its name, e.g. "collision", "agent_dead").
    pub kind: EventKind,
    /// The agents (and obstacle indices in V_o) involved.
    pub agents: Vec<usize>,
    /// The quantity and its value, e.g. "d = 0.29 (r = 0.3)".
    pub detail: String,
}

/// Latency percentiles [µs].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub struct Percentiles {
    /// Median.
    pub p50: f64,
    /// 90th percentile.
    pub p90: f64,
    /// 99th percentile.
    pub p99: f64,
    /// 99.9th percentile.
    pub p999: f64,
    /// Maximum.
    pub max: f64,
}

impl Summary {
    /// Safety or the certificate was violated, or a control ran away (exit 3).
    #[must_use]
    pub fn violated(&self) -> bool {
        self.safety_violations > 0 || self.certificate_violations > 0 || self.runaway.is_some()
    }

    /// A fault that degrades the run was recorded ([`EventKind::degrades`]).
    #[must_use]
    pub fn degraded(&self) -> bool {
        self.faults.iter().any(|f| f.kind.degrades())
    }

    /// The verdict of what is recorded so far: "violated" ([`Self::violated`],
    /// exit 3), else "degraded" ([`Self::degraded`], exit 4), else "safe".
    #[must_use]
    pub fn judge(&self) -> &'static str {
        if self.violated() {
            "violated"
        } else if self.degraded() {
            "degraded"
        } else {
            "safe"
        }
    }
}

/// `p50 … p90 … p99 … p99.9 … max …`, each in a field of 8 [µs].
impl std::fmt::Display for Percentiles {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "p50 {:8.1} p90 {:8.1} p99 {:8.1} p99.9 {:8.1} max {:8.1}",
            self.p50, self.p90, self.p99, self.p999, self.max
        )
    }
}

impl Percentiles {
    /// Percentiles of `samples` (sorted in place); zeros when empty.
    #[must_use]
    pub fn of(samples: &mut [f64]) -> Self {
        if samples.is_empty() {
            return Self::default();
        }
        samples.sort_by(f64::total_cmp);
        let at = |q: f64| samples[((samples.len() - 1) as f64 * q).round() as usize];
        Self { p50: at(0.5), p90: at(0.9), p99: at(0.99), p999: at(0.999), max: samples[samples.len() - 1] }
    }
}

/// The summary of a run or of what a monitor saw. Minima are over the ticks
/// observed; `null` where nothing was observed or the value is undefined.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    /// Scenario name.
    pub scenario: String,
    /// Ticks observed.
    pub ticks: u64,
    /// First and last tick observed.
    pub first_tick: Option<u64>,
    /// Last tick observed.
    pub last_tick: Option<u64>,
    /// Simulated time covered [s].
    pub sim_time: f64,
    /// Wall-clock time [s].
    pub wall_time: f64,
    /// min d_ij over agent pairs [m].
    pub min_agent_distance: Option<f64>,
    /// min d_ij over agent–obstacle pairs [m].
    pub min_obstacle_distance: Option<f64>,
    /// min over E(0) of d_ij [m] (preserved links).
    pub min_link_distance: Option<f64>,
    /// max over E(0) of d_ij [m] (must stay < R).
    pub max_link_distance: Option<f64>,
    /// min c_i.
    pub min_c: Option<f64>,
    /// min ln H over the ticks where H > 0 (see `certificate_undefined_ticks`).
    #[serde(rename = "min_ln_H")]
    pub min_ln_h: Option<f64>,
    /// min of d(ln H)/dt + κN over the ticks where it is defined (H > 0).
    pub min_certificate_margin: Option<f64>,
    /// Ticks where H ≤ 0 (outside the safe set): ln H and the margin are
    /// undefined there, left out of both minima and counted here (each is
    /// also a certificate violation).
    pub certificate_undefined_ticks: u64,
    /// min of ln H(t+dt) − ln H(t) + κ N dt.
    pub min_discrete_margin: Option<f64>,
    /// Ticks × items with c_i ≤ 0, d_ij ≤ r, or d_ij ≥ R on E(0).
    pub safety_violations: u64,
    /// Ticks with margin ≤ 0 or ln H undefined.
    pub certificate_violations: u64,
    /// Ticks with the discrete form violated.
    pub discrete_certificate_violations: u64,
    /// Agent-ticks where (16) was required and failed.
    pub assumption1_violations: u64,
    /// Agent-ticks where (16) was required.
    pub assumption1_checks: u64,
    /// Figures beyond the paper (docs/design.md §15), flattened.
    #[serde(flatten)]
    pub beyond: crate::beyond::BeyondPaper,
    /// max ‖u_i‖.
    pub max_control_norm: Option<f64>,
    /// Commands replaced by the last one (real-time mode), total.
    pub deadline_misses: u64,
    /// Deadline misses per agent.
    pub deadline_misses_per_agent: Vec<u64>,
    /// max_i ‖p_i − p_i*‖ at the last tick (swap).
    pub max_goal_error: Option<f64>,
    /// A runaway stopped the run early.
    pub runaway: Option<Event>,
    /// The first violations (at most 200), in order.
    pub violations: Vec<Event>,
    /// Faults of processes (dead, hung or lying agents).
    pub faults: Vec<Event>,
    /// Messages rejected: another run's or scenario's hash, a tick from the
    /// future, NaN fields or an unknown status (never integrated).
    pub rejected_messages: u64,
    /// Commands that arrived after their tick (real-time mode; discarded).
    pub stale_commands: u64,
    /// Truth samples a monitor lost because it fell behind (tick gaps).
    pub lost_samples: u64,
    /// Round trip per tick [µs] (multi-process runs).
    pub round_trip_us: Option<Percentiles>,
    /// "safe", "violated" or "degraded".
    pub verdict: String,
}

impl Summary {
    /// The summary of nothing observed yet.
    #[must_use]
    pub fn empty(scenario: &str) -> Self {
        Self {
            scenario: scenario.to_owned(),
            ticks: 0,
            first_tick: None,
            last_tick: None,
            sim_time: 0.0,
            wall_time: 0.0,
            min_agent_distance: None,
            min_obstacle_distance: None,
            min_link_distance: None,
            max_link_distance: None,
            min_c: None,
            min_ln_h: None,
            min_certificate_margin: None,
            certificate_undefined_ticks: 0,
            min_discrete_margin: None,
            safety_violations: 0,
            certificate_violations: 0,
            discrete_certificate_violations: 0,
            assumption1_violations: 0,
            assumption1_checks: 0,
            beyond: crate::beyond::BeyondPaper::default(),
            max_control_norm: None,
            deadline_misses: 0,
            deadline_misses_per_agent: Vec::new(),
            max_goal_error: None,
            runaway: None,
            violations: Vec::new(),
            faults: Vec::new(),
            rejected_messages: 0,
            stale_commands: 0,
            lost_samples: 0,
            round_trip_us: None,
            verdict: "safe".into(),
        }
    }
}
