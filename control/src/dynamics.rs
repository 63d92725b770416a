//! Agent dynamics of the second-order form (2):
//! `ṗ = q`, `q̇ = f̂(p, q) + ĝ(p, q) u`, with u ∈ R^n (m = n).

use crate::math::{Mat3, Vec3};

/// A second-order model: the drift f̂ and input gain ĝ of (2).
pub trait Dynamics {
    /// f̂_i(p, q) [m/s²].
    fn drift(&self, p: &Vec3, q: &Vec3) -> Vec3;
    /// ĝ_i(p, q), an n×n matrix.
    fn gain(&self, p: &Vec3, q: &Vec3) -> Mat3;
    /// q̇ = f̂ + ĝ u under the control u.
    fn acceleration(&self, p: &Vec3, q: &Vec3, u: &Vec3) -> Vec3 {
        self.drift(p, q) + self.gain(p, q) * u
    }
}

/// A user's model registered under its own `kind` (see the scenario
/// crate's registry): built once per distinct configuration and kept for
/// the process's life, so the spec stays `Copy`.
#[derive(Clone, Copy)]
pub struct CustomModel {
    /// Its `kind` and canonical parameters (equal keys: the same model).
    pub key: &'static str,
    /// f̂ and ĝ.
    pub dynamics: &'static (dyn Dynamics + Send + Sync),
}

impl std::fmt::Debug for CustomModel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "CustomModel({})", self.key)
    }
}

impl PartialEq for CustomModel {
    fn eq(&self, other: &Self) -> bool {
        self.key == other.key
    }
}

/// The models an agent may use; scenarios may mix them. The built-ins are
/// matched (static dispatch); a [`Model::Custom`] is called through its
/// trait object.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Model {
    /// The double integrator (41): f̂ = 0, ĝ = I.
    DoubleIntegrator,
    /// Quadratic drag with a speed-dependent input gain, a genuinely
    /// nonlinear model where f̂ ≠ 0 and ĝ depends on the state:
    ///
    /// ```text
    /// f̂(p, q) = −c_d ‖q‖ q                 (aerodynamic drag, c_d [1/m])
    /// ĝ(p, q) = g0 / (1 + β ‖q‖²) · I      (actuator authority fading with speed)
    /// ```
    ///
    /// Both are C¹ (‖q‖q is C¹ at q = 0), as (2) requires.
    QuadraticDrag(QuadraticDrag),
    /// A user's model under its own `kind`.
    Custom(CustomModel),
}

/// Parameters of [`Model::QuadraticDrag`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QuadraticDrag {
    /// Drag coefficient c_d [1/m] (≥ 0).
    pub drag: f64,
    /// Input gain at rest g0 (> 0).
    pub gain: f64,
    /// Gain fade β [s²/m²] (≥ 0): ĝ halves at ‖q‖ = 1/√β.
    pub gain_fade: f64,
}

impl Default for QuadraticDrag {
    fn default() -> Self {
        Self { drag: 0.2, gain: 1.0, gain_fade: 0.1 }
    }
}

impl Dynamics for Model {
    fn drift(&self, p: &Vec3, q: &Vec3) -> Vec3 {
        match self {
            Model::DoubleIntegrator => Vec3::zeros(),
            Model::QuadraticDrag(m) => -m.drag * q.norm() * q,
            Model::Custom(m) => m.dynamics.drift(p, q),
        }
    }

    fn gain(&self, p: &Vec3, q: &Vec3) -> Mat3 {
        match self {
            Model::DoubleIntegrator => Mat3::identity(),
            Model::QuadraticDrag(m) => Mat3::identity() * (m.gain / (1.0 + m.gain_fade * q.norm_squared())),
            Model::Custom(m) => m.dynamics.gain(p, q),
        }
    }

    fn acceleration(&self, p: &Vec3, q: &Vec3, u: &Vec3) -> Vec3 {
        match self {
            // Exactly u: no multiplication by an identity matrix on the hot path.
            Model::DoubleIntegrator => *u,
            Model::QuadraticDrag(_) => self.drift(p, q) + self.gain(p, q) * u,
            Model::Custom(m) => m.dynamics.acceleration(p, q, u),
        }
    }
}
