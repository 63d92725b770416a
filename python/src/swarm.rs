//! `safeswarm.Swarm`: the safety filter u_i = û_i + δ_i (5), (21) for one
//! agent or every agent at once, and the certificate (23), over a
//! `safeswarm_control::System` built from a scenario or from parameters.

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use safeswarm_control::certificate::{CertificateScratch, FactorId, certificate};
use safeswarm_control::constraint::Constraint;
use safeswarm_control::dynamics::{Dynamics, Model};
use safeswarm_control::neighbors::Grid;
use safeswarm_control::nominal::Nominal;
use safeswarm_control::system::{ControlOutput, LinkMode};
use safeswarm_control::{
    AgentSpec, AgentState, BarrierParams, LeaderSignal, Neighbor, Perception, Scene, System, Vec3, perceive,
};
use safeswarm_scenario::Scenario;
use safeswarm_scenario::capacity::{MAX_AGENTS_IN_PROCESS, MAX_NEIGHBORS, MAX_OBSTACLES};

use crate::FilterError;
use crate::arrays::{Matrix, Vector, rows, states, vector};
use crate::scenario::{PyScenario, params_dict};

pub use crate::outputs::{AgentFilter, Certificate, SwarmFilter};

/// A swarm's safety filter.
#[pyclass(module = "safeswarm", frozen)]
pub struct Swarm {
    system: System,
    scenario: Option<Scenario>,
}

/// Checks the parameters as a scenario's `[barrier]` is checked: every
/// value finite and > 0, and r < r0 < R.
pub fn checked_params(p: BarrierParams) -> PyResult<BarrierParams> {
    let named = [
        ("r", p.r),
        ("r0", p.r0),
        ("sensing_range", p.sensing_range),
        ("gamma", p.gamma),
        ("kappa", p.kappa),
        ("eps", p.eps),
        ("eps1", p.eps1),
        ("alpha", p.alpha),
    ];
    for (name, v) in named {
        if !(v > 0.0 && v.is_finite()) {
            return Err(PyValueError::new_err(format!("{name} = {v}: must be finite and > 0")));
        }
    }
    if !(p.r < p.r0 && p.r0 < p.sensing_range) {
        return Err(PyValueError::new_err(format!(
            "r0: must satisfy r < r0 < sensing_range (r = {}, r0 = {}, sensing_range = {})",
            p.r, p.r0, p.sensing_range
        )));
    }
    Ok(p)
}

/// The disc constraint (42) of radius ρ [m], or none.
pub fn disc(radius: Option<f64>) -> PyResult<Constraint> {
    match radius {
        Some(radius) if radius > 0.0 && radius.is_finite() => Ok(Constraint::Disc { radius }),
        Some(radius) => Err(PyValueError::new_err(format!("disc_radius = {radius}: must be finite and > 0"))),
        None => Ok(Constraint::None),
    }
}

fn counted(name: &str, v: usize, lo: usize, hi: usize) -> PyResult<usize> {
    if (lo..=hi).contains(&v) {
        Ok(v)
    } else {
        Err(PyValueError::new_err(format!("{name} = {v}: must be in {lo}..={hi}")))
    }
}

impl Swarm {
    fn dim(&self) -> usize {
        self.system.dim
    }

    /// Every body's state, agents then obstacles (V_o order).
    fn bodies(
        &self,
        p: &Matrix<'_>,
        q: &Matrix<'_>,
        op: Option<&Matrix<'_>>,
        oq: Option<&Matrix<'_>>,
    ) -> PyResult<Vec<AgentState>> {
        let (n, no, dim) = (self.system.n_agents(), self.system.n_obstacles, self.dim());
        let mut all = states("agent", p, q, n, dim)?;
        match (op, oq) {
            (Some(op), Some(oq)) => all.extend(states("obstacle", op, oq, no, dim)?),
            (None, None) if no == 0 => {}
            _ => {
                return Err(PyValueError::new_err(format!(
                    "obstacle_positions and obstacle_velocities: both required, ({no}, {dim}) each (the swarm has {no} obstacles)"
                )));
            }
        }
        Ok(all)
    }

