//! `world check SCENARIO [--speed-bound V] [--position-bound P] [--json]`:
//! validation (done by loading) and the offline Assumption 1 / κ estimate
//! (see docs/design.md §10) per agent class and neighbour kind, and the
//! guarded mode's Guarantee (docs/design.md §21). The command exits 3 when
//! a guarded scenario falls outside the Guarantee (its assumptions, or a
//! start outside the invariant set), and for the paper's and the sampled
//! mode when the scenario's κ fails the estimate somewhere in the region.

use safeswarm_control::assumption::{Region, RegionNeighbor, SearchBudget, estimate_kappa};
use safeswarm_control::constraint::Constraint;
use safeswarm_control::math::vec3_to_vec;
use safeswarm_scenario::Scenario;
use serde::Serialize;

/// A state in the report.
#[derive(Debug, Serialize)]
pub struct StateOut {
    /// Position.
    pub p: Vec<f64>,
    /// Velocity.
    pub q: Vec<f64>,
}

/// One estimate.
#[derive(Debug, Serialize)]
pub struct KappaRow {
    /// The first agent of the class (agents with the same model and constraint).
    pub agent: usize,
    /// Agents in the class.
    pub class_size: usize,
    /// "constraint only", "agent" or "obstacle k at (x, y)".
    pub neighbor: String,
    /// The smallest κ for (16) over the region (`null`: vacuous, L_g B never 0).
    pub required_kappa: Option<f64>,
    /// The scenario's κ exceeds it.
    pub passes: bool,
    /// The worst state found.
    pub witness: Option<StateOut>,
    /// The neighbour at the worst state.
    pub witness_neighbor: Option<StateOut>,
    /// States on L_g B = 0 that were examined.
    pub samples: usize,
    /// No state on L_g B = 0 was found: the estimate says nothing (it is
    /// not a proof that (16) holds; e.g. `--speed-bound 1e9` finds none).
    pub inconclusive: bool,
}

/// The report of `world check`.
#[derive(Debug, Serialize)]
pub struct CheckReport {
    /// Scenario name.
    pub scenario: String,
    /// Validation passed (always true here: invalid files exit 2 earlier).
    pub valid: bool,
    /// N.
    pub agents: usize,
    /// N_o.
    pub obstacles: usize,
    /// Ticks of a run.
    pub ticks: u64,
    /// The scenario's κ.
    pub kappa: f64,
    /// The region: speed bound [m/s].
    pub speed_bound: f64,
    /// The region: position bound ‖p_i‖ ≤ P [m].
    pub position_bound: f64,
    /// The region: one neighbour of each kind, boundary set, ‖q‖ ≤ V.
    pub region: String,
    /// Estimates.
    pub estimates: Vec<KappaRow>,
    /// Every estimate passes.
    pub passes: bool,
    /// The tick bound of the sampled condition (docs/design.md §15, (S7)).
    pub dt_bound: crate::dt_bound::DtBound,
    /// The guarded mode's Guarantee (docs/design.md §21).
    pub guarantee: crate::guarantee::GuaranteeReport,
}

impl CheckReport {
    /// What `world check` exits on: in the guarded mode, the Guarantee
    /// (its assumptions and the start); in the paper's and the sampled
    /// mode, the κ estimate, as before.
    #[must_use]
    pub fn accepts(&self) -> bool {
        if self.guarantee.safety_mode == "guarded" { self.guarantee.holds } else { self.passes }
    }
}

fn state_out(s: &safeswarm_control::AgentState, dim: usize) -> StateOut {
    StateOut { p: vec3_to_vec(&s.p, dim), q: vec3_to_vec(&s.q, dim) }
}

/// The region of the estimate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounds {
    /// ‖q_i‖, ‖q_j‖ ≤ `speed` [m/s] (`world check` default 1).
    pub speed: f64,
    /// ‖p_i‖ ≤ `position` [m]; `None`: the box that holds every start and
    /// every agent's safe disc, widened by r0.
    pub position: Option<f64>,
}

/// The default position bound: the box that holds every start and every
/// agent's safe disc (not only the first agent's), widened by r0 [m].
fn default_extent(scenario: &Scenario) -> f64 {
    let system = &scenario.system;
    let starts = scenario.initial.iter().map(|x| x.p.amax()).fold(0.0_f64, f64::max);
    let discs = system
        .agents
        .iter()
        .map(|a| match a.constraint {
            Constraint::Disc { radius } => radius,
            _ => 0.0,
        })
        .fold(0.0_f64, f64::max);
    starts.max(discs) + system.params.r0
}

/// Runs the estimator over each agent class and neighbour kind.
#[must_use]
pub fn check(scenario: &Scenario, bounds: &Bounds, budget: &SearchBudget) -> CheckReport {
    let speed_bound = bounds.speed;
    let system = &scenario.system;
    let dim = scenario.dim();
    let kappa = system.params.kappa;
    let mut classes: Vec<(usize, usize)> = Vec::new();
    for (i, a) in system.agents.iter().enumerate() {
        match classes.iter_mut().find(|(j, _)| {
            let b = &system.agents[*j];
            b.model == a.model && b.constraint == a.constraint
        }) {
            Some(c) => c.1 += 1,
            None => classes.push((i, 1)),
        }
    }
    let extent = bounds.position.unwrap_or_else(|| default_extent(scenario));
    let mut kinds =
        vec![("constraint only".to_string(), RegionNeighbor::None), ("agent".to_string(), RegionNeighbor::Agent)];
    for (k, o) in scenario.obstacles.iter().enumerate() {
        let p = o.state_at(0.0).p;
        kinds.push((format!("obstacle {k} at {:?}", vec3_to_vec(&p, dim)), RegionNeighbor::Obstacle(p)));
    }
    let mut estimates = Vec::new();
    for &(agent, size) in &classes {
        for (name, kind) in &kinds {
            let region = Region { speed_bound, neighbor: *kind, extent };
            let e = estimate_kappa(system, agent, &region, budget);
            estimates.push(KappaRow {
                agent,
                class_size: size,
                neighbor: name.clone(),
                required_kappa: e.required_kappa,
                passes: e.required_kappa.is_none_or(|k| kappa > k),
                witness: e.witness.map(|s| state_out(&s, dim)),
                witness_neighbor: e.witness_neighbor.map(|s| state_out(&s, dim)),
                samples: e.samples_on_manifold,
                inconclusive: e.required_kappa.is_none() && e.samples_on_manifold == 0,
            });
        }
    }
    let passes = estimates.iter().all(|r| r.passes);
    CheckReport {
        scenario: scenario.name.clone(),
        valid: true,
        agents: system.n_agents(),
        obstacles: system.n_obstacles,
        ticks: scenario.ticks(),
        kappa,
        speed_bound,
        position_bound: extent,
        region: format!("agent and one neighbour in the boundary set, ‖q‖ ≤ {speed_bound} m/s, ‖p_i‖ ≤ {extent:.2} m"),
        estimates,
        passes,
        dt_bound: crate::dt_bound::dt_bound(scenario, speed_bound),
        guarantee: crate::guarantee::guarantee(scenario),
    }
}
