//! What the live view shows, taken from a snapshot: owned, so the final view
//! can be redrawn after the run has ended.

use safeswarm_wire::messages::flags;

use crate::attach::{End, Snapshot};
use safeswarm_verify::Summary;

/// One agent's row.
#[derive(Debug, Clone, PartialEq)]
pub struct AgentRow {
    /// Agent index.
    pub id: usize,
    /// c_i (must stay > 0).
    pub c: f64,
    /// h⁰_i (17).
    pub h0: f64,
    /// B_i (20).
    pub barrier: f64,
    /// Closest agent or obstacle within R [m] (∞: none).
    pub min_d: f64,
    /// ‖δ_i‖.
    pub delta_norm: f64,
    /// δ_i ≠ 0.
    pub active: bool,
    /// The world's deadline misses of this agent since the run began.
    pub misses: u32,
    /// "ok", "late", "FAULT" or "DEAD".
    pub state: &'static str,
    /// Unsafe (c ≤ 0 or d ≤ r) or faulty: drawn red, listed first.
    pub alarm: bool,
    /// The near-Assumption-1 indicator (docs/design.md §15, (S6)) flags
    /// the agent this tick.
    pub near_now: bool,
    /// The first tick the indicator flagged the agent (among the ticks
    /// seen), if it did.
    pub near_since: Option<u64>,
}

impl AgentRow {
    /// The agent table's near-Assumption-1 cell: "NEAR" (flagged this
    /// tick), "was" (flagged before), "-" (never).
    #[must_use]
    pub fn near_mark(&self) -> &'static str {
        match (self.near_now, self.near_since) {
            (true, _) => "NEAR",
            (false, Some(_)) => "was",
            (false, None) => "-",
        }
    }
}

impl AgentRow {
    /// How close the agent is to a breach: min(c_i, d − r); lower is worse.
    #[must_use]
    pub fn slack(&self, r: f64) -> f64 {
        self.c.min(self.min_d - r)
    }
}

/// Everything drawn.
#[derive(Debug, Clone)]
pub struct View {
    /// Scenario name.
    pub scenario: String,
    /// Tick.
    pub tick: u64,
    /// Time [s].
    pub t: f64,
    /// Truth samples per second received.
    pub rate_hz: f64,
    /// The world's round trip of this tick [µs].
    pub round_trip_us: f64,
    /// Samples lost so far.
    pub lost: u64,
    /// r [m].
    pub r: f64,
    /// This tick's closest distance, to an agent or an obstacle [m].
    pub now_d: Option<f64>,
    /// This tick's closest pair of agents [m].
    pub now_d_agents: Option<f64>,
    /// This tick's closest agent to an obstacle [m] (None without obstacles).
    pub now_d_obstacles: Option<f64>,
    /// This tick's ln H.
    pub now_ln_h: Option<f64>,
    /// This tick's certificate margin.
    pub now_margin: Option<f64>,
    /// The summary of the ticks seen so far.
    pub summary: Summary,
    /// The agents, worst first.
    pub agents: Vec<AgentRow>,
    /// Set once the run is over.
    pub ended: Option<End>,
}

/// A distance that exists (∞ stands for "no such pair").
fn finite(d: f64) -> Option<f64> {
    d.is_finite().then_some(d)
}

fn state_of(fl: u32) -> &'static str {
    if fl & flags::DEAD != 0 {
        "DEAD"
    } else if fl & flags::FAULT != 0 {
        "FAULT"
    } else if fl & flags::REPLACED != 0 {
        // The world's guard replaced its control (five columns wide).
        "guard"
    } else if fl & flags::MISSED != 0 {
        "late"
    } else {
        "ok"
    }
}

impl View {
    /// The view of one snapshot.
    #[must_use]
    pub fn of(s: &Snapshot<'_>) -> Self {
        let r = s.scenario.system.params.r;
        let near = &s.summary.beyond.near_assumption1;
        let mut agents: Vec<AgentRow> = s
            .record
            .agents
            .iter()
            .enumerate()
            .map(|(i, a)| {
                let fl = s.flags.get(i).copied().unwrap_or(0);
                AgentRow {
                    id: i,
                    c: a.c,
                    h0: a.h0,
                    barrier: a.barrier,
                    min_d: a.min_d,
                    delta_norm: a.delta_norm,
                    active: a.active,
                    misses: s.misses.get(i).copied().unwrap_or(0),
                    state: state_of(fl),
                    alarm: !(a.c > 0.0) || !(a.min_d > r) || fl & flags::FAULT != 0,
                    near_now: a.near_assumption1,
                    near_since: near.agents.iter().find(|f| f.agent == i).map(|f| f.first_tick),
                }
            })
            .collect();
        agents.sort_by(|a, b| b.alarm.cmp(&a.alarm).then(a.slack(r).total_cmp(&b.slack(r))).then(a.id.cmp(&b.id)));
        let d = s.record.min_agent_distance.min(s.record.min_obstacle_distance);
        Self {
            scenario: s.scenario.name.clone(),
            tick: s.tick,
            t: s.t,
            rate_hz: s.rate_hz,
            round_trip_us: s.round_trip_us,
            lost: s.lost,
            r,
            now_d: d.is_finite().then_some(d),
            now_d_agents: finite(s.record.min_agent_distance),
            now_d_obstacles: finite(s.record.min_obstacle_distance),
            now_ln_h: s.record.ln_h,
            now_margin: s.record.margin,
            summary: s.summary.clone(),
            agents,
            ended: None,
        }
    }

    /// The run is over: the final summary replaces the running one.
    pub fn end(&mut self, end: End, summary: &Summary) {
        self.ended = Some(end);
        self.summary = summary.clone();
    }

    /// The header's near-Assumption-1 line: how many agents the indicator
    /// flags now and has flagged (since which tick).
    #[must_use]
    pub fn near_line(&self) -> String {
        let near = &self.summary.beyond.near_assumption1;
        let now = self.agents.iter().filter(|a| a.near_now).count();
        match near.first_tick {
            Some(first) => {
                format!(" near Assumption 1: {now} now, {} flagged since tick {first} ", near.agents.len())
            }
            None => " near Assumption 1: none flagged ".into(),
        }
    }

    /// "SAFE", "VIOLATED" or "DEGRADED" (an agent's fault, seen in the
    /// summary or in this tick's flags).
    #[must_use]
    pub fn verdict(&self) -> &'static str {
        if self.summary.violated() {
            "VIOLATED"
        } else if self.summary.degraded() || self.agents.iter().any(|a| matches!(a.state, "FAULT" | "DEAD")) {
            "DEGRADED"
        } else {
            "SAFE"
        }
    }
}
