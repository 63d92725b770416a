//! `world eval SCENARIO --state STATE.json`: one instant, every agent's
//! control and the certificate, as JSON (docs/scenario-format.md §10).

use safeswarm_control::certificate::{CertificateScratch, certificate};
use safeswarm_control::dynamics::Dynamics;
use safeswarm_control::math::vec3_to_vec;
use safeswarm_control::neighbors::Grid;
use safeswarm_control::{AgentState, Perception, Scene, System, Vec3, perceive};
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
    let scene = Scene {
        states: &states,
        grid: &grid,
        leader: scenario.leader_signal(snapshot.leader),
        t: snapshot.t,
        capacity: MAX_NEIGHBORS,
    };
    let mut nbs = Vec::new();
    let (mut agents, mut acc) = (Vec::new(), Vec::new());
    for i in 0..system.n_agents() {
        let (perception, _) = perceive(system, i, &scene, &mut nbs);
        let (agent, a) = agent_eval(system, i, &perception, dim);
        agents.push(agent);
        acc.push(a);
    }
    acc.extend(snapshot.obstacles.iter().map(|_| Vec3::zeros()));
    let mut scratch = CertificateScratch::new(system);
    let cert = certificate(system, &states, &acc, &mut scratch);
    Evaluation { agents, ln_h: cert.ln_h, certificate_margin: cert.margin }
}

/// Agent i's answer from its perception, and its acceleration under its u
/// (zero when its control could not be computed).
fn agent_eval(system: &System, i: usize, perception: &Perception<'_>, dim: usize) -> (AgentEval, Vec3) {
    let neighbors = perception.neighbors.iter().map(|n| n.index as usize).collect();
    match system.control(i, perception, true) {
        Ok(o) => {
            let own = &perception.own;
            let acc = system.agents[i].model.acceleration(&own.p, &own.q, &o.u);
            let agent = AgentEval {
                id: i,
                u_nominal: vec3_to_vec(&o.u_nominal, dim),
                delta: vec3_to_vec(&o.delta, dim),
                u: vec3_to_vec(&o.u, dim),
                barrier: o.barrier,
                a: o.a,
                b: vec3_to_vec(&o.b, dim),
                neighbors,
                error: None,
            };
            (agent, acc)
        }
        Err(e) => {
            let agent = AgentEval {
                id: i,
                u_nominal: vec![],
                delta: vec![],
                u: vec![],
                barrier: f64::NAN,
                a: f64::NAN,
                b: vec![],
                neighbors,
                error: Some(e.to_string()),
            };
            (agent, Vec3::zeros())
        }
    }
}
