//! The sample's age and the command's hold in sampled mode
//! (docs/design.md §18, eqs. (S8)–(S11)).
//!
//! Under a delay of A ticks the command computed from the sample of tick k
//! starts to apply at tick k + A and stays in force for H ticks. The
//! sampled rule then
//! - moves the whole perception on to tick k + A (S8): the agent's own state
//!   under the control in force meanwhile (its previous command), every
//!   sensed agent, obstacle and the leader at its sensed velocity;
//! - asks the discrete condition (S1) at every tick of the hold (S10), the
//!   neighbours moving on at their sensed velocities (S9), against the
//!   shared floor of a long hold (S14): half of what a pair may lose, as
//!   the pair's other agent acts at the same time (docs/design.md §20);
//! - bounds δ by what the whole hold can follow, H dt in place of dt in (S2);
//! - follows a command that leaves some C_ij to the end of its hold for
//!   its smallest factor, so the rule can take the one that goes least deep
//!   (S15).
//!
//! With A = 0 and H = 1 every expression reduces to (S1)–(S2) exactly, bit
//! for bit (only (S15) can change a choice there, when every candidate
//! leaves within its one tick), and in paper mode nothing here runs.

use crate::integrate::rk4_step;
use crate::math::{AgentState, Vec3};
use crate::perception::{Neighbor, Perception};
use crate::sampled::SafetyMode;
use crate::system::System;

/// Largest age or hold honoured [ticks] (10 s at 1 kHz): beyond it the
/// prediction would cost more than the tick it predicts is worth.
pub const MAX_TICKS: u32 = 10_000;

/// A perception moved on by the sample's age (S8), owning what it predicts.
#[derive(Debug, Clone, PartialEq)]
pub struct Aged {
    /// The agent's own state at tick k + A.
    pub own: AgentState,
    /// The sensed agents and obstacles at tick k + A.
    pub neighbors: Vec<Neighbor>,
    /// The leader at tick k + A.
    pub leader: Option<AgentState>,
    /// t + A dt [s].
    pub t: f64,
}

/// Moves a state on by `h` [s] at its own velocity: p + q h, q.
fn drift(x: &AgentState, h: f64) -> AgentState {
    AgentState::new(x.p + x.q * h, x.q)
}

/// What (S10) checks the held command against over its hold: the
/// neighbours at each tick of the hold (S9) and the floor β_s of each tick,
/// B_i(x̂(s)) ≥ β_s B_i(x̂(0)): ρ^s for a one-tick hold (S1), the shared
/// budget (1 + ρ^(2s))/2 for a longer one (S14), ρ = max(0, 1 − κ dt).
#[derive(Debug, Clone)]
pub(crate) struct Hold {
    /// `steps[s − 1]`: the neighbours at the start of hold tick s = 1 … H.
    pub(crate) steps: Vec<Vec<Neighbor>>,
    /// `weights[s − 1]` = β_H / β_s: the minimum of the weighted B_i(s)
    /// reaches β_H B_i(x̂(0)) exactly when every tick meets its floor.
    weights: Vec<f64>,
    /// β_H.
    last_floor: f64,
}

/// β_s of (S10)/(S14): the fraction of B_i(x̂(0)) that hold tick s of an
/// H-tick hold must keep. H = 1: ρ, (S1) exactly. H > 1: (1 + ρ^(2s))/2,
/// half the drop that two agents acting on one pair factor at once may
/// make together (S14).
#[must_use]
pub fn floor(rho: f64, s: u32, hold_ticks: u32) -> f64 {
    if hold_ticks <= 1 {
        return rho;
    }
    let both = rho.powi(i32::try_from(2 * s).unwrap_or(i32::MAX));
    0.5 * (1.0 + both)
}

/// The hold length H ≥ 1 [ticks] of `system`'s mode (1 in paper mode).
fn hold_ticks(system: &System) -> u32 {
    match system.safety.mode {
        SafetyMode::Paper | SafetyMode::Guarded => 1,
        SafetyMode::Sampled => system.safety.hold_ticks.clamp(1, MAX_TICKS),
    }
}

impl Aged {
    /// (S8): agent i's perception moved on to the tick its command starts to
    /// apply; `None` in paper mode or at age 0 (nothing to predict).
    #[must_use]
    #[inline]
    pub fn of(system: &System, i: usize, perception: &Perception<'_>) -> Option<Self> {
        let cfg = &system.safety;
        if cfg.mode == SafetyMode::Paper || cfg.age_ticks == 0 {
            return None;
        }
        let ticks = cfg.age_ticks.min(MAX_TICKS);
        let age = cfg.dt * f64::from(ticks);
        let model = &system.agents[i].model;
        let mut own = perception.own;
        for _ in 0..ticks {
            own = rk4_step(model, &own, &cfg.u_in_force, cfg.dt);
        }
        let neighbors =
            perception.neighbors.iter().map(|nb| Neighbor { index: nb.index, state: drift(&nb.state, age) }).collect();
        let leader = perception.leader.map(|l| drift(&l, age));
        Some(Self { own, neighbors, leader, t: perception.t + age })
    }

    /// The prediction as the control law's input.
    #[must_use]
    pub fn perception(&self) -> Perception<'_> {
        Perception { own: self.own, neighbors: &self.neighbors, leader: self.leader, t: self.t }
    }
}

