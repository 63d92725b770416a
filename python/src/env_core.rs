//! `safeswarm.EnvCore`: the stepping core of `safeswarm.env`
//! (docs/learning.md): one call steps every agent of one environment, or of
//! E environments at once (arrays with a leading E axis, stepped on rayon's
//! threads with the GIL released), numpy in and out.

use std::path::{Path, PathBuf};

use numpy::ndarray::{ArrayD, IxDyn};
use numpy::{AllowTypeChange, IntoPyArray, PyArrayDyn, PyArrayLikeDyn};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use rayon::prelude::*;
use safeswarm_control::sampled::SafetyMode;
use safeswarm_scenario::Scenario;
use safeswarm_scenario::capacity::MAX_NEIGHBORS;

use crate::arrays::finite;
use crate::env_obs::Observer;
use crate::env_step::{Core, StepOut, bodies, goals, grid_of, judge, step};
use crate::{FilterError, ScenarioError};

/// A float array of any shape numpy can convert.
type Any<'py> = PyArrayLikeDyn<'py, f64, AllowTypeChange>;
/// Observations and collision flags (`EnvCore.observe`).
type Observed = (Py<PyArrayDyn<f64>>, Py<PyArrayDyn<bool>>);
/// Positions and velocities (`EnvCore.initial`).
type States = (Py<PyArrayDyn<f64>>, Py<PyArrayDyn<f64>>);

/// The stepping core of one scenario's learning environments.
#[pyclass(module = "safeswarm", frozen)]
pub struct EnvCore {
    core: Core,
    safety_name: String,
}

/// What one step gave, one row per agent (leading E axis when batched).
#[pyclass(module = "safeswarm", frozen, get_all)]
pub struct EnvStep {
    /// Next positions (…, N, dim) [m].
    pub positions: Py<PyArrayDyn<f64>>,
    /// Next velocities (…, N, dim) [m/s].
    pub velocities: Py<PyArrayDyn<f64>>,
    /// Next observations (…, N, obs_dim).
    pub observations: Py<PyArrayDyn<f64>>,
    /// ‖u_i − û_i‖ [m/s²] (…, N): what the shield (and u_max) changed.
    pub delta_norm: Py<PyArrayDyn<f64>>,
    /// B_i (20) at the sample (…, N).
    pub barrier: Py<PyArrayDyn<f64>>,
    /// Another body at d < r after the step (…, N).
    pub collision: Py<PyArrayDyn<bool>>,
    /// c_i < 0 after the step (…, N).
    pub constraint_breach: Py<PyArrayDyn<bool>>,
}

/// An array's entries, checking its shape is (rows, dim) or (E, rows, dim):
/// the batch size E (None without the leading axis) and the entries.
fn batch(name: &str, a: &Any<'_>, rows: usize, dim: usize) -> PyResult<(Option<usize>, Vec<f64>)> {
    let v = a.as_array();
    let e = match v.shape() {
        [r, d] if (*r, *d) == (rows, dim) => None,
        [e, r, d] if (*r, *d) == (rows, dim) && *e > 0 => Some(*e),
        s => {
            return Err(PyValueError::new_err(format!(
                "{name}: shape {s:?}, expected ({rows}, {dim}) or (E, {rows}, {dim}) with E ≥ 1"
            )));
        }
    };
    finite(name, &v)?;
    Ok((e, v.iter().copied().collect()))
}

/// The times of E environments: one t for all, or one per environment.
fn times(t: &Any<'_>, e: usize) -> PyResult<Vec<f64>> {
    let v = t.as_array();
    finite("t", &v)?;
    match v.len() {
        1 => Ok(vec![v.iter().copied().next().unwrap_or(0.0); e]),
        len if len == e && v.ndim() == 1 => Ok(v.iter().copied().collect()),
        _ => Err(PyValueError::new_err(format!("t: shape {:?}, expected () or ({e},)", v.shape()))),
    }
}

/// The entries `v` as an array of shape (lead…, tail…).
fn out<T: numpy::Element>(
    py: Python<'_>,
    lead: Option<usize>,
    tail: &[usize],
    v: Vec<T>,
) -> PyResult<Py<PyArrayDyn<T>>> {
    let shape: Vec<usize> = lead.into_iter().chain(tail.iter().copied()).collect();
    ArrayD::from_shape_vec(IxDyn(&shape), v)
        .map(|a| a.into_pyarray(py).unbind())
        .map_err(|e| PyValueError::new_err(format!("an output of shape {shape:?}: {e}")))
}

fn concat<T: Copy>(outs: &[StepOut], f: impl Fn(&StepOut) -> &[T]) -> Vec<T> {
    outs.iter().flat_map(|o| f(o).iter().copied()).collect()
}

impl EnvCore {
    fn shape(&self) -> (usize, usize) {
        (self.core.scenario.system.n_agents(), self.core.scenario.dim())
    }

