//! The agents' wire for Python (docs/runtime.md §3, §4): the layout of every
//! message as Rust lays it out (so the ctypes mirror can be checked against
//! it), the per-run MAC of commands and sensing samples, a run's iceoryx2
//! namespace and service names, and the wire's enumerations.

use std::mem::{align_of, offset_of, size_of};

use iceoryx2::prelude::ZeroCopySend;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use safeswarm_scenario::capacity::MAX_NEIGHBORS;
use safeswarm_wire::RunName;
use safeswarm_wire::auth::{KEY_LEN, Key};
use safeswarm_wire::messages::{
    Body, Command, CommandStatus, RunInfo, Sensed, Sensing, SensingKind, TruthEntry, TruthHeader,
};
use safeswarm_wire::plain::{self, Plain};

/// A wire message read from the bytes Python holds (exactly its size).
pub fn from_bytes<T: Plain>(what: &str, bytes: &[u8]) -> PyResult<T> {
    plain::from_bytes(bytes)
        .ok_or_else(|| PyValueError::new_err(format!("{what}: {} bytes, expected {}", bytes.len(), size_of::<T>())))
}

fn key_of(key: &[u8]) -> PyResult<Key> {
    let bytes: [u8; KEY_LEN] =
        key.try_into().map_err(|_| PyValueError::new_err(format!("key: {} bytes, expected {KEY_LEN}", key.len())))?;
    Ok(Key::from_bytes(bytes))
}

/// The MAC a command sealed with `key` carries: (h1, h2) of its `mac` field.
#[pyfunction]
fn command_mac(key: &[u8], command: &[u8]) -> PyResult<(u64, u64)> {
    let m = key_of(key)?.mac(&from_bytes::<Command>("command", command)?);
    Ok((m[0], m[1]))
}

/// The MAC the world seals a sensing sample with under `key`: (h1, h2).
#[pyfunction]
fn sensing_mac(key: &[u8], sensing: &[u8]) -> PyResult<(u64, u64)> {
    let m = key_of(key)?.sensing_mac(&from_bytes::<Sensing>("sensing", sensing)?);
    Ok((m[0], m[1]))
}

/// Whether a sensing sample was sealed with `key` and not altered since.
#[pyfunction]
fn sensing_is_sealed(key: &[u8], sensing: &[u8]) -> PyResult<bool> {
    Ok(key_of(key)?.sealed_sensing(&from_bytes::<Sensing>("sensing", sensing)?))
}

fn run_name(name: &str) -> PyResult<RunName> {
    RunName::new(name).map_err(|e| PyValueError::new_err(e.to_string()))
}

/// A run's iceoryx2 namespace: (shared-memory prefix, root directory). The
/// user's root directory is created (mode 0700) and checked.
#[pyfunction]
fn run_namespace(name: &str) -> PyResult<(String, String)> {
    let run = run_name(name)?;
    let root = run.root_dir().map_err(|e| PyValueError::new_err(e.to_string()))?;
    let root =
        root.into_os_string().into_string().map_err(|r| PyValueError::new_err(format!("root {r:?}: not UTF-8")))?;
    Ok((run.shm_prefix(), root))
}

/// The full name of service `service` of run `name` (`safeswarm/<run>/<service>`).
#[pyfunction]
fn service_name(name: &str, service: &str) -> PyResult<String> {
    Ok(run_name(name)?.service(service))
}

/// Leaves run `name` as a Rust agent does when it exits: if no world holds
/// the run and no process of it is alive, removes the run's files. Call
/// after dropping every iceoryx2 object. Returns whether it removed them.
#[pyfunction]
fn leave(name: &str) -> PyResult<bool> {
    Ok(safeswarm_wire::naming::leave(&run_name(name)?))
}

/// The files run `name` has left in /dev/shm and its root directory
/// (empty once every process of the run has left).
#[pyfunction]
fn leftovers(name: &str) -> PyResult<Vec<String>> {
    let (shm, root) = safeswarm_wire::naming::namespace_files(&run_name(name)?);
    let mut v: Vec<String> = shm.iter().map(|p| p.to_string_lossy().into_owned()).collect();
    v.extend(root.filter(|r| r.exists()).map(|r| r.to_string_lossy().into_owned()));
    Ok(v)
}

/// One message's type name, size, alignment and field offsets [bytes].
fn layout<'py, T: ZeroCopySend>(py: Python<'py>, offsets: &[(&str, usize)]) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    // SAFETY: calling `type_name` reads a static string; its contract (every
    // type that uses this name has this layout) is what this dictionary lets
    // Python check: the name travels with T's size, alignment and offsets,
    // and python/tests/test_wire.py asserts its ctypes mirror matches them.
    d.set_item("type_name", unsafe { <T as ZeroCopySend>::type_name() })?;
    d.set_item("size", size_of::<T>())?;
    d.set_item("align", align_of::<T>())?;
    let o = PyDict::new(py);
    for (k, v) in offsets {
        o.set_item(k, v)?;
    }
    d.set_item("offsets", o)?;
    Ok(d)
}