    /// The leader's signal at state `leader` (only a scenario has a leader).
    fn leader_signal(&self, leader: Option<AgentState>) -> Option<LeaderSignal> {
        self.scenario.as_ref().and_then(|s| s.leader_signal(leader))
    }

    /// Agent i's control; û_i is `u_nominal` or, if None, the scenario's.
    fn control(
        &self,
        i: usize,
        perception: &Perception<'_>,
        safety: bool,
        u_nominal: Option<Vec3>,
    ) -> PyResult<ControlOutput> {
        let out = match (u_nominal, &self.scenario) {
            (Some(u), _) => self.system.control_with(i, perception, safety, |_| u),
            (None, Some(_)) => self.system.control(i, perception, safety),
            (None, None) => {
                return Err(PyValueError::new_err(
                    "u_nominal: required (a Swarm built from parameters has no nominal controllers)",
                ));
            }
        };
        out.map_err(|e| FilterError::new_err(e.to_string()))
    }

    fn leader_state(&self, p: Option<Vector<'_>>, q: Option<Vector<'_>>) -> PyResult<Option<AgentState>> {
        match (p, q) {
            (Some(p), Some(q)) => Ok(Some(AgentState::new(
                vector("leader_position", &p, self.dim())?,
                vector("leader_velocity", &q, self.dim())?,
            ))),
            (None, None) => Ok(None),
            _ => Err(PyValueError::new_err("leader_position and leader_velocity: give both or neither")),
        }
    }

    fn index(&self, i: usize) -> PyResult<()> {
        let n = self.system.n_agents();
        if i < n {
            Ok(())
        } else {
            Err(pyo3::exceptions::PyIndexError::new_err(format!("agent {i}: the swarm has agents 0..{n}")))
        }
    }
}

/// Agent i's sensed neighbours from explicit arrays (indices in V_o).
fn neighbors_of(
    dim: usize,
    total: usize,
    indices: Option<Vec<u32>>,
    p: Option<Matrix<'_>>,
    q: Option<Matrix<'_>>,
) -> PyResult<Vec<Neighbor>> {
    let Some(indices) = indices else {
        return Ok(Vec::new());
    };
    let (Some(p), Some(q)) = (p, q) else {
        return Err(PyValueError::new_err(
            "neighbor_positions and neighbor_velocities: required with neighbor_indices",
        ));
    };
    if let Some(bad) = indices.iter().find(|&&j| j as usize >= total) {
        return Err(PyValueError::new_err(format!("neighbor_indices: {bad} is not a body of the swarm (0..{total})")));
    }
    let k = indices.len();
    if k > MAX_NEIGHBORS {
        return Err(PyValueError::new_err(format!("neighbor_indices: {k} entries, at most {MAX_NEIGHBORS}")));
    }
    let s = states("neighbor", &p, &q, k, dim)?;
    Ok(indices.into_iter().zip(s).map(|(index, state)| Neighbor { index, state }).collect())
}

