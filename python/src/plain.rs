//! `safeswarm.safety_filter`: the control crate's plain safety filter
//! (`safeswarm_control::filter::safety_filter`) for one agent, from arrays:
//! no scenario, no indices, no preserved links.

use numpy::PyArray1;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use safeswarm_control::dynamics::Model;
use safeswarm_control::filter::{FilterParams, safety_filter as plain_filter};
use safeswarm_control::guard::plain::{GuardedParams, guarded_filter};
use safeswarm_control::sampled::SafetyMode;
use safeswarm_control::{BarrierParams, Vec3};

use crate::FilterError;
use crate::arrays::{Matrix, Vector, finite, vector};
use crate::swarm::{checked_params, disc};

/// A row `[p, q]` of length 2·dim as `[p_x, p_y, p_z, q_x, q_y, q_z]`.
fn row(name: &str, v: &[f64], dim: usize) -> PyResult<[f64; 6]> {
    if v.len() != 2 * dim {
        return Err(PyValueError::new_err(format!("{name}: length {}, expected {} ([p, q])", v.len(), 2 * dim)));
    }
    let mut out = [0.0; 6];
    out[..dim].copy_from_slice(&v[..dim]);
    out[3..3 + dim].copy_from_slice(&v[dim..]);
    Ok(out)
}

/// The plain filter's arrays, checked (shapes, then every entry finite, as
/// every entry point checks them).
struct Inputs {
    dim: usize,
    /// Own `[p, q]`.
    own: [f64; 6],
    /// The sensed bodies' `[p, q]`.
    sensed: Vec<[f64; 6]>,
    /// û [m/s²].
    u_hat: Vec3,
}

fn inputs(own: &Vector<'_>, sensed: &Matrix<'_>, u_nominal: &Vector<'_>) -> PyResult<Inputs> {
    let (own, sensed) = (own.as_array(), sensed.as_array());
    let dim = own.len() / 2;
    if !(dim == 2 || dim == 3) {
        return Err(PyValueError::new_err(format!(
            "own: length {}, expected 4 or 6 ([p, q] in 2-D or 3-D)",
            own.len()
        )));
    }
    let own_row = row("own", &own.to_vec(), dim)?;
    let rows: Vec<[f64; 6]> = sensed
        .rows()
        .into_iter()
        .enumerate()
        .map(|(k, s)| row(&format!("sensed[{k}]"), &s.to_vec(), dim))
        .collect::<PyResult<_>>()?;
    finite("own", &own)?;
    finite("sensed", &sensed)?;
    let u_hat = vector("u_nominal", u_nominal, dim)?;
    Ok(Inputs { dim, own: own_row, sensed: rows, u_hat })
}

type Plain<'py> = (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>, f64, f64, Bound<'py, PyArray1<f64>>);

/// u = û + δ (5), δ, B (20), a (22b), b (22a) of one double integrator
/// from its own `[p, q]` and those of every body it senses within R (the
/// last `sensed_obstacles` rows obstacles): the guarded mode's u (the
/// default, docs/design.md §21), or with `mode="paper"` the paper's δ (21).
#[pyfunction]
#[pyo3(signature = (own, sensed, u_nominal, *, others, r = 0.3, r0 = 1.0, sensing_range = 2.0, gamma = 0.1,
                    kappa = 8.0, eps = 1.0, eps1 = 1.0, alpha = 1.0, disc_radius = None, mode = "guarded",
                    dt = 0.001, brake_accel = 5.0, u_max = None, sensed_obstacles = 0))]
#[allow(clippy::too_many_arguments)]
pub fn safety_filter<'py>(
    py: Python<'py>,
    own: Vector<'py>,
    sensed: Matrix<'py>,
    u_nominal: Vector<'py>,
    others: usize,
    r: f64,
    r0: f64,
    sensing_range: f64,
    gamma: f64,
    kappa: f64,
    eps: f64,
    eps1: f64,
    alpha: f64,
    disc_radius: Option<f64>,
    mode: &str,
    dt: f64,
    brake_accel: f64,
    u_max: Option<f64>,
    sensed_obstacles: usize,
) -> PyResult<Plain<'py>> {
    let Inputs { dim, own, sensed, u_hat } = inputs(&own, &sensed, &u_nominal)?;
    let r1 = 0.5 * (r + sensing_range);
    let barrier = checked_params(BarrierParams { eps, eps1, alpha, r, r0, sensing_range, r1, gamma, kappa })?;
    let safety = crate::mode::config(mode, dt, brake_accel)?;
    let constraint = disc(disc_radius)?;
    let f = match safety.mode {
        SafetyMode::Paper => {
            let params = FilterParams { barrier, constraint, model: Model::DoubleIntegrator, others };
            plain_filter(&params, &own, &sensed, u_hat.into())
        }
        SafetyMode::Guarded => {
            let Some(split) = sensed.len().checked_sub(sensed_obstacles) else {
                return Err(PyValueError::new_err(format!(
                    "sensed_obstacles = {sensed_obstacles}: more than the {} rows of sensed",
                    sensed.len()
                )));
            };
            let u_max = crate::mode::bound(u_max)?;
            let params = GuardedParams { barrier, constraint, dt, brake_accel, u_max, others };
            guarded_filter(&params, &own, &sensed[..split], &sensed[split..], u_hat.into())
                .map_err(|e| FilterError::new_err(e.to_string()))?
        }
        SafetyMode::Sampled => {
            return Err(PyValueError::new_err(
                "mode = \"sampled\": the plain filter is \"guarded\" or \"paper\" (Swarm runs every mode)",
            ));
        }
    };
    if !f.u.iter().all(|v| v.is_finite()) {
        return Err(FilterError::new_err(format!("non-finite control (B = {}, a = {})", f.barrier, f.a)));
    }
    let vec = |v: [f64; 3]| PyArray1::from_slice(py, &v[..dim]);
    Ok((vec(f.u), vec(f.delta), f.barrier, f.a, vec(f.b)))
}
