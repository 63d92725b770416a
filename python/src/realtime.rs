//! Real time for an agent written in Python (`world stress --rt` starts
//! every agent with `--rt --rt-cpus LIST`): the world's own agent's request
//! (`safeswarm_os::rt::request` at `AGENT_PRIORITY`), so its rules (the
//! CPUs, then locked memory, then `SCHED_FIFO`) and its refusals are defined
//! once, in os/src/rt.rs.

use pyo3::prelude::*;
use safeswarm_os::rt;

/// Asks, for the calling process, for `cpus` (none: unchanged), locked
/// memory and `SCHED_FIFO` at the agents' priority; one line per refusal
/// (the request also tries the program's code on 2 MiB pages: an
/// interpreter is not linked for them, and that refusal is not reported).
#[pyfunction]
fn request_real_time(cpus: Vec<usize>) -> Vec<String> {
    rt::request(rt::AGENT_PRIORITY, &cpus).refused
}

/// Adds the functions and `AGENT_PRIORITY` to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("AGENT_PRIORITY", rt::AGENT_PRIORITY)?;
    m.add_function(wrap_pyfunction!(request_real_time, m)?)
}
