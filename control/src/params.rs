//! The design parameters of the safety controller, one struct.

/// Parameters of (15)–(22) and of connectivity preservation (45).
///
/// Defaults are the paper's §5.1 values (swap experiment).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BarrierParams {
    /// ε of (17): scale of the individual constraint, h⁰ = χ(c/ε) (default 1).
    pub eps: f64,
    /// ε1 of (15),(18): height of χ and width of the boundary set (default 1).
    pub eps1: f64,
    /// α of α_z¹(τ) = α τ in (19b) (default 1, the paper's choice).
    pub alpha: f64,
    /// r of (4): minimum collision distance [m] (default 0.3).
    pub r: f64,
    /// r0 of (19a): collision factors are constant for d ≥ r0 [m] (default 1).
    pub r0: f64,
    /// R: sensing range [m]; j ∈ N_i(t) iff d_ij < R (default 2).
    pub sensing_range: f64,
    /// r1 of (45): preserved-link factors are constant for d ≤ r1 [m]
    /// (default 2.5; only used with connectivity preservation).
    pub r1: f64,
    /// γ of (21): gain of the safety controller (default 0.1).
    pub gamma: f64,
    /// κ of (16),(22b): decay rate of the barrier condition [1/s] (default 8).
    pub kappa: f64,
}

impl Default for BarrierParams {
    fn default() -> Self {
        Self { eps: 1.0, eps1: 1.0, alpha: 1.0, r: 0.3, r0: 1.0, sensing_range: 2.0, r1: 2.5, gamma: 0.1, kappa: 8.0 }
    }
}

impl BarrierParams {
    /// α_z¹(ε1) = α ε1: the value of every collision factor z¹ outside r0 (§3.2).
    #[must_use]
    pub fn far_factor(&self) -> f64 {
        self.alpha * self.eps1
    }

    /// D = r0² − r², the denominator of s_ij in (19a).
    #[must_use]
    pub fn collision_denominator(&self) -> f64 {
        self.r0 * self.r0 - self.r * self.r
    }

    /// D̄ = R² − r1², the denominator of the preserved-link argument in (45).
    #[must_use]
    pub fn link_denominator(&self) -> f64 {
        self.sensing_range * self.sensing_range - self.r1 * self.r1
    }
}