    fn result(&self, py: Python<'_>, lead: Option<usize>, outs: &[StepOut]) -> PyResult<EnvStep> {
        let (n, dim) = self.shape();
        let w = self.core.observer.obs_dim();
        Ok(EnvStep {
            positions: out(py, lead, &[n, dim], concat(outs, |o| &o.p))?,
            velocities: out(py, lead, &[n, dim], concat(outs, |o| &o.q))?,
            observations: out(py, lead, &[n, w], concat(outs, |o| &o.obs))?,
            delta_norm: out(py, lead, &[n], concat(outs, |o| &o.delta_norm))?,
            barrier: out(py, lead, &[n], concat(outs, |o| &o.barrier))?,
            collision: out(py, lead, &[n], concat(outs, |o| &o.collision))?,
            constraint_breach: out(py, lead, &[n], concat(outs, |o| &o.breach))?,
        })
    }
}

/// The scenario file, scaled to `n_agents` when given (as `world stress --agents N`).
fn load(path: &Path, n_agents: Option<usize>, dt: Option<f64>) -> PyResult<Scenario> {
    let s = match n_agents {
        Some(n) => Scenario::load_scaled(path, n),
        None => Scenario::load(path),
    };
    s.and_then(|s| s.with_timing(None, dt)).map_err(|e| ScenarioError::new_err(e.to_string()))
}

/// The learned agents as a mask (default: every agent).
fn mask(learned: Option<Vec<usize>>, n: usize) -> PyResult<Vec<bool>> {
    let Some(learned) = learned else { return Ok(vec![true; n]) };
    let mut m = vec![false; n];
    for i in learned {
        *m.get_mut(i).ok_or_else(|| PyValueError::new_err(format!("learned: agent {i} is not one of 0..{n}")))? = true;
    }
    Ok(m)
}

/// The safety mode of `safety`: a scenario mode, or "none" (no filter).
fn mode(scenario: Scenario, safety: &str) -> PyResult<(Scenario, bool)> {
    if safety == "none" {
        return Ok((scenario, false));
    }
    let Some(m) = SafetyMode::parse(safety) else {
        return Err(PyValueError::new_err(format!(
            "safety = {safety:?}: must be \"guarded\", \"paper\", \"sampled\" or \"none\""
        )));
    };
    let bodies = scenario.system.n_agents() + scenario.obstacles.len();
    if m == SafetyMode::Guarded && bodies > MAX_NEIGHBORS + 1 {
        return Err(PyValueError::new_err(format!(
            "safety = \"guarded\": {bodies} bodies, at most {} (the guard needs every body within R sensed; \
             a sensing sample holds {MAX_NEIGHBORS})",
            MAX_NEIGHBORS + 1
        )));
    }
    let max_dt = safeswarm_control::guard::invariant::MAX_DT;
    if m == SafetyMode::Guarded && !(scenario.dt <= max_dt) {
        return Err(PyValueError::new_err(format!(
            "dt = {}: the guarded mode holds for dt ≤ {max_dt} s (docs/design.md §21 (A1))",
            scenario.dt
        )));
    }
    Ok((scenario.with_safety_mode(Some(m)), true))
}

#[pymethods]
impl EnvCore {
    /// The core of `scenario` (a file), scaled to `n_agents` if given, with
    /// tick `dt` [s] (default the scenario's), safety mode `safety`, k
    /// sensed bodies per observation and the `learned` agents (default all;
    /// the others run the scenario's nominal controller).
    #[new]
    #[pyo3(signature = (scenario, n_agents = None, safety = "guarded", dt = None, k = 8, learned = None))]
    fn new(
        scenario: PathBuf,
        n_agents: Option<usize>,
        safety: &str,
        dt: Option<f64>,
        k: usize,
        learned: Option<Vec<usize>>,
    ) -> PyResult<Self> {
        let (sc, filtered) = mode(load(&scenario, n_agents, dt)?, safety)?;
        if !(1..=MAX_NEIGHBORS).contains(&k) {
            return Err(PyValueError::new_err(format!("k = {k}: must be in 1..={MAX_NEIGHBORS}")));
        }
        let learned = mask(learned, sc.system.n_agents())?;
        let observer = Observer { k, dim: sc.dim() };
        let core = Core { scenario: sc, safety: filtered, learned, observer };
        Ok(Self { core, safety_name: safety.to_owned() })
    }

    #[getter]
    fn n_agents(&self) -> usize {
        self.shape().0
    }

    #[getter]
    fn dim(&self) -> usize {
        self.shape().1
    }

    #[getter]
    fn dt(&self) -> f64 {
        self.core.scenario.dt
    }

    #[getter]
    fn obs_dim(&self) -> usize {
        self.core.observer.obs_dim()
    }

    #[getter]
    fn safety(&self) -> &str {
        &self.safety_name
    }

    #[getter]
    fn name(&self) -> &str {
        &self.core.scenario.name
    }

    #[getter]
    fn r(&self) -> f64 {
        self.core.scenario.system.params.r
    }

    #[getter]
    fn sensing_range(&self) -> f64 {
        self.core.scenario.system.params.sensing_range
    }

