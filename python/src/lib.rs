//! `safeswarm._native`: safeswarm's `control` crate for Python (PyO3).
//!
//! Nothing here re-implements the math: every figure comes from
//! `safeswarm_control` (the safety filter u_i = û_i + δ_i (5), (21), the
//! certificate (23)) and `safeswarm_wire` (scenarios, the agents' wire
//! and its MAC), the same code the world, the agents and the verifier run.
//! The Python package `safeswarm` re-exports it; its `.pyi` stub documents
//! every function with units.

use pyo3::prelude::*;

mod arrays;
mod env_core;
mod env_obs;
mod env_step;
mod mode;
mod outputs;
mod plain;
mod realtime;
mod scenario;
mod swarm;
mod wire;

pyo3::create_exception!(
    safeswarm,
    ScenarioError,
    pyo3::exceptions::PyValueError,
    "A scenario file (or a run's static data) does not load: the message names the file, the field and the rule."
);

pyo3::create_exception!(
    safeswarm,
    FilterError,
    pyo3::exceptions::PyValueError,
    "The safety filter could not compute a control: a non-finite entry of an array argument (the message names the argument and the index) or a non-finite control (it names the agent)."
);

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("ScenarioError", m.py().get_type::<ScenarioError>())?;
    m.add("FilterError", m.py().get_type::<FilterError>())?;
    m.add_class::<scenario::PyScenario>()?;
    m.add_class::<swarm::Swarm>()?;
    m.add_class::<swarm::AgentFilter>()?;
    m.add_class::<swarm::SwarmFilter>()?;
    m.add_class::<swarm::Certificate>()?;
    m.add_class::<env_core::EnvCore>()?;
    m.add_class::<env_core::EnvStep>()?;
    m.add_function(wrap_pyfunction!(plain::safety_filter, m)?)?;
    realtime::register(m)?;
    wire::register(m)
}
