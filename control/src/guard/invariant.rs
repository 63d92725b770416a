//! The invariant set of the guarded mode (docs/design.md §21, (G8)) and
//! the assumptions of its Guarantee that the system itself can show.

use crate::dynamics::Model;
use crate::guard::cell::{constraint_excess, stopping_segment};
use crate::guard::geometry::{Segment, closest_points, closest_to_point};
use crate::guard::{CONSTRAINT_MARGIN, GAP_MARGIN, braking};

/// The longest tick the Guarantee covers [s] (2): the final braking tick
/// stops the agent v dt/2 on, inside the look-ahead reach M(v) ≥ v·(1 s)
/// only while dt ≤ 2 s (G3).
pub const MAX_DT: f64 = 2.0;

/// The rounding allowed when the invariant set (G8) is verified [m]: half
/// the margins the rule keeps (r + 1 µm, 1 µm inside the constraint), so a
/// state the rule put exactly at its margin, integrated by RK4 with its last
/// bits of rounding, is inside.
pub const VERIFY_SLACK: f64 = 0.5 * GAP_MARGIN;
use crate::math::AgentState;
use crate::system::System;

/// Where a state lies outside the invariant set (G8).
#[derive(Debug, Clone, PartialEq)]
pub enum Breach {
    /// (I1): agent i's stopping segment is longer than ℓ_i.
    Speed {
        /// The agent.
        agent: usize,
        /// Its stopping distance S [m].
        stop: f64,
        /// ℓ_i [m].
        reach: f64,
    },
    /// (I2): two agents' stopping segments are closer than r_g.
    Pair {
        /// The lower index.
        i: usize,
        /// The higher index.
        j: usize,
        /// The gap between the segments [m].
        gap: f64,
    },
    /// (I3): an agent's stopping segment comes within r_g of an obstacle.
    Obstacle {
        /// The agent.
        agent: usize,
        /// The obstacle's index in V_o (after the agents).
        obstacle: usize,
        /// The gap [m].
        gap: f64,
    },
    /// (I4): the look-ahead segment leaves the constraint set.
    Constraint {
        /// The agent.
        agent: usize,
        /// How far beyond it [m].
        excess: f64,
    },
}

impl std::fmt::Display for Breach {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Breach::Speed { agent, stop, reach } => {
                write!(
                    f,
                    "agent {agent}: stopping distance {stop:.4} m exceeds the guard's reach ℓ = {reach:.4} m (I1)"
                )
            }
            Breach::Pair { i, j, gap } => {
                write!(f, "agents {i} and {j}: stopping segments {gap:.4} m apart, below r_g (I2)")
            }
            Breach::Obstacle { agent, obstacle, gap } => {
                write!(f, "agent {agent}: stopping segment {gap:.4} m from obstacle {obstacle}, below r_g (I3)")
            }
            Breach::Constraint { agent, excess } => {
                write!(f, "agent {agent}: look-ahead segment {excess:.4} m outside its constraint (I4)")
            }
        }
    }
}

impl System {
    /// Every breach of the invariant set (G8) at the given states (agents,
    /// then obstacles), with the rule's own margins and no slack (a start
    /// `world check` accepts); empty inside it. Every pair is looked at.
    #[must_use]
    pub fn guard_breaches(&self, agents: &[AgentState], obstacles: &[AgentState]) -> Vec<Breach> {
        let all = agents.len() + obstacles.len();
        self.guard_breaches_near(agents, obstacles, 0.0, |_, visit| (0..all).for_each(&mut *visit))
    }

    /// [`System::guard_breaches`] with `slack` [m] off every margin (the
    /// verifier allows [`VERIFY_SLACK`] for RK4's rounding), where `near(i, visit)` visits (at least)
    /// every index j of V_o with d_ij < R: a pair farther apart cannot
    /// breach (G8), since each stopping segment is at most ℓ ≤ (R − r_g)/2 long
    /// once (I1) holds (and (I1) is checked for every agent).
    pub fn guard_breaches_near(
        &self,
        agents: &[AgentState],
        obstacles: &[AgentState],
        slack: f64,
        mut near: impl FnMut(usize, &mut dyn FnMut(usize)),
    ) -> Vec<Breach> {
        let dt = self.safety.dt;
        let gap = self.guard_gap() - slack;
        let n = agents.len();
        let segments: Vec<Segment> =
            agents.iter().enumerate().map(|(i, x)| stopping_segment(x, self.guard_limits(i).brake, dt)).collect();
        let mut out = Vec::new();
        for (i, x) in agents.iter().enumerate() {
            self.own_breaches(i, x, slack, &mut out);
            near(i, &mut |j| {
                if j > i && j < n {
                    let (a, b) = closest_points(&segments[i], &segments[j]);
                    let d = (a - b).norm();
                    if !(d >= gap) {
                        out.push(Breach::Pair { i, j, gap: d });
                    }
                } else if j >= n
                    && let Some(o) = obstacles.get(j - n)
                {
                    let d = (closest_to_point(&segments[i], &o.p) - o.p).norm();
                    if !(d >= gap) {
                        out.push(Breach::Obstacle { agent: i, obstacle: j, gap: d });
                    }
                }
            });
        }
        out
    }

    /// (I1) and (I4) of agent i at x, `slack` [m] off their margins.
    fn own_breaches(&self, i: usize, x: &AgentState, slack: f64, out: &mut Vec<Breach>) {
        let lim = self.guard_limits(i);
        let stop = braking::stop_distance(x.q.norm(), lim.brake, self.safety.dt);
        if !(stop <= lim.reach + slack) {
            out.push(Breach::Speed { agent: i, stop, reach: lim.reach });
        }
        let excess = constraint_excess(&self.agents[i].constraint, x, lim.brake, CONSTRAINT_MARGIN - slack);
        if !(excess <= 0.0) {
            out.push(Breach::Constraint { agent: i, excess });
        }
    }

    /// The Guarantee's assumptions (docs/design.md §21) that the system
    /// itself breaks, each as a sentence: an agent that is not a double
    /// integrator, preserved links, a reach ℓ_i ≤ 0.
    #[must_use]
    pub fn guard_assumption_breaks(&self) -> Vec<String> {
        let mut out = Vec::new();
        for (i, a) in self.agents.iter().enumerate() {
            if !matches!(a.model, Model::DoubleIntegrator) {
                out.push(format!("agent {i}: the guarantee covers double integrators (41) only"));
            }
            let lim = self.guard_limits(i);
            if !(lim.reach > 0.0) {
                out.push(format!(
                    "agent {i}: the guard's reach ℓ = {:.4} m is not > 0 (R too small for r, a_i and dt)",
                    lim.reach
                ));
            }
        }
        if !self.links.is_empty() {
            out.push("preserved links (connectivity) are outside the guarantee".into());
        }
        // (G3): the final braking tick stops the agent v dt/2 on, within the
        // look-ahead reach M(v) ≥ v only while dt ≤ 2 s.
        if !(self.safety.dt <= MAX_DT) {
            out.push(format!("the tick dt = {} s exceeds {MAX_DT} s (the look-ahead nesting, (G3))", self.safety.dt));
        }
        out
    }
}
