//! The safety mode a Python filter runs (docs/design.md §15, §21):
//! `mode="guarded"` (the default), `"paper"` or `"sampled"`, with the tick
//! and the braking deceleration the guarded mode needs.

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use safeswarm_control::sampled::{SafetyConfig, SafetyMode};

/// The safety config of `mode` with tick `dt` [s] and braking deceleration
/// `brake_accel` [m/s²]; a ValueError names the argument and its rule.
pub fn config(mode: &str, dt: f64, brake_accel: f64) -> PyResult<SafetyConfig> {
    let Some(mode) = SafetyMode::parse(mode) else {
        return Err(PyValueError::new_err(format!("mode = {mode:?}: must be \"guarded\", \"paper\" or \"sampled\"")));
    };
    for (name, v) in [("dt", dt), ("brake_accel", brake_accel)] {
        if !(v > 0.0 && v.is_finite()) {
            return Err(PyValueError::new_err(format!("{name} = {v}: must be finite and > 0")));
        }
    }
    Ok(SafetyConfig { mode, dt, brake_accel, ..SafetyConfig::default() })
}

/// An actuator bound `u_max` [m/s²], if given: finite and > 0.
pub fn bound(u_max: Option<f64>) -> PyResult<Option<f64>> {
    match u_max {
        Some(v) if !(v > 0.0 && v.is_finite()) => {
            Err(PyValueError::new_err(format!("u_max = {v}: must be finite and > 0")))
        }
        other => Ok(other),
    }
}
