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
use safeswarm_control::{Neighbor, Vec3};
use safeswarm_scenario::Fallback;
use safeswarm_scenario::Scenario;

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
    let (perception, _) = truth.perceive(scenario, i, &mut neighbors);
    let system = &scenario.system;
    if scenario.fallback == Fallback::Takeover {
        return system.control(i, &perception, safety);
    }
    let k = scenario.brake_gain;
    system.control_with(i, &perception, safety, |input| -k * input.own.q)
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use super::*;

    fn swap(fallback: Fallback) -> Scenario {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/swap.toml");
        let mut s = Scenario::load(&path).expect("swap");
        s.fallback = fallback;
        s
    }

    /// The swap's truth after `ticks` ticks of the agents' own control.
    fn truth_after(s: &Scenario, ticks: u64) -> Truth {
        let mut truth = Truth::new(s);
        for _ in 0..ticks {
            let controls = truth.own_controls(s);
            truth.step(s, &controls);
        }
        truth
    }

    #[test]
    fn takeover_is_the_agents_own_control() {
        let s = swap(Fallback::Takeover);
        let truth = truth_after(&s, 3000);
        let mut neighbors = Vec::new();
        for i in 0..s.system.n_agents() {
            let (p, _) = truth.perceive(&s, i, &mut neighbors);
            let own = s.system.control(i, &p, true).expect("control");
            let Action::Apply(a) = action(&s, &truth, i, true) else { panic!("takeover applies a control") };
            assert_eq!((a.u, a.u_nominal, a.barrier), (own.u, own.u_nominal, Some((own.barrier, own.active))));
        }
    }

    #[test]
    fn safe_brakes_with_delta_and_brake_ignores_it() {
        let truth = truth_after(&swap(Fallback::Safe), 3000);
        let mut corrected = 0;
        for i in 0..8 {
            let q = truth.agents()[i].q;
            let Action::Apply(safe) = action(&swap(Fallback::Safe), &truth, i, true) else { panic!("safe applies") };
            let Action::Apply(blind) = action(&swap(Fallback::Brake), &truth, i, true) else { panic!("brake applies") };
            assert_eq!(safe.u_nominal, -2.0 * q, "agent {i}: û = −k q");
            assert_eq!((blind.u, blind.u_nominal, blind.barrier), (-2.0 * q, -2.0 * q, None), "agent {i}");
            let o = computed(&swap(Fallback::Safe), &truth, i, true).expect("control");
            assert_eq!(safe.u, safe.u_nominal + o.delta, "agent {i}: u = û + δ");
            corrected += usize::from(o.delta.norm() > 0.0);
        }
        assert!(corrected > 0, "in the crossing some δ acts");
        assert_eq!(action(&swap(Fallback::Hold), &truth, 0, true), Action::Hold);
        assert_eq!(action(&swap(Fallback::Stop), &truth, 0, true), Action::StopRun);
    }
}
