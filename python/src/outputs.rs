//! What the filter and the certificate return to Python: numpy arrays with
//! the units of `safeswarm_control::system::ControlOutput`.

use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use safeswarm_control::Vec3;
use safeswarm_control::system::ControlOutput;

use crate::arrays::{out_rows, out_vector};

/// One agent's control and diagnostics.
#[pyclass(module = "safeswarm", frozen, get_all)]
pub struct AgentFilter {
    /// u_i = û_i + δ_i (5) [m/s²], shape (dim,).
    pub u: Py<PyArray1<f64>>,
    /// û_i [m/s²].
    pub u_nominal: Py<PyArray1<f64>>,
    /// δ_i (21) [m/s²].
    pub delta: Py<PyArray1<f64>>,
    /// B_i (20).
    pub barrier: f64,
    /// a_i (22b).
    pub a: f64,
    /// b_i (22a).
    pub b: Py<PyArray1<f64>>,
    /// L_f B_i.
    pub lf_b: f64,
    /// c_i(x_i) (4).
    pub c: f64,
    /// h_i⁰ (17).
    pub h0: f64,
    /// Factors of B_i with non-zero gradient.
    pub active: u32,
    /// Some factor of B_i lies in the boundary set (15).
    pub in_boundary: bool,
    /// Some factor of B_i is ≤ 0 (outside C_ij).
    pub outside: bool,
    /// Preserved links whose partner is not sensed.
    pub lost_links: u32,
}

impl AgentFilter {
    /// From the control crate's output.
    pub fn new(py: Python<'_>, o: &ControlOutput, dim: usize) -> Self {
        Self {
            u: out_vector(py, &o.u, dim).unbind(),
            u_nominal: out_vector(py, &o.u_nominal, dim).unbind(),
            delta: out_vector(py, &o.delta, dim).unbind(),
            barrier: o.barrier,
            a: o.a,
            b: out_vector(py, &o.b, dim).unbind(),
            lf_b: o.lf_b,
            c: o.c,
            h0: o.h0,
            active: o.active,
            in_boundary: o.in_boundary,
            outside: o.outside,
            lost_links: o.lost_links,
        }
    }
}

#[pymethods]
impl AgentFilter {
    fn __repr__(&self, py: Python<'_>) -> String {
        format!("AgentFilter(u={}, delta={}, barrier={})", self.u.bind(py), self.delta.bind(py), self.barrier)
    }
}

/// Every agent's control at once: arrays with one row (or entry) per agent.
#[pyclass(module = "safeswarm", frozen, get_all)]
pub struct SwarmFilter {
    /// u (N, dim) [m/s²].
    pub u: Py<PyArray2<f64>>,
    /// û (N, dim) [m/s²].
    pub u_nominal: Py<PyArray2<f64>>,
    /// δ (N, dim) [m/s²].
    pub delta: Py<PyArray2<f64>>,
    /// B_i (N,).
    pub barrier: Py<PyArray1<f64>>,
    /// a_i (N,).
    pub a: Py<PyArray1<f64>>,
    /// b_i (N, dim).
    pub b: Py<PyArray2<f64>>,
    /// c_i (N,).
    pub c: Py<PyArray1<f64>>,
    /// h_i⁰ (N,).
    pub h0: Py<PyArray1<f64>>,
}

fn column<'py>(py: Python<'py>, outs: &[ControlOutput], f: impl Fn(&ControlOutput) -> f64) -> Py<PyArray1<f64>> {
    PyArray1::from_iter(py, outs.iter().map(f)).unbind()
}

fn matrix<'py>(
    py: Python<'py>,
    outs: &[ControlOutput],
    dim: usize,
    f: impl Fn(&ControlOutput) -> Vec3,
) -> Py<PyArray2<f64>> {
    let v: Vec<Vec3> = outs.iter().map(f).collect();
    out_rows(py, &v, dim).unbind()
}

impl SwarmFilter {
    /// From every agent's output, in index order.
    pub fn new(py: Python<'_>, outs: &[ControlOutput], dim: usize) -> Self {
        Self {
            u: matrix(py, outs, dim, |o| o.u),
            u_nominal: matrix(py, outs, dim, |o| o.u_nominal),
            delta: matrix(py, outs, dim, |o| o.delta),
            barrier: column(py, outs, |o| o.barrier),
            a: column(py, outs, |o| o.a),
            b: matrix(py, outs, dim, |o| o.b),
            c: column(py, outs, |o| o.c),
            h0: column(py, outs, |o| o.h0),
        }
    }
}

#[pymethods]
impl SwarmFilter {
    fn __repr__(&self, py: Python<'_>) -> String {
        format!("SwarmFilter(u={}, barrier={})", self.u.bind(py), self.barrier.bind(py))
    }
}

/// The certificate (23) at one instant.
#[pyclass(module = "safeswarm", frozen, get_all)]
pub struct Certificate {
    /// ln H, or None when some factor is ≤ 0 (outside the safe set).
    pub ln_h: Option<f64>,
    /// d(ln H)/dt [1/s], when ln H is defined.
    pub rate: Option<f64>,
    /// d(ln H)/dt + κN [1/s]: the certificate holds iff it is > 0.
    pub margin: Option<f64>,
    /// The first factor found ≤ 0 (e.g. "z1[0,3]"), if any.
    pub broken: Option<String>,
    /// Pairs with d < r0.
    pub near_pairs: usize,
}

impl Certificate {
    /// From the control crate's certificate.
    pub fn new(c: &safeswarm_control::certificate::Certificate) -> Self {
        Self {
            ln_h: c.ln_h,
            rate: c.rate,
            margin: c.margin,
            broken: c.broken.as_ref().map(crate::swarm::factor_name),
            near_pairs: c.near_pairs,
        }
    }
}

#[pymethods]
impl Certificate {
    fn __repr__(&self) -> String {
        format!("Certificate(ln_h={:?}, margin={:?}, broken={:?})", self.ln_h, self.margin, self.broken)
    }
}