    /// Some agent's goal is the moving leader (else goals are fixed).
    #[getter]
    fn goals_move(&self) -> bool {
        let sc = &self.core.scenario;
        sc.leader.is_some() && sc.targets.iter().any(Option::is_none)
    }

    /// Per agent: its actuator bound u_max [m/s²], or None.
    #[getter]
    fn u_max(&self) -> Vec<Option<f64>> {
        self.core.scenario.u_max.clone()
    }

    /// The scenario's initial positions and velocities, each (N, dim).
    fn initial(&self, py: Python<'_>) -> PyResult<States> {
        let (n, dim) = self.shape();
        let rows = |f: fn(&safeswarm_control::AgentState) -> safeswarm_control::Vec3| {
            self.core.scenario.initial.iter().flat_map(|s| f(s).as_slice()[..dim].to_vec()).collect::<Vec<f64>>()
        };
        Ok((out(py, None, &[n, dim], rows(|s| s.p))?, out(py, None, &[n, dim], rows(|s| s.q))?))
    }

    /// Every agent's goal at time t [s], (N, dim) [m].
    fn goals(&self, py: Python<'_>, t: f64) -> PyResult<Py<PyArrayDyn<f64>>> {
        let (n, dim) = self.shape();
        let mut v = vec![0.0; n * dim];
        goals(&self.core.scenario, t, &mut v);
        out(py, None, &[n, dim], v)
    }

    /// The obstacles' positions at time t [s], (N_o, dim) [m].
    fn obstacles_at(&self, py: Python<'_>, t: f64) -> PyResult<Py<PyArrayDyn<f64>>> {
        let dim = self.shape().1;
        let v: Vec<f64> = self.core.scenario.obstacle_states(t).flat_map(|s| s.p.as_slice()[..dim].to_vec()).collect();
        out(py, None, &[v.len() / dim, dim], v)
    }

    /// Observations and collision flags at the states given, without a step
    /// (a reset): `(observations, collision)`, shapes as [`EnvCore::step`]'s.
    fn observe<'py>(
        &self,
        py: Python<'py>,
        positions: Any<'py>,
        velocities: Any<'py>,
        t: Any<'py>,
    ) -> PyResult<Observed> {
        let (n, dim) = self.shape();
        let (lead, p) = batch("positions", &positions, n, dim)?;
        let (lq, q) = batch("velocities", &velocities, n, dim)?;
        if lq != lead {
            return Err(PyValueError::new_err("positions, velocities: the same leading shape each"));
        }
        let e = lead.unwrap_or(1);
        let ts = times(&t, e)?;
        let (w, sc) = (self.core.observer.obs_dim(), &self.core.scenario);
        let (mut obs, mut hit) = (vec![0.0; e * n * w], vec![false; e * n]);
        let mut breach = vec![false; n];
        for k in 0..e {
            let all = bodies(sc, &p[k * n * dim..], &q[k * n * dim..], ts[k]);
            let grid = grid_of(sc, &all);
            self.core.observer.observe(sc, &all, &grid, ts[k], &mut obs[k * n * w..(k + 1) * n * w]);
            judge(sc, &all, &grid, (&mut hit[k * n..(k + 1) * n], &mut breach));
        }
        Ok((out(py, lead, &[n, w], obs)?, out(py, lead, &[n], hit)?))
    }

    /// One step of every agent: `actions` are the learned agents' û
    /// [m/s²] (rows of the others ignored), states at time `t` [s] (one
    /// for all, or one per environment). Shapes (N, dim), or (E, N, dim)
    /// for E environments stepped at once.
    fn step<'py>(
        &self,
        py: Python<'py>,
        positions: Any<'py>,
        velocities: Any<'py>,
        actions: Any<'py>,
        t: Any<'py>,
    ) -> PyResult<EnvStep> {
        let (n, dim) = self.shape();
        let (lead, p) = batch("positions", &positions, n, dim)?;
        let (lq, q) = batch("velocities", &velocities, n, dim)?;
        let (la, a) = batch("actions", &actions, n, dim)?;
        if lq != lead || la != lead {
            return Err(PyValueError::new_err("positions, velocities, actions: the same leading shape each"));
        }
        let e = lead.unwrap_or(1);
        let ts = times(&t, e)?;
        let m = n * dim;
        let one = |k: usize| {
            step(&self.core, k, (&p[k * m..(k + 1) * m], &q[k * m..(k + 1) * m], &a[k * m..(k + 1) * m]), ts[k])
        };
        let outs: Result<Vec<StepOut>, _> =
            if e == 1 { (0..1).map(one).collect() } else { py.detach(|| (0..e).into_par_iter().map(one).collect()) };
        let outs = outs.map_err(|err| FilterError::new_err(err.to_string()))?;
        self.result(py, lead, &outs)
    }

    fn __repr__(&self) -> String {
        let (n, dim) = self.shape();
        format!(
            "EnvCore(scenario={:?}, agents={n}, dim={dim}, safety={:?}, dt={})",
            self.core.scenario.name, self.safety_name, self.core.scenario.dt
        )
    }
}
