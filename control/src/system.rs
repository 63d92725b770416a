//! The whole problem as the controller sees it, and one agent's control law
//! u_i = û_i + δ_i (5) from what it senses.

use crate::barrier::LocalBarrier;
use crate::constraint::Constraint;
use crate::dynamics::Model;
use crate::factor::{self, Factor};
use crate::hold::Aged;
use crate::math::{AgentState, Vec3};
use crate::nominal::{Nominal, NominalController, NominalInput, Offsets};
use crate::params::BarrierParams;
use crate::perception::{Neighbor, Perception};
use crate::sampled::SafetyConfig;

/// One agent's model, constraint and nominal controller.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AgentSpec {
    /// Dynamics (2).
    pub model: Model,
    /// Individual constraint c_i (4).
    pub constraint: Constraint,
    /// Nominal controller û_i.
    pub nominal: Nominal,
    /// Formation offset o_i [m] (zero unless the formation controller is used).
    pub offset: Vec3,
    /// Whether the agent is informed of the virtual leader (a_i0 = 1 in (46)).
    pub informed: bool,
}

/// How the preserved links E(0) enter the local barriers (docs/design.md §6).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LinkMode {
    /// (i, j) ∈ E(0) enters B_i only: the literal product over (i,j) ∈ E(0) in B_i.
    #[default]
    Directed,
    /// Each link enters both endpoints' B (known to run away at κ = 8 in §5.2).
    Undirected,
}

/// Everything one agent computes in a tick: u_i and its diagnostics.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ControlOutput {
    /// û_i.
    pub u_nominal: Vec3,
    /// δ_i (21); zero when safety is disabled.
    pub delta: Vec3,
    /// u_i = û_i + δ_i (5).
    pub u: Vec3,
    /// B_i (20).
    pub barrier: f64,
    /// a_i (22b).
    pub a: f64,
    /// b_i (22a).
    pub b: Vec3,
    /// L_f B_i.
    pub lf_b: f64,
    /// c_i(x_i).
    pub c: f64,
    /// h_i⁰ (17).
    pub h0: f64,
    /// Factors of B_i with non-zero gradient.
    pub active: u32,
    /// Some factor of B_i lies in the boundary set (15).
    pub in_boundary: bool,
    /// Some factor of B_i is ≤ 0: the agent is outside C_ij.
    pub outside: bool,
    /// Preserved links (i, j) whose partner j is not sensed: z̄ cannot be computed.
    pub lost_links: u32,
}

/// Why a control could not be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ControlError {
    /// A sensed state (own, neighbour or leader) has a NaN or infinity.
    #[error("agent {agent}: non-finite input ({what})")]
    NonFiniteInput {
        /// The agent.
        agent: usize,
        /// Which input.
        what: &'static str,
    },
    /// The control came out non-finite (the barrier terms overflowed).
    #[error("agent {agent}: non-finite control (B = {barrier}, a = {a}, ‖b‖ = {b_norm})")]
    NonFiniteOutput {
        /// The agent.
        agent: usize,
        /// B_i.
        barrier: f64,
        /// a_i.
        a: f64,
        /// ‖b_i‖.
        b_norm: f64,
    },
}

/// The problem: parameters, agents, obstacles (count) and preserved links.
#[derive(Debug, Clone, PartialEq)]
pub struct System {
    /// Position dimension n (2 or 3).
    pub dim: usize,
    /// Barrier parameters.
    pub params: BarrierParams,
    /// The agents, in index order.
    pub agents: Vec<AgentSpec>,
    /// Number of obstacles N_o (indexed after the agents).
    pub n_obstacles: usize,
    /// E(0): the preserved links as ordered pairs (i, j), 0-based.
    pub links: Vec<(usize, usize)>,
    /// How links enter B_i.
    pub link_mode: LinkMode,
    /// The safety mode and its tick (docs/design.md §15; default paper).
    pub safety: SafetyConfig,
    /// Per agent: the actuator bound u_max,i [m/s²] (None: unbounded; an
    /// empty list: none bounded). The world clips to the scenario's copy;
    /// the guarded mode brakes within it (docs/design.md §21).
    pub u_max: Vec<Option<f64>>,
    /// Per agent: the partners j of the links it owns.
    link_partners: Vec<Vec<usize>>,
}

impl System {
    /// Builds the system; link ownership is derived from `links` and `link_mode`.
    #[must_use]
    pub fn new(
        dim: usize,
        params: BarrierParams,
        agents: Vec<AgentSpec>,
        n_obstacles: usize,
        links: Vec<(usize, usize)>,
        link_mode: LinkMode,
    ) -> Self {
        let mut link_partners = vec![Vec::new(); agents.len()];
        for &(i, j) in &links {
            if let Some(v) = link_partners.get_mut(i) {
                v.push(j);
            }
            if link_mode == LinkMode::Undirected
                && let Some(v) = link_partners.get_mut(j)
            {
                v.push(i);
            }
        }
        Self {
            dim,
            params,
            agents,
            n_obstacles,
            links,
            link_mode,
            safety: SafetyConfig::default(),
            u_max: Vec::new(),
            link_partners,
        }
    }

    /// N.
    #[must_use]
    pub fn n_agents(&self) -> usize {
        self.agents.len()
    }

    /// The partners j of the preserved links whose factor enters B_i.
    #[must_use]
    pub fn link_partners(&self, i: usize) -> &[usize] {
        self.link_partners.get(i).map_or(&[], Vec::as_slice)
    }

