//! What one agent senses at an instant: its own state, the agents and
//! obstacles within R, and the virtual leader.

use crate::math::AgentState;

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