#[pymethods]
impl Swarm {
    /// A swarm of `n_agents` double integrators (41) with the barrier
    /// parameters given (defaults: the paper's §5.1 values) and, if
    /// `disc_radius` is set, the individual constraint (42) ‖p‖ < ρ; the
    /// safety mode `mode` (default "guarded", docs/design.md §21) with its
    /// tick `dt` [s], braking deceleration `brake_accel` [m/s²] and every
    /// agent's actuator bound `u_max` [m/s²] (default none).
    #[new]
    #[pyo3(signature = (n_agents, dim = 2, *, r = 0.3, r0 = 1.0, sensing_range = 2.0, gamma = 0.1, kappa = 8.0,
                        eps = 1.0, eps1 = 1.0, alpha = 1.0, disc_radius = None, n_obstacles = 0,
                        mode = "guarded", dt = 0.001, brake_accel = 5.0, u_max = None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        n_agents: usize,
        dim: usize,
        r: f64,
        r0: f64,
        sensing_range: f64,
        gamma: f64,
        kappa: f64,
        eps: f64,
        eps1: f64,
        alpha: f64,
        disc_radius: Option<f64>,
        n_obstacles: usize,
        mode: &str,
        dt: f64,
        brake_accel: f64,
        u_max: Option<f64>,
    ) -> PyResult<Self> {
        counted("n_agents", n_agents, 1, MAX_AGENTS_IN_PROCESS)?;
        counted("n_obstacles", n_obstacles, 0, MAX_OBSTACLES)?;
        counted("dim", dim, 2, 3)?;
        let r1 = 0.5 * (r + sensing_range);
        let params = checked_params(BarrierParams { eps, eps1, alpha, r, r0, sensing_range, r1, gamma, kappa })?;
        let constraint = match disc_radius {
            Some(radius) if radius > 0.0 && radius.is_finite() => Constraint::Disc { radius },
            Some(radius) => {
                return Err(PyValueError::new_err(format!("disc_radius = {radius}: must be finite and > 0")));
            }
            None => Constraint::None,
        };
        let spec = AgentSpec {
            model: Model::DoubleIntegrator,
            constraint,
            nominal: Nominal::Swap { k1: 0.0, k2: 0.0, target: Vec3::zeros() },
            offset: Vec3::zeros(),
            informed: false,
        };
        let mut system = System::new(dim, params, vec![spec; n_agents], n_obstacles, Vec::new(), LinkMode::default());
        system.safety = crate::mode::config(mode, dt, brake_accel)?;
        system.u_max = vec![crate::mode::bound(u_max)?; n_agents];
        Ok(Self { system, scenario: None })
    }

    /// The filter of a scenario's swarm: its agents' models, constraints,
    /// nominal controllers, obstacles, links and leader.
    #[staticmethod]
    fn from_scenario(scenario: &PyScenario) -> Self {
        Self { system: scenario.inner.system.clone(), scenario: Some(scenario.inner.clone()) }
    }

    #[getter]
    fn n_agents(&self) -> usize {
        self.system.n_agents()
    }

    #[getter]
    fn n_obstacles(&self) -> usize {
        self.system.n_obstacles
    }

    #[getter(dim)]
    fn py_dim(&self) -> usize {
        self.dim()
    }

    #[getter]
    fn params<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        params_dict(py, &self.system.params)
    }

    /// Every agent's control at once, each from what it senses (d < R, at
    /// most 64 nearest, as in a run).
    #[pyo3(signature = (positions, velocities, u_nominal = None, obstacle_positions = None,
                        obstacle_velocities = None, leader_position = None, leader_velocity = None, safety = true, t = 0.0))]
    #[allow(clippy::too_many_arguments)]
    fn filter<'py>(
        &self,
        py: Python<'py>,
        positions: Matrix<'py>,
        velocities: Matrix<'py>,
        u_nominal: Option<Matrix<'py>>,
        obstacle_positions: Option<Matrix<'py>>,
        obstacle_velocities: Option<Matrix<'py>>,
        leader_position: Option<Vector<'py>>,
        leader_velocity: Option<Vector<'py>>,
        safety: bool,
        t: f64,
    ) -> PyResult<SwarmFilter> {
        let (n, dim) = (self.system.n_agents(), self.dim());
        let all = self.bodies(&positions, &velocities, obstacle_positions.as_ref(), obstacle_velocities.as_ref())?;
        let nominal = u_nominal.map(|u| rows("u_nominal", &u, n, dim)).transpose()?;
        let leader = self.leader_signal(self.leader_state(leader_position, leader_velocity)?);
        let mut grid = Grid::new(self.system.params.sensing_range, dim == 2);
        grid.rebuild(all.iter().map(|s| s.p));
        let scene = Scene { states: &all, grid: &grid, leader, t, capacity: MAX_NEIGHBORS };
        let mut nbs = Vec::with_capacity(MAX_NEIGHBORS);
        let mut outs = Vec::with_capacity(n);
        for i in 0..n {
            let (perception, _) = perceive(&self.system, i, &scene, &mut nbs);
            outs.push(self.control(i, &perception, safety, nominal.as_ref().map(|u| u[i]))?);
        }
        Ok(SwarmFilter::new(py, &outs, dim))
    }

    /// Agent i's control from what it senses: its own state and the
    /// neighbours given (indices in V_o: agents 0..N, then obstacles).
    #[pyo3(signature = (i, position, velocity, u_nominal = None, neighbor_indices = None, neighbor_positions = None,
                        neighbor_velocities = None, leader_position = None, leader_velocity = None, safety = true, t = 0.0))]
    #[allow(clippy::too_many_arguments)]
    fn filter_agent<'py>(
        &self,
        py: Python<'py>,
        i: usize,
        position: Vector<'py>,
        velocity: Vector<'py>,
        u_nominal: Option<Vector<'py>>,
        neighbor_indices: Option<Vec<u32>>,
        neighbor_positions: Option<Matrix<'py>>,
        neighbor_velocities: Option<Matrix<'py>>,
        leader_position: Option<Vector<'py>>,
        leader_velocity: Option<Vector<'py>>,
        safety: bool,
        t: f64,
    ) -> PyResult<AgentFilter> {
        self.index(i)?;
        let dim = self.dim();
        let own = AgentState::new(vector("position", &position, dim)?, vector("velocity", &velocity, dim)?);
        let total = self.system.n_agents() + self.system.n_obstacles;
        let nbs = neighbors_of(dim, total, neighbor_indices, neighbor_positions, neighbor_velocities)?;
        let u = u_nominal.map(|u| vector("u_nominal", &u, dim)).transpose()?;
        let signal = self.leader_signal(self.leader_state(leader_position, leader_velocity)?);
        let leader = signal.and_then(|l| l.sensed_by(&self.system, i, &own));
        let out = self.control(i, &Perception { own, neighbors: &nbs, leader, t }, safety, u)?;
        Ok(AgentFilter::new(py, &out, dim))
    }

    /// The certificate (23) at one instant from ground truth: ln H and the
    /// margin d(ln H)/dt + κN under the controls `u` (obstacles at constant velocity).
    #[pyo3(signature = (positions, velocities, u, obstacle_positions = None, obstacle_velocities = None))]
    fn certificate<'py>(
        &self,
        positions: Matrix<'py>,
        velocities: Matrix<'py>,
        u: Matrix<'py>,
        obstacle_positions: Option<Matrix<'py>>,
        obstacle_velocities: Option<Matrix<'py>>,
    ) -> PyResult<Certificate> {
        let (n, dim) = (self.system.n_agents(), self.dim());
        let all = self.bodies(&positions, &velocities, obstacle_positions.as_ref(), obstacle_velocities.as_ref())?;
        let u = rows("u", &u, n, dim)?;
        let mut acc: Vec<Vec3> =
            (0..n).map(|i| self.system.agents[i].model.acceleration(&all[i].p, &all[i].q, &u[i])).collect();
        acc.resize(all.len(), Vec3::zeros());
        let c = certificate(&self.system, &all, &acc, &mut CertificateScratch::new(&self.system));
        Ok(Certificate::new(&c))
    }

    fn __repr__(&self) -> String {
        let from = self.scenario.as_ref().map_or_else(|| "parameters".to_owned(), |s| format!("scenario {:?}", s.name));
        format!(
            "Swarm(agents={}, obstacles={}, dim={}, from {from})",
            self.system.n_agents(),
            self.system.n_obstacles,
            self.dim()
        )
    }
}

/// A factor of H, named for Python.
pub fn factor_name(f: &FactorId) -> String {
    match f {
        FactorId::Individual { agent } => format!("h0[{agent}]"),
        FactorId::Collision { i, j } => format!("z1[{i},{j}]"),
        FactorId::Link { i, j } => format!("zbar1[{i},{j}]"),
    }
}
