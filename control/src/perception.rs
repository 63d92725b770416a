//! What one agent senses at an instant: its own state, the agents and
//! obstacles within R, and the virtual leader — and [`perceive`], the one
//! sensing rule every run mode, the verifier, `world eval` and the Python
//! bindings apply to build it.

use crate::math::AgentState;
use crate::neighbors::Grid;
use crate::params::BarrierParams;
use crate::system::System;

/// Something agent i senses: an agent (index < N) or obstacle (index ≥ N),
/// indexed in V_o = agents then obstacles, with its state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Neighbor {
    /// Index in V_o.
    pub index: u32,
    /// Its position and velocity.
    pub state: AgentState,
}

/// What agent i knows at one instant.
#[derive(Debug, Clone, Copy)]
pub struct Perception<'a> {
    /// Its own state x_i.
    pub own: AgentState,
    /// Agents and obstacles with d_ij < R, in increasing index.
    pub neighbors: &'a [Neighbor],
    /// The virtual leader, if informed (and sensed).
    pub leader: Option<AgentState>,
    /// Simulated time t [s] of the sample.
    pub t: f64,
}

/// The virtual leader (44) as the swarm may sense it at an instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LeaderSignal {
    /// x_0(t) = col(p_0, q_0).
    pub state: AgentState,
    /// Sensed only within R (`range_limited` of the scenario's `[leader]`);
    /// otherwise a broadcast every informed agent hears (docs/design.md §8).
    pub range_limited: bool,
}

impl LeaderSignal {
    /// What agent i of `system` at `own` senses of the leader: x_0 when it is
    /// informed (a_i0 = 1 in the flocking law (46)) and, if the signal is
    /// range-limited, ‖p_0 − p_i‖ < R; `None` otherwise (a_i0 = 0). An index
    /// outside the system is not informed.
    #[must_use]
    pub fn sensed_by(&self, system: &System, i: usize, own: &AgentState) -> Option<AgentState> {
        let informed = system.agents.get(i).is_some_and(|a| a.informed);
        let within = (self.state.p - own.p).norm() < system.params.sensing_range;
        (informed && (!self.range_limited || within)).then_some(self.state)
    }
}

/// The instant the agents sense: every body's state with its grid, the
/// leader's signal and the time.
#[derive(Debug, Clone, Copy)]
pub struct Scene<'a> {
    /// Agents then obstacles (V_o order).
    pub states: &'a [AgentState],
    /// A [`Grid`] of `states`' positions, in the same order, with a cell of at
    /// least R.
    pub grid: &'a Grid,
    /// The leader, if the problem has one.
    pub leader: Option<LeaderSignal>,
    /// Simulated time t [s].
    pub t: f64,
    /// Most neighbours an agent is told (the sensing sample's capacity; the
    /// nearest are kept).
    pub capacity: usize,
}

/// What sensing found beyond the message capacity.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SenseReport {
    /// Entities within R that did not fit (the farthest ones are dropped).
    pub dropped: usize,
}

/// The sensing rule: what agent i perceives of `scene`, into `out` for its
/// neighbours.
///
/// - Its own state x_i = col(p_i, q_i).
/// - Its neighbours N_i(t) = { j ∈ V_o, j ≠ i : d_ij < R } (docs/design.md
///   §1; strict: an entity at exactly R is not sensed), at most
///   `scene.capacity` of them, the nearest, in increasing index
///   ([`sense`]; docs/runtime.md §6).
/// - The virtual leader x_0 (44) if agent i is informed, a_i0 = 1 in (46)
///   (paper §5.2), and within R when the signal is range-limited
///   ([`LeaderSignal::sensed_by`]).
///
/// Returns the [`Perception`] the controller (21)–(22) takes and what did
/// not fit.
#[must_use]
pub fn perceive<'a>(
    system: &System,
    i: usize,
    scene: &Scene<'_>,
    out: &'a mut Vec<Neighbor>,
) -> (Perception<'a>, SenseReport) {
    let report = sense(&system.params, i, scene.states, scene.grid, scene.capacity, out);
    let own = scene.states[i];
    let leader = scene.leader.and_then(|l| l.sensed_by(system, i, &own));
    (Perception { own, neighbors: out, leader, t: scene.t }, report)
}

/// The neighbour part of the sensing rule (docs/runtime.md §6): agent i gets
/// every agent and obstacle with d_ij < R, nothing at d_ij ≥ R. `grid` is
/// built over agents then obstacles (V_o order); `states` are their states in
/// the same order. At most `capacity` entries are kept (the nearest); `out`
/// is in increasing index. A grid tabulated this tick
/// ([`Grid::tabulate`]) answers from agent i's row.
pub fn sense(
    params: &BarrierParams,
    i: usize,
    states: &[AgentState],
    grid: &Grid,
    capacity: usize,
    out: &mut Vec<Neighbor>,
) -> SenseReport {
    out.clear();
    let mut within = 0;
    grid.for_each_near(i, params.sensing_range, |j, _| {
        if j != i {
            within += 1;
            if within <= capacity {
                out.push(Neighbor { index: j as u32, state: states[j] });
            }
        }
    });
    if within <= capacity {
        // Indices are distinct: an unstable sort gives the one order.
        out.sort_unstable_by_key(|n| n.index);
        return SenseReport::default();
    }
    out.clear();
    let mut found: Vec<(f64, usize)> = Vec::with_capacity(within);
    grid.for_each_near(i, params.sensing_range, |j, d| {
        if j != i {
            found.push((d, j));
        }
    });
    found.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    let report = SenseReport { dropped: found.len() - capacity };
    found.truncate(capacity);
    found.sort_unstable_by_key(|&(_, j)| j);
    out.extend(found.iter().map(|&(_, j)| Neighbor { index: j as u32, state: states[j] }));
    report
}

#[cfg(test)]
#[path = "perception_tests.rs"]
mod tests;
