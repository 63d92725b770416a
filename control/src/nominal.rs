//! Nominal controllers û_i of (5), paper §5 and docs/design.md §8. All are distributed:
//! they read only the agent's own state and what it senses within R.

use crate::math::{AgentState, Vec3};
use crate::perception::Neighbor;
use crate::system::AgentSpec;

/// A nominal controller û_i of (5): any law over what the agent may read
/// ([`NominalInput`]: its own state, what it senses within R, the leader
/// when informed, the time, the scenario's static offsets). The safety
/// controller δ_i (21) makes whatever it returns safe.
pub trait NominalController {
    /// û_i [m/s²] (in the agent's input space, m = n).
    fn nominal(&self, input: &NominalInput<'_>) -> Vec3;
}

/// A user's nominal controller registered under its own `kind` (see the
/// scenario crate's registry): built once per distinct configuration and
/// kept for the process's life, so the spec stays `Copy`.
#[derive(Clone, Copy)]
pub struct CustomNominal {
    /// Its `kind` and canonical parameters (equal keys: the same controller).
    pub key: &'static str,
    /// The controller.
    pub controller: &'static (dyn NominalController + Send + Sync),
}

impl std::fmt::Debug for CustomNominal {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "CustomNominal({})", self.key)
    }
}

impl PartialEq for CustomNominal {
    fn eq(&self, other: &Self) -> bool {
        self.key == other.key
    }
}

/// The nominal controller of one agent.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Nominal {
    /// Position swap (43): û = −k1 (p − p*) − k2 q, with p* the partner's
    /// **initial** position (docs/design.md §8).
    Swap {
        /// k1 [1/s²] (paper: 1).
        k1: f64,
        /// k2 [1/s] (paper: 1).
        k2: f64,
        /// p* [m].
        target: Vec3,
    },
    /// Flocking (46): û = Σ_{j ∈ N_i ∩ agents} k_c (q_j − q_i) − k_l a_i0 (q_i − q0);
    /// obstacles do not enter the sum; a_i0 = 1 iff the agent is informed and
    /// senses the leader.
    Flocking {
        /// k_c [1/s] (paper: 2).
        consensus_gain: f64,
        /// k_l [1/s] (paper: 2).
        leader_gain: f64,
    },
    /// Formation: û = Σ_{j ∈ N_i ∩ agents} [k_p ((p_j − o_j) − (p_i − o_i)) + k_v (q_j − q_i)] − k_d q_i,
    /// which drives p_i − p_j → o_i − o_j. With all offsets o zero it is
    /// position consensus (rendezvous).
    Formation {
        /// k_p [1/s²].
        kp: f64,
        /// k_v [1/s].
        kv: f64,
        /// k_d [1/s], absolute velocity damping.
        kd: f64,
    },
    /// A user's controller under its own `kind`.
    Custom(CustomNominal),
}

/// The formation offsets o_j of the agents (static scenario data, not
/// state).
#[derive(Debug, Clone, Copy)]
pub struct Offsets<'a>(pub(crate) &'a [AgentSpec]);

impl Offsets<'_> {
    /// o_j [m] of agent j (zero for an index that is not an agent).
    #[must_use]
    pub fn of(&self, j: usize) -> Vec3 {
        self.0.get(j).map_or(Vec3::zeros(), |a| a.offset)
    }
}

/// What a nominal controller may read.
#[derive(Debug, Clone, Copy)]
pub struct NominalInput<'a> {
    /// The agent's own state.
    pub own: &'a AgentState,
    /// The agent's formation offset o_i [m].
    pub offset: &'a Vec3,
    /// Everything sensed within R (agents have index < `n_agents`).
    pub neighbors: &'a [Neighbor],
    /// Number of agents N (indices ≥ N are obstacles).
    pub n_agents: usize,
    /// The virtual leader (44), when this agent is informed and senses it.
    pub leader: Option<&'a AgentState>,
    /// Every agent's formation offset o_j.
    pub offsets: Offsets<'a>,
    /// Simulated time t [s].
    pub t: f64,
}

impl NominalController for Nominal {
    #[inline]
    fn nominal(&self, input: &NominalInput<'_>) -> Vec3 {
        match self {
            Nominal::Custom(c) => c.controller.nominal(input),
            builtin => builtin.evaluate(input, |j| input.offsets.of(j)),
        }
    }
}

impl Nominal {
    /// û_i.
    #[must_use]
    pub fn evaluate(&self, input: &NominalInput<'_>, offset_of: impl Fn(usize) -> Vec3) -> Vec3 {
        let own = input.own;
        let agents = input.neighbors.iter().filter(|n| (n.index as usize) < input.n_agents);
        match *self {
            Nominal::Swap { k1, k2, target } => -(own.p - target) * k1 - own.q * k2,
            Nominal::Flocking { consensus_gain, leader_gain } => {
                let mut u = Vec3::zeros();
                for n in agents {
                    u += (n.state.q - own.q) * consensus_gain;
                }
                if let Some(leader) = input.leader {
                    u -= (own.q - leader.q) * leader_gain;
                }
                u
            }
            Nominal::Formation { kp, kv, kd } => {
                let mut u = -own.q * kd;
                for n in agents {
                    let oj = offset_of(n.index as usize);
                    u += ((n.state.p - oj) - (own.p - input.offset)) * kp + (n.state.q - own.q) * kv;
                }
                u
            }
            Nominal::Custom(c) => c.controller.nominal(input),
        }
    }
}
