//! `world eval SCENARIO --state STATE.json`: one instant, every agent's
//! control and the certificate, as JSON (docs/scenario-format.md §10).

use safeswarm_control::certificate::{CertificateScratch, certificate};
use safeswarm_control::dynamics::Dynamics;
use safeswarm_control::math::vec3_to_vec;
use safeswarm_control::neighbors::Grid;
use safeswarm_control::system::sense;
use safeswarm_control::{AgentState, Perception};
use safeswarm_scenario::Scenario;
use safeswarm_scenario::capacity::MAX_NEIGHBORS;
use safeswarm_scenario::state_file::Snapshot;
use serde::Serialize;

/// One agent's answer.
#[derive(Debug, Serialize)]
pub struct AgentEval {
    /// 0-based id.
    pub id: usize,
    /// û_i.
    pub u_nominal: Vec<f64>,
    /// δ_i.
    pub delta: Vec<f64>,
    /// u_i.
    pub u: Vec<f64>,
    /// B_i.
    #[serde(rename = "B")]
    pub barrier: f64,
    /// a_i.
    pub a: f64,
    /// b_i.
    pub b: Vec<f64>,
    /// Indices (V_o) of what the agent senses.
    pub neighbors: Vec<usize>,
    /// Error, if its control could not be computed.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
}

/// The whole answer.
#[derive(Debug, Serialize)]
pub struct Evaluation {
    /// Per agent.
    pub agents: Vec<AgentEval>,
    /// ln H (`null` outside the safe set).
    #[serde(rename = "ln_H")]
    pub ln_h: Option<f64>,
    /// d(ln H)/dt + κN under the controls u.
    pub certificate_margin: Option<f64>,
}

/// Evaluates every agent's control at one instant.
#[must_use]
pub fn evaluate(scenario: &Scenario, snapshot: &Snapshot) -> Evaluation {
    let system = &scenario.system;
    let dim = scenario.dim();
    let mut states: Vec<AgentState> = snapshot.agents.clone();
    states.extend(snapshot.obstacles.iter().copied());
    let mut grid = Grid::new(system.params.sensing_range, dim == 2);
    grid.rebuild(states.iter().map(|s| s.p));
    let mut nbs = Vec::new();
    let mut agents = Vec::new();
    let mut acc = Vec::new();
    for i in 0..system.n_agents() {
        sense(&system.params, i, &states, &grid, MAX_NEIGHBORS, &mut nbs);
        let leader = scenario.sensed_leader(i, &states[i], snapshot.leader);
        let perception = Perception { own: states[i], neighbors: &nbs, leader, t: snapshot.t };
        let neighbors = nbs.iter().map(|n| n.index as usize).collect();
        match system.control(i, &perception, true) {
            Ok(o) => {
                acc.push(system.agents[i].model.acceleration(&states[i].p, &states[i].q, &o.u));
                agents.push(AgentEval {
                    id: i,
                    u_nominal: vec3_to_vec(&o.u_nominal, dim),
                    delta: vec3_to_vec(&o.delta, dim),
                    u: vec3_to_vec(&o.u, dim),
                    barrier: o.barrier,
                    a: o.a,
                    b: vec3_to_vec(&o.b, dim),
                    neighbors,
                    error: None,
                });
            }
            Err(e) => {
                acc.push(safeswarm_control::Vec3::zeros());
                agents.push(AgentEval {
                    id: i,
                    u_nominal: vec![],
                    delta: vec![],
                    u: vec![],
                    barrier: f64::NAN,
                    a: f64::NAN,
                    b: vec![],
                    neighbors,
                    error: Some(e.to_string()),
                });
            }
        }
    }
    acc.extend(snapshot.obstacles.iter().map(|_| safeswarm_control::Vec3::zeros()));
    let mut scratch = CertificateScratch::new(system);
    let cert = certificate(system, &states, &acc, &mut scratch);
    Evaluation { agents, ln_h: cert.ln_h, certificate_margin: cert.margin }
}