    /// h_i⁰ of agent i at state x.
    #[must_use]
    pub fn individual_factor(&self, i: usize, x: &AgentState) -> Factor {
        factor::individual(&self.params, &self.agents[i].constraint, &x.p, &x.q)
    }

    /// B_i (20) with preserved links (§5.2), from agent i's own state and its
    /// sensed neighbours. Returns the barrier and the number of owned links
    /// whose partner is not sensed.
    #[must_use]
    #[inline]
    pub fn local_barrier(&self, i: usize, own: &AgentState, neighbors: &[Neighbor]) -> (LocalBarrier, u32) {
        let p = &self.params;
        let others = (self.n_agents() + self.n_obstacles).saturating_sub(1);
        let states = neighbors.iter().map(|n| &n.state);
        let mut barrier = crate::filter::unlinked_barrier(p, &self.agents[i].constraint, own, states, others);
        let mut lost = 0;
        for &j in self.link_partners(i) {
            match neighbors.iter().find(|n| n.index as usize == j) {
                Some(n) => {
                    let f = factor::link(p, &(own.p - n.state.p), &(own.q - n.state.q));
                    barrier.multiply(&f, p.eps1);
                }
                None => lost += 1,
            }
        }
        (barrier, lost)
    }

    /// u_i = û_i + δ_i (5) for agent i from its perception; with `safety`
    /// false, δ_i ≡ 0 (the `--no-safety` baseline) but every diagnostic is
    /// still computed.
    pub fn control(&self, i: usize, perception: &Perception<'_>, safety: bool) -> Result<ControlOutput, ControlError> {
        let spec = &self.agents[i];
        self.control_with(i, perception, safety, |input| spec.nominal.nominal(input))
    }

    /// u_i = û_i + δ_i (5) for agent i with the nominal û_i given by
    /// `nominal` instead of the agent's own (the world's safe fallback for
    /// a faulty agent uses a braking û = −k q); δ_i (21) is the same.
    pub fn control_with(
        &self,
        i: usize,
        perception: &Perception<'_>,
        safety: bool,
        nominal: impl FnOnce(&NominalInput<'_>) -> Vec3,
    ) -> Result<ControlOutput, ControlError> {
        let own = &perception.own;
        if !own.is_finite() {
            return Err(ControlError::NonFiniteInput { agent: i, what: "own state" });
        }
        if perception.neighbors.iter().any(|n| !n.state.is_finite()) {
            return Err(ControlError::NonFiniteInput { agent: i, what: "neighbour state" });
        }
        if perception.leader.is_some_and(|l| !l.is_finite()) {
            return Err(ControlError::NonFiniteInput { agent: i, what: "leader state" });
        }
        match safety.then(|| Aged::of(self, i, perception)).flatten() {
            Some(aged) => self.control_checked(i, &aged.perception(), safety, nominal),
            None => self.control_checked(i, perception, safety, nominal),
        }
    }

    /// [`System::control_with`] on a checked perception: in sampled mode
    /// with a sample age, the perception moved on to the tick the command
    /// starts to apply (docs/design.md §18), so B_i, c_i and h_i⁰ in the
    /// output are of that predicted instant.
    fn control_checked(
        &self,
        i: usize,
        perception: &Perception<'_>,
        safety: bool,
        nominal: impl FnOnce(&NominalInput<'_>) -> Vec3,
    ) -> Result<ControlOutput, ControlError> {
        let own = &perception.own;
        let spec = &self.agents[i];
        let leader = if spec.informed { perception.leader.as_ref() } else { None };
        let input = NominalInput {
            own,
            offset: &spec.offset,
            neighbors: perception.neighbors,
            n_agents: self.n_agents(),
            leader,
            offsets: Offsets(&self.agents),
            t: perception.t,
        };
        let (barrier, lost_links) = self.local_barrier(i, own, perception.neighbors);
        let (u_nominal, terms, delta) = self.filtered(i, perception, safety, nominal(&input), &barrier);
        let (u, delta) = self.applied(i, perception, safety, u_nominal, delta);
        if !u.iter().all(|v| v.is_finite()) {
            return Err(ControlError::NonFiniteOutput {
                agent: i,
                barrier: barrier.value,
                a: terms.a,
                b_norm: terms.b.norm(),
            });
        }
        let cv = spec.constraint.evaluate(&own.p, &own.q);
        let h0 = factor::individual_of(&self.params, &cv).value;
        Ok(ControlOutput {
            u_nominal,
            delta,
            u,
            barrier: barrier.value,
            a: terms.a,
            b: terms.b,
            lf_b: terms.lf_b,
            c: cv.c,
            h0,
            active: barrier.active,
            in_boundary: barrier.in_boundary,
            outside: barrier.outside,
            lost_links,
        })
    }

    /// The applied u and its δ = u − û: u = û + δ, except in the guarded mode,
    /// where δ is the sampled filter's proposal (G10) and u the guard's own
    /// output (G9) on û + δ, exactly (never û + (g − û), which is not g in
    /// floating point: for ‖û‖ ≈ 10¹⁷ it is 0 where g brakes); δ = g − û is
    /// then only shown. The guard runs once per control, here.
    fn applied(
        &self,
        i: usize,
        perception: &Perception<'_>,
        safety: bool,
        u_nominal: Vec3,
        delta: Vec3,
    ) -> (Vec3, Vec3) {
        let u = u_nominal + delta;
        if !safety || self.safety.mode != crate::sampled::SafetyMode::Guarded {
            return (u, delta);
        }
        let g = self.guarded(i, &perception.own, perception.neighbors, &u);
        (g, g - u_nominal)
    }
}

#[cfg(test)]
#[path = "system_tests.rs"]
mod tests;
