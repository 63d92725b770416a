//! Math types, named once.

/// A vector in R^3; planar systems keep the third component at exactly 0.
pub type Vec3 = nalgebra::Vector3<f64>;
/// A 3x3 matrix (the input gain ĝ_i of (2), with m = n).
pub type Mat3 = nalgebra::Matrix3<f64>;

/// The state x_i = col(p_i, q_i) of one agent or obstacle, eq. (2).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct AgentState {
    /// Position p_i [m].
    pub p: Vec3,
    /// Velocity q_i [m/s].
    pub q: Vec3,
}

impl AgentState {
    /// A state from position and velocity.
    #[must_use]
    pub fn new(p: Vec3, q: Vec3) -> Self {
        Self { p, q }
    }

    /// True when every component is finite.
    #[must_use]
    pub fn is_finite(&self) -> bool {
        self.p.iter().chain(self.q.iter()).all(|v| v.is_finite())
    }
}

/// Builds a [`Vec3`] from a slice of length 2 or 3 (a planar vector gets z = 0).
/// Returns `None` for any other length.
#[must_use]
pub fn vec3_from_slice(v: &[f64]) -> Option<Vec3> {
    match v {
        [x, y] => Some(Vec3::new(*x, *y, 0.0)),
        [x, y, z] => Some(Vec3::new(*x, *y, *z)),
        _ => None,
    }
}

/// The first `dim` components of `v`, as a `Vec<f64>` for output.
#[must_use]
pub fn vec3_to_vec(v: &Vec3, dim: usize) -> Vec<f64> {
    v.iter().take(dim).copied().collect()
}
