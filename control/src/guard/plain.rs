//! The guarded mode (docs/design.md §21) as one plain function, like
//! [`crate::filter::safety_filter`] for the paper's δ: from an agent's own
//! state, the agents and the obstacles it senses within R, and a nominal û,
//! the command u the guarded agent applies, to the bit (a test compares it
//! with `System::control` of a guarded system). No scenario, no indices.

use crate::constraint::Constraint;
use crate::dynamics::Model;
use crate::filter::Filtered;
use crate::math::{AgentState, Vec3};
use crate::nominal::Nominal;
use crate::params::BarrierParams;
use crate::perception::{Neighbor, Perception};
use crate::sampled::{SafetyConfig, SafetyMode};
use crate::system::{AgentSpec, ControlError, LinkMode, System};

/// Everything [`guarded_filter`] needs besides the states.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GuardedParams {
    /// The barrier parameters (R, r, and those of the proposing filter).
    pub barrier: BarrierParams,
    /// The agent's individual constraint c_i (4).
    pub constraint: Constraint,
    /// The tick dt [s] the command is held for.
    pub dt: f64,
    /// The braking deceleration a [m/s²] of every agent (capped by `u_max`).
    pub brake_accel: f64,
    /// Every agent's actuator bound u_max [m/s²], if any.
    pub u_max: Option<f64>,
    /// N + N_o − 1: every other agent and obstacle of the problem, sensed
    /// or not (as [`crate::filter::FilterParams::others`]).
    pub others: usize,
}

/// The guarded command u = û + δ (G9)–(G10) of a double integrator at `own` with
/// `agents` and `obstacles` (each `[p_x, p_y, p_z, q_x, q_y, q_z]`; an
/// obstacle's q is ignored: the Guarantee's obstacles are static) sensed
/// within R, for the nominal `u_nominal`; δ = u − û, and B (20), a (22b),
/// b (22a) are the paper's terms at the state, as diagnostics.
///
/// Every agent of the problem is taken to brake at the same a =
/// min(`brake_accel`, `u_max`): the two ends of a pair compute their plane
/// from each other's stopping segment, so a neighbour with another bound
/// needs [`System`] (or Python's `Swarm`), which knows each agent's.
///
/// # Errors
/// A non-finite input, or a non-finite control.
pub fn guarded_filter(
    params: &GuardedParams,
    own: &[f64; 6],
    agents: &[[f64; 6]],
    obstacles: &[[f64; 6]],
    u_nominal: [f64; 3],
) -> Result<Filtered, ControlError> {
    let state = |x: &[f64; 6]| AgentState::new(Vec3::new(x[0], x[1], x[2]), Vec3::new(x[3], x[4], x[5]));
    // Agents 0 (this one) and 1..=k (those sensed), then unsensed agents to
    // make up `others`, then the sensed obstacles.
    let n_agents = (params.others + 1).saturating_sub(obstacles.len()).max(agents.len() + 1);
    let spec = AgentSpec {
        model: Model::DoubleIntegrator,
        constraint: params.constraint,
        nominal: Nominal::Swap { k1: 0.0, k2: 0.0, target: Vec3::zeros() },
        offset: Vec3::zeros(),
        informed: false,
    };
    let mut system = System::new(3, params.barrier, vec![spec; n_agents], obstacles.len(), vec![], LinkMode::Directed);
    system.safety = SafetyConfig {
        mode: SafetyMode::Guarded,
        dt: params.dt,
        brake_accel: params.brake_accel,
        ..SafetyConfig::default()
    };
    system.u_max = vec![params.u_max; n_agents];
    let neighbors: Vec<Neighbor> =
        agents
            .iter()
            .enumerate()
            .map(|(k, x)| Neighbor { index: (k + 1) as u32, state: state(x) })
            .chain(obstacles.iter().enumerate().map(|(k, x)| Neighbor {
                index: (n_agents + k) as u32,
                state: AgentState::new(state(x).p, Vec3::zeros()),
            }))
            .collect();
    let perception = Perception { own: state(own), neighbors: &neighbors, leader: None, t: 0.0 };
    let out = system.control_with(0, &perception, true, |_| Vec3::from(u_nominal))?;
    Ok(Filtered { u: out.u.into(), delta: out.delta.into(), barrier: out.barrier, a: out.a, b: out.b.into() })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The plain function is the guarded agent's control law, to the bit.
    #[test]
    fn the_plain_guarded_filter_equals_the_systems_control() {
        let spec = AgentSpec {
            model: Model::DoubleIntegrator,
            constraint: Constraint::Disc { radius: 3.0 },
            nominal: Nominal::Swap { k1: 1.0, k2: 1.0, target: Vec3::zeros() },
            offset: Vec3::zeros(),
            informed: false,
        };
        let mut system = System::new(2, BarrierParams::default(), vec![spec; 3], 1, vec![], LinkMode::Directed);
        system.safety.mode = SafetyMode::Guarded;
        system.u_max = vec![Some(8.0); 3];
        let own = AgentState::new(Vec3::new(-0.3, 0.05, 0.0), Vec3::new(1.2, 0.1, 0.0));
        let nbs = [
            Neighbor { index: 1, state: AgentState::new(Vec3::new(0.4, 0.0, 0.0), Vec3::new(-1.0, 0.0, 0.0)) },
            Neighbor { index: 3, state: AgentState::new(Vec3::new(-0.3, 0.7, 0.0), Vec3::zeros()) },
        ];
        let push = Vec3::new(40.0, 0.0, 0.0);
        let p = Perception { own, neighbors: &nbs, leader: None, t: 0.0 };
        let out = system.control_with(0, &p, true, |_| push).expect("finite");
        assert!((out.u - push).norm() > 1.0, "the setting is one where the guard acts");
        let row = |s: &AgentState| [s.p.x, s.p.y, s.p.z, s.q.x, s.q.y, s.q.z];
        let params = GuardedParams {
            barrier: system.params,
            constraint: spec.constraint,
            dt: system.safety.dt,
            brake_accel: system.safety.brake_accel,
            u_max: Some(8.0),
            others: 3,
        };
        let u = guarded_filter(&params, &row(&own), &[row(&nbs[0].state)], &[row(&nbs[1].state)], push.into());
        let f = u.expect("finite");
        assert_eq!(f.u, <[f64; 3]>::from(out.u));
        assert_eq!((f.barrier, f.a, f.delta), (out.barrier, out.a, <[f64; 3]>::from(out.delta)));
    }
}
