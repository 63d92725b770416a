//! The world's fallback for a faulty agent (one that died, hung or sent
//! invalid data): what it applies in the agent's place.
//!
//! Both computed fallbacks use the same `control` code the agents run, on
//! the agent's sensing view within R built from the truth exactly as the
//! agent would have received it:
//! - [`Fallback::Takeover`] (default): the agent's own u = û + δ (5). A
//!   lockstep run goes on exactly as the fault-free run, so a fault never
//!   makes a safe run unsafe.
//! - [`Fallback::Safe`]: u = û + δ (5) over a braking nominal û = −k q
//!   (k = `brake_gain` [1/s]). It brings the agent to rest *and* keeps its
//!   share of every barrier. Measured on the swap: an agent parked in the
//!   crossing can jam another agent between it and an obstacle, where that
//!   agent's own controller fails (b_i → 0 with a_i < 0, Assumption 1).
//! - [`Fallback::Brake`]: û = −k q alone, blind to every barrier.

use safeswarm_control::system::ControlOutput;
use safeswarm_control::{Neighbor, Perception, Vec3};
use safeswarm_interfaces::Scenario;
use safeswarm_interfaces::scenario::Fallback;

use crate::truth::Truth;

/// A control the world applies for a faulty agent over the next tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Applied {
    /// u_i.
    pub u: Vec3,
    /// û_i = −k q_i.
    pub u_nominal: Vec3,
    /// B_i (20) and the number of its active factors, for the safe fallback.
    pub barrier: Option<(f64, u32)>,
}

/// What the world does for a faulty agent this tick.
#[derive(Debug, Clone, PartialEq)]
pub enum Action {
    /// Apply this control.
    Apply(Applied),
    /// Keep its last control (`hold`).
    Hold,
    /// End the run (`stop`).
    StopRun,
    /// The safe fallback's control could not be computed or exceeds the
    /// scenario's runaway bound: the run stops as for any runaway.
    Runaway(String),
}

/// How the log says what the world does under `fallback`.
#[must_use]
pub fn describe(fallback: Fallback) -> &'static str {
    match fallback {
        Fallback::Takeover => "taking over its control (u = û + δ from the truth)",
        Fallback::Safe => "braking it safely (u = −k q + δ from the truth)",
        Fallback::Brake => "braking it blindly (u = −k q)",
        Fallback::Hold => "holding its last command",
        Fallback::Stop => "stopping the run",
    }
}

/// What the world applies for faulty agent i at the truth's tick; `safety`
/// false (`--no-safety`) leaves δ out of the safe fallback too.
#[must_use]
pub fn action(scenario: &Scenario, truth: &Truth, i: usize, safety: bool) -> Action {
    let q = truth.agents()[i].q;
    let brake = -scenario.brake_gain * q;
    match scenario.fallback {
        Fallback::Hold => Action::Hold,
        Fallback::Stop => Action::StopRun,
        Fallback::Brake => Action::Apply(Applied { u: brake, u_nominal: brake, barrier: None }),
        Fallback::Takeover | Fallback::Safe => match computed(scenario, truth, i, safety) {
            Ok(o) => match scenario.runaway(&o.u) {
                Some(detail) => Action::Runaway(format!("the fallback of agent {i}: {detail}")),
                None => Action::Apply(Applied { u: o.u, u_nominal: o.u_nominal, barrier: Some((o.barrier, o.active)) }),
            },
            Err(e) => Action::Runaway(format!("the fallback: {e}")),
        },
    }
}

/// u_i = û_i + δ_i (5), (21) for agent i from its sensing view within R at
/// the truth's tick: û_i its own nominal (`takeover`) or −k q_i (`safe`).
///
/// # Errors
/// The control is not finite (the barrier terms overflowed).
pub fn computed(
    scenario: &Scenario,
    truth: &Truth,
    i: usize,
    safety: bool,
) -> Result<ControlOutput, safeswarm_control::system::ControlError> {
    let mut neighbors: Vec<Neighbor> = Vec::new();
    let (leader, _) = truth.sense(scenario, i, &mut neighbors);
    let perception = Perception { own: truth.agents()[i], neighbors: &neighbors, leader };
    let system = &scenario.system;
    if scenario.fallback == Fallback::Takeover {
        return system.control(i, &perception, safety);
    }
    let k = scenario.brake_gain;
    system.control_with(i, &perception, safety, |input| -k * input.own.q)
}