macro_rules! offsets {
    ($t:ty { $($f:ident),* }) => { &[$((stringify!($f), offset_of!($t, $f))),*] };
}

/// The Rust layout of every wire message, by Rust type name.
#[pyfunction]
fn layouts(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("Body", layout::<Body>(py, offsets!(Body { p, q }))?)?;
    d.set_item("Sensed", layout::<Sensed>(py, offsets!(Sensed { index, reserved, body }))?)?;
    let sensing =
        offsets!(Sensing { tick, hash, sent_ns, kind, n_neighbors, has_leader, reserved, own, leader, neighbors, mac });
    d.set_item("Sensing", layout::<Sensing>(py, sensing)?)?;
    d.set_item("Command", layout::<Command>(py, COMMAND_OFFSETS)?)?;
    d.set_item("RunInfo", layout::<RunInfo>(py, RUN_INFO_OFFSETS)?)?;
    d.set_item("TruthHeader", layout::<TruthHeader>(py, TRUTH_HEADER_OFFSETS)?)?;
    let entry = offsets!(TruthEntry { body, u, u_nominal, barrier, flags, misses, active, reserved });
    d.set_item("TruthEntry", layout::<TruthEntry>(py, entry)?)?;
    Ok(d)
}

/// [`Command`]'s field offsets [bytes].
const COMMAND_OFFSETS: &[(&str, usize)] = offsets!(Command {
    tick,
    hash,
    received_ns,
    sent_ns,
    compute_ns,
    status,
    active,
    pid,
    lost_links,
    u,
    u_nominal,
    delta,
    barrier,
    a,
    b,
    c,
    h0,
    mac
});

/// [`RunInfo`]'s field offsets [bytes].
const RUN_INFO_OFFSETS: &[(&str, usize)] = offsets!(RunInfo {
    hash,
    world_pid,
    n_agents,
    n_obstacles,
    mode,
    safety,
    agents_override,
    duration,
    dt,
    rate_hz,
    delay_us,
    jitter_us,
    jitter,
    path_len,
    seed,
    path
});

/// [`TruthHeader`]'s field offsets [bytes].
const TRUTH_HEADER_OFFSETS: &[(&str, usize)] =
    offsets!(TruthHeader { tick, t, hash, sent_ns, round_trip_ns, kind, n_agents, n_obstacles, has_leader, leader });

fn constants(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    let status = PyDict::new(py);
    for s in [
        CommandStatus::Ok,
        CommandStatus::Hello,
        CommandStatus::ControlError,
        CommandStatus::Rejected,
        CommandStatus::Echo,
    ] {
        status.set_item(format!("{s:?}"), s as u32)?;
    }
    m.add("COMMAND_STATUS", status)?;
    let kind = PyDict::new(py);
    for k in [SensingKind::Tick, SensingKind::Stop, SensingKind::Echo] {
        kind.set_item(format!("{k:?}"), k as u32)?;
    }
    m.add("SENSING_KIND", kind)?;
    m.add("MAX_NEIGHBORS", MAX_NEIGHBORS)?;
    m.add("KEY_LEN", KEY_LEN)?;
    m.add("PATH_CAPACITY", safeswarm_wire::messages::PATH_CAPACITY)?;
    m.add("SENSING_BUFFER", safeswarm_wire::services::SENSING_BUFFER)?;
    m.add("COMMAND_BUFFER", safeswarm_wire::services::COMMAND_BUFFER)?;
    m.add("SENSING_LISTENERS", safeswarm_wire::services::SENSING_LISTENERS)?;
    m.add("COMMAND_LISTENERS", safeswarm_wire::services::COMMAND_LISTENERS)?;
    Ok(())
}

/// Adds the wire's functions and constants to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(command_mac, m)?)?;
    m.add_function(wrap_pyfunction!(sensing_mac, m)?)?;
    m.add_function(wrap_pyfunction!(sensing_is_sealed, m)?)?;
    m.add_function(wrap_pyfunction!(run_namespace, m)?)?;
    m.add_function(wrap_pyfunction!(service_name, m)?)?;
    m.add_function(wrap_pyfunction!(leave, m)?)?;
    m.add_function(wrap_pyfunction!(leftovers, m)?)?;
    m.add_function(wrap_pyfunction!(layouts, m)?)?;
    constants(m)
}
