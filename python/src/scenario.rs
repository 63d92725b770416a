//! `safeswarm.Scenario`: a scenario file loaded and validated by the same
//! code as `world run` (docs/scenario-format.md).

use std::path::PathBuf;

use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use safeswarm_control::nominal::Nominal;
use safeswarm_control::{AgentState, BarrierParams};
use safeswarm_scenario::Scenario;
use safeswarm_wire::messages::RunInfo;
use safeswarm_wire::run_info::scenario_of;

use crate::ScenarioError;
use crate::arrays::{out_rows, out_vector};
use crate::wire::from_bytes;

/// A position and a velocity as numpy vectors.
type StatePair<'py> = (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>);

/// A checked scenario.
#[pyclass(name = "Scenario", module = "safeswarm", frozen)]
pub struct PyScenario {
    /// The scenario itself.
    pub inner: Scenario,
}

/// The barrier parameters as a dict (names as in the scenario file).
pub fn params_dict<'py>(py: Python<'py>, p: &BarrierParams) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let items = [
        ("eps", p.eps),
        ("eps1", p.eps1),
        ("alpha", p.alpha),
        ("r", p.r),
        ("r0", p.r0),
        ("sensing_range", p.sensing_range),
        ("r1", p.r1),
        ("gamma", p.gamma),
        ("kappa", p.kappa),
    ];
    for (k, v) in items {
        d.set_item(k, v)?;
    }
    Ok(d)
}

fn agent_index(s: &Scenario, i: usize) -> PyResult<()> {
    let n = s.system.n_agents();
    if i < n {
        Ok(())
    } else {
        Err(pyo3::exceptions::PyIndexError::new_err(format!("agent {i}: the scenario has agents 0..{n}")))
    }
}

#[pymethods]
impl PyScenario {
    /// Reads and validates a scenario file.
    #[staticmethod]
    fn load(path: PathBuf) -> PyResult<Self> {
        Scenario::load(&path).map(|inner| Self { inner }).map_err(|e| ScenarioError::new_err(e.to_string()))
    }

    /// Rebuilds a run's scenario from its static data (the bytes of a
    /// `safeswarm.RunInfo.v1` sample), overrides applied and hash checked.
    #[staticmethod]
    fn from_run_info(info: &[u8]) -> PyResult<Self> {
        let info: RunInfo = from_bytes("run info", info)?;
        scenario_of(&info).map(|inner| Self { inner }).map_err(|e| ScenarioError::new_err(e.to_string()))
    }

    #[getter]
    fn name(&self) -> &str {
        &self.inner.name
    }

    #[getter]
    fn source(&self) -> PathBuf {
        self.inner.source.clone()
    }

    #[getter]
    fn n_agents(&self) -> usize {
        self.inner.system.n_agents()
    }

    #[getter]
    fn n_obstacles(&self) -> usize {
        self.inner.obstacles.len()
    }

    #[getter]
    fn dim(&self) -> usize {
        self.inner.dim()
    }

    #[getter]
    fn dt(&self) -> f64 {
        self.inner.dt
    }

    #[getter]
    fn duration(&self) -> f64 {
        self.inner.duration
    }

    #[getter]
    fn ticks(&self) -> u64 {
        self.inner.ticks()
    }

    #[getter]
    fn hash(&self) -> u64 {
        self.inner.hash()
    }

    #[getter]
    fn params<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        params_dict(py, &self.inner.system.params)
    }

    #[getter]
    fn initial_positions<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let v: Vec<_> = self.inner.initial.iter().map(|s| s.p).collect();
        out_rows(py, &v, self.inner.dim())
    }

    #[getter]
    fn initial_velocities<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let v: Vec<_> = self.inner.initial.iter().map(|s| s.q).collect();
        out_rows(py, &v, self.inner.dim())
    }

    /// The obstacles' positions and velocities at time `t` [s], each (N_o, dim).
    fn obstacles_at<'py>(&self, py: Python<'py>, t: f64) -> (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>) {
        let states: Vec<AgentState> = self.inner.obstacle_states(t).collect();
        let dim = self.inner.dim();
        let p: Vec<_> = states.iter().map(|s| s.p).collect();
        let q: Vec<_> = states.iter().map(|s| s.q).collect();
        (out_rows(py, &p, dim), out_rows(py, &q, dim))
    }

    /// The virtual leader's position and velocity at time `t` [s] (44), if any.
    fn leader_at<'py>(&self, py: Python<'py>, t: f64) -> Option<StatePair<'py>> {
        let x = self.inner.leader?.state_at(t);
        Some((out_vector(py, &x.p, self.inner.dim()), out_vector(py, &x.q, self.inner.dim())))
    }

    /// Agent i's nominal controller: a dict with `kind` ("swap",
    /// "flocking", "formation", or "custom" with its registry `key`) and its gains (and the swap's `target` [m]).
    fn nominal<'py>(&self, py: Python<'py>, i: usize) -> PyResult<Bound<'py, PyDict>> {
        agent_index(&self.inner, i)?;
        let d = PyDict::new(py);
        match self.inner.system.agents[i].nominal {
            Nominal::Swap { k1, k2, target } => {
                d.set_item("kind", "swap")?;
                d.set_item("k1", k1)?;
                d.set_item("k2", k2)?;
                d.set_item("target", out_vector(py, &target, self.inner.dim()))?;
            }
            Nominal::Flocking { consensus_gain, leader_gain } => {
                d.set_item("kind", "flocking")?;
                d.set_item("consensus_gain", consensus_gain)?;
                d.set_item("leader_gain", leader_gain)?;
            }
            Nominal::Formation { kp, kv, kd } => {
                d.set_item("kind", "formation")?;
                d.set_item("kp", kp)?;
                d.set_item("kv", kv)?;
                d.set_item("kd", kd)?;
            }
            Nominal::Custom(c) => {
                d.set_item("kind", "custom")?;
                d.set_item("key", c.key)?;
            }
        }
        Ok(d)
    }

    /// Agent i's swap target [m] (None unless it swaps).
    fn target<'py>(&self, py: Python<'py>, i: usize) -> PyResult<Option<Bound<'py, PyArray1<f64>>>> {
        agent_index(&self.inner, i)?;
        Ok(self.inner.targets[i].map(|t| out_vector(py, &t, self.inner.dim())))
    }

    fn __repr__(&self) -> String {
        format!(
            "Scenario(name={:?}, agents={}, obstacles={}, dim={}, dt={}, duration={})",
            self.inner.name,
            self.inner.system.n_agents(),
            self.inner.obstacles.len(),
            self.inner.dim(),
            self.inner.dt,
            self.inner.duration
        )
    }
}
