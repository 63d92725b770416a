//! What the map page is sent, as JSON: the run's static data once
//! ([`StaticInfo`]), then one [`MapFrame`] per drawn instant — the same shape
//! live (from a truth sample) and in a replay (from a recording), so one
//! page draws both.

use safeswarm_control::constraint::Constraint;
use safeswarm_control::{AgentState, Vec3};
use safeswarm_scenario::Scenario;
use serde::Serialize;

use crate::attach::Snapshot;
use crate::tui::View;

fn xy(v: &Vec3) -> [f64; 2] {
    [v[0], v[1]]
}

/// An agent's constraint set (42)/(45), drawn in the x–y plane.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum ConstraintShape {
    /// pᵀp ≤ ρ²: a disc of radius ρ [m] about the origin.
    Disc {
        /// ρ [m].
        radius: f64,
    },
    /// n̂ᵀp ≤ w: a wall.
    HalfPlane {
        /// Unit outward normal n̂ (x, y).
        normal: [f64; 2],
        /// w [m].
        offset: f64,
    },
    /// No constraint.
    None,
}

/// The run's static data.
#[derive(Debug, Clone, Serialize)]
pub struct StaticInfo {
    /// "live" or "replay".
    pub mode: &'static str,
    /// Scenario name.
    pub scenario: String,
    /// Number of agents.
    pub n_agents: usize,
    /// r [m].
    pub r: f64,
    /// R [m].
    #[serde(rename = "R")]
    pub sensing_range: f64,
    /// The links of E(0).
    pub edges: Vec<[usize; 2]>,
    /// The agents' constraint sets, each drawn once.
    pub constraint_sets: Vec<ConstraintShape>,
    /// Per agent: its swap target (x, y), or null.
    pub targets: Vec<Option<[f64; 2]>>,
}

impl StaticInfo {
    /// The static data of a live run of `scenario`.
    #[must_use]
    pub fn of(scenario: &Scenario) -> Self {
        let p = &scenario.system.params;
        let mut constraint_sets = Vec::new();
        for a in &scenario.system.agents {
            let shape = match a.constraint {
                Constraint::Disc { radius } => ConstraintShape::Disc { radius },
                Constraint::HalfPlane { normal, offset } => ConstraintShape::HalfPlane { normal: xy(&normal), offset },
                Constraint::None => ConstraintShape::None,
            };
            if !constraint_sets.contains(&shape) {
                constraint_sets.push(shape);
            }
        }
        Self {
            mode: "live",
            scenario: scenario.name.clone(),
            n_agents: scenario.system.n_agents(),
            r: p.r,
            sensing_range: p.sensing_range,
            edges: scenario.system.links.iter().map(|&(i, j)| [i, j]).collect(),
            constraint_sets,
            targets: scenario.targets.iter().map(|t| t.as_ref().map(xy)).collect(),
        }
    }
}

/// One agent as drawn.
#[derive(Debug, Clone, Serialize)]
pub struct MapAgent {
    /// Position (x, y) [m].
    pub p: [f64; 2],
    /// Velocity (x, y) [m/s].
    pub q: [f64; 2],
    /// c_i.
    pub c: f64,
    /// h⁰_i (17).
    pub h0: f64,
    /// B_i (20).
    #[serde(rename = "B")]
    pub barrier: f64,
    /// ‖δ_i‖.
    pub delta: f64,
    /// Closest agent or obstacle within R [m]; null: none.
    pub min_d: f64,
    /// Deadline misses.
    pub misses: u32,
    /// "ok", "late", "guard" (the world replaced its control), "FAULT",
    /// "DEAD" (a replay: "-").
    pub state: &'static str,
    /// The near-Assumption-1 indicator (docs/design.md §15, (S6)) flags the
    /// agent this tick (a replay: null, the recording does not keep it).
    pub near_assumption1: Option<bool>,
    /// The first tick the indicator flagged the agent, if it did (a
    /// replay: null).
    pub near_since: Option<u64>,
}

/// One drawn instant.
#[derive(Debug, Clone, Serialize)]
pub struct MapFrame {
    /// Tick.
    pub tick: u64,
    /// Time [s].
    pub t: f64,
    /// The agents, by index.
    pub agents: Vec<MapAgent>,
    /// The obstacles' positions (x, y) [m].
    pub obstacles: Vec<[f64; 2]>,
    /// The virtual leader's position, if any.
    pub leader: Option<[f64; 2]>,
    /// ln H (23); null: H ≤ 0 or undefined.
    pub ln_h: Option<f64>,
    /// d(ln H)/dt + κN (must stay > 0).
    pub margin: Option<f64>,
    /// This tick's closest distance [m].
    pub min_d: Option<f64>,
    /// "safe", "violated" or "degraded" so far.
    pub verdict: String,
    /// Safety and certificate violations so far.
    pub violations: [u64; 2],
    /// Truth samples per second (live).
    pub rate_hz: Option<f64>,
    /// The world's round trip [µs] (live).
    pub round_trip_us: Option<f64>,
    /// Deadline misses of all agents (the world's counts).
    pub deadline_misses: u64,
    /// Agents the near-Assumption-1 indicator has flagged so far (a
    /// replay: null).
    pub near_assumption1_agents: Option<usize>,
}

fn states_xy(states: &[AgentState]) -> Vec<[f64; 2]> {
    states.iter().map(|x| xy(&x.p)).collect()
}

impl MapFrame {
    /// The frame of a live tick.
    #[must_use]
    pub fn live(s: &Snapshot<'_>) -> Self {
        let view = View::of(s);
        let mut rows = view.agents;
        rows.sort_by_key(|r| r.id);
        let agents = rows
            .iter()
            .zip(s.agents)
            .map(|(r, x)| MapAgent {
                p: xy(&x.p),
                q: xy(&x.q),
                c: r.c,
                h0: r.h0,
                barrier: r.barrier,
                delta: r.delta_norm,
                min_d: r.min_d,
                misses: r.misses,
                state: r.state,
                near_assumption1: Some(r.near_now),
                near_since: r.near_since,
            })
            .collect();
        let sum = s.summary;
        Self {
            tick: s.tick,
            t: s.t,
            agents,
            obstacles: states_xy(s.obstacles),
            leader: s.leader.as_ref().map(|l| xy(&l.p)),
            ln_h: s.record.ln_h,
            margin: s.record.margin,
            min_d: view.now_d,
            verdict: sum.judge().to_owned(),
            violations: [sum.safety_violations, sum.certificate_violations],
            rate_hz: Some(s.rate_hz),
            round_trip_us: Some(s.round_trip_us),
            deadline_misses: sum.deadline_misses,
            near_assumption1_agents: Some(sum.beyond.near_assumption1.agents.len()),
        }
    }
}