impl Hold {
    /// (S9): the neighbours at the start of each tick s = 1 … H of the
    /// hold: an agent at p + q (s − 1) dt (the tick it moves in is its own
    /// part, as in (S1)), an obstacle, which does not react, at p + q s dt.
    pub(crate) fn new(system: &System, neighbors: &[Neighbor]) -> Self {
        Self::with_ticks(system, neighbors, hold_ticks(system))
    }

    /// [`Hold::new`] for a hold of `ticks` ≥ 1 ticks, whatever the mode's.
    fn with_ticks(system: &System, neighbors: &[Neighbor], ticks: u32) -> Self {
        let (dt, n) = (system.safety.dt, system.n_agents());
        let ticks = ticks.clamp(1, MAX_TICKS);
        let steps = (1..=ticks)
            .map(|s| {
                let at = |nb: &Neighbor| {
                    let h = if (nb.index as usize) < n { dt * f64::from(s - 1) } else { dt * f64::from(s) };
                    Neighbor { index: nb.index, state: drift(&nb.state, h) }
                };
                neighbors.iter().map(at).collect()
            })
            .collect();
        let rho = (1.0 - system.params.kappa * dt).max(0.0);
        let last_floor = floor(rho, ticks, ticks);
        let weights = (1..=ticks).map(|s| if ticks == 1 { 1.0 } else { last_floor / floor(rho, s, ticks) }).collect();
        Self { steps, weights, last_floor }
    }

    /// β_H B: the value (S10) asks the weighted minimum to reach.
    pub(crate) fn target(&self, barrier: f64) -> f64 {
        self.last_floor * barrier
    }

    /// H dt [s]: the time the held command lasts.
    pub(crate) fn span(&self, dt: f64) -> f64 {
        dt * self.steps.len() as f64
    }

    /// The hold is longer than one tick.
    pub(crate) fn is_long(&self) -> bool {
        self.steps.len() > 1
    }

    /// (S10): min over the hold's ticks s of (β_H/β_s) B_i(x̂_i(s), x̂_N(s)),
    /// agent i of `system` moved on by RK4 under the held `u`, with the
    /// number of ticks it stays inside every C_ij; the value is −∞ when some
    /// tick leaves one. The held u meets (S10) when the value is ≥ β_H B_i.
    /// A held u that leaves is still followed to the end of the hold for its
    /// smallest factor (S15).
    pub(crate) fn score(&self, system: &System, i: usize, own: &AgentState, u: &Vec3) -> Score {
        let model = &system.agents[i].model;
        let mut x = *own;
        let mut score = Score { inside: 0, value: f64::INFINITY, least: f64::INFINITY };
        for (neighbors, w) in self.steps.iter().zip(&self.weights) {
            x = rk4_step(model, &x, u, system.safety.dt);
            let (b, _) = system.local_barrier(i, &x, neighbors);
            crate::barrier::lower(&mut score.least, b.least);
            if score.value == f64::NEG_INFINITY {
                continue;
            }
            if b.outside || !b.value.is_finite() {
                score.value = f64::NEG_INFINITY;
                continue;
            }
            score.inside += 1;
            score.value = score.value.min(b.value * w);
        }
        score
    }
}

/// (S16): whether command `u`, applied to agent i for the next tick from
/// `perception` (the tick's truth, age 0), meets (S1): the one-tick
/// prediction stays inside every C_ij and B_i(x̂_i(k+1), x̂_N(k)) ≥
/// (1 − κ dt) B_i(x_i(k), x_N(k)), the neighbours moved on as in (S1).
/// False when agent i is already outside some C_ij (no command meets (S1)
/// there). The world asks it of a command held past the sample it was
/// computed on (docs/design.md §20, "(S16) The held command").
#[must_use]
pub fn meets_one_tick(system: &System, i: usize, perception: &Perception<'_>, u: &Vec3) -> bool {
    let (now, _) = system.local_barrier(i, &perception.own, perception.neighbors);
    if now.outside || !now.value.is_finite() {
        return false;
    }
    let hold = Hold::with_ticks(system, perception.neighbors, 1);
    hold.score(system, i, &perception.own, u).value >= hold.target(now.value)
}

/// How a held command fares over its hold (S10), ordered: more ticks
/// inside first, then the larger weighted minimum of B_i (S5), then, among
/// commands that leave, the larger smallest factor over the hold (S15).
#[derive(Debug, Clone, Copy, PartialEq, PartialOrd)]
pub(crate) struct Score {
    /// Ticks of the hold before the prediction leaves some C_ij (H: never).
    pub(crate) inside: u32,
    /// min_s (β_H/β_s) B_i(s); −∞ when it leaves.
    pub(crate) value: f64,
    /// The smallest level or value of any factor over the whole hold: how
    /// deep outside it goes (negative), or how close to the edge it comes.
    pub(crate) least: f64,
}

impl Score {
    /// Nothing yet: below every candidate's score.
    pub(crate) const NONE: Self = Self { inside: 0, value: f64::NEG_INFINITY, least: f64::NEG_INFINITY };
}

#[cfg(test)]
#[path = "hold_tests.rs"]
mod tests;
