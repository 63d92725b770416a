//! numpy arrays in and out: shapes checked against what the call needs, and
//! every entry finite ([`finite`], the one check of every entry point), with
//! errors that name the argument.

use numpy::ndarray::{Array1, Array2, ArrayView, Dimension};
use numpy::{AllowTypeChange, IntoPyArray, PyArray1, PyArray2, PyArrayLike1, PyArrayLike2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use safeswarm_control::{AgentState, Vec3};

use crate::FilterError;

/// A float array of any shape numpy can convert (lists, ints): (rows, dim).
pub type Matrix<'py> = PyArrayLike2<'py, f64, AllowTypeChange>;
/// A float vector numpy can convert: (dim,).
pub type Vector<'py> = PyArrayLike1<'py, f64, AllowTypeChange>;

/// Checks every entry of the array `name` is finite: else a `FilterError`
/// naming the array, the index of the first entry that is not and its
/// value (`obstacle_positions[1, 0] = NaN: must be finite`). No NaN or
/// infinity reaches the filter, where it would drop a body from sensing
/// (a distance NaN is never < R) instead of failing.
pub fn finite<D: Dimension>(name: &str, a: &ArrayView<'_, f64, D>) -> PyResult<()> {
    let Some((index, x)) = a.view().into_dyn().indexed_iter().find(|(_, x)| !x.is_finite()).map(|(i, &x)| (i, x))
    else {
        return Ok(());
    };
    let index: Vec<String> = index.slice().iter().map(ToString::to_string).collect();
    Err(FilterError::new_err(format!("{name}[{}] = {x}: must be finite", index.join(", "))))
}

/// The rows of `a` as vectors, checking its shape is (rows, dim) and every
/// entry finite.
pub fn rows(name: &str, a: &Matrix<'_>, rows: usize, dim: usize) -> PyResult<Vec<Vec3>> {
    let v = a.as_array();
    if v.shape() != [rows, dim] {
        return Err(PyValueError::new_err(format!(
            "{name}: shape {:?}, expected ({rows}, {dim}) (one row of {dim} coordinates per body)",
            v.shape()
        )));
    }
    finite(name, &v)?;
    Ok(v.rows().into_iter().map(|r| vec3(r.iter().copied())).collect())
}

/// `a` as one vector, checking its shape is (dim,) and every entry finite.
pub fn vector(name: &str, a: &Vector<'_>, dim: usize) -> PyResult<Vec3> {
    let v = a.as_array();
    if v.len() != dim {
        return Err(PyValueError::new_err(format!("{name}: length {}, expected {dim}", v.len())));
    }
    finite(name, &v)?;
    Ok(vec3(v.iter().copied()))
}

/// Positions and velocities of `n` bodies as states (both (n, dim)).
pub fn states(what: &str, p: &Matrix<'_>, q: &Matrix<'_>, n: usize, dim: usize) -> PyResult<Vec<AgentState>> {
    let ps = rows(&format!("{what}_positions"), p, n, dim)?;
    let qs = rows(&format!("{what}_velocities"), q, n, dim)?;
    Ok(ps.into_iter().zip(qs).map(|(p, q)| AgentState::new(p, q)).collect())
}

fn vec3(it: impl Iterator<Item = f64>) -> Vec3 {
    let mut v = Vec3::zeros();
    for (slot, x) in v.iter_mut().zip(it) {
        *slot = x;
    }
    v
}

/// The first `dim` components of `v` as a numpy vector.
pub fn out_vector<'py>(py: Python<'py>, v: &Vec3, dim: usize) -> Bound<'py, PyArray1<f64>> {
    Array1::from_iter(v.iter().take(dim).copied()).into_pyarray(py)
}

/// Vectors as an (n, dim) numpy array.
pub fn out_rows<'py>(py: Python<'py>, vs: &[Vec3], dim: usize) -> Bound<'py, PyArray2<f64>> {
    Array2::from_shape_fn((vs.len(), dim), |(i, k)| vs[i][k]).into_pyarray(py)
}
