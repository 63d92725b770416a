//! The local barrier B_i of (20) (× the preserved links of §5.2) and its
//! gradient with respect to agent i's own state, by the forward product rule:
//! no division, so a zero factor (the edge of the safe set) is exact too.

use crate::factor::Factor;
use crate::math::Vec3;

/// B_i and ∂B_i/∂x_i, accumulated factor by factor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LocalBarrier {
    /// B_i.
    pub value: f64,
    /// ∂B_i/∂p_i.
    pub d_dp: Vec3,
    /// ∂B_i/∂q_i.
    pub d_dq: Vec3,
    /// True when some factor lies in the boundary set C^b (15): 0 < level < ε1.
    pub in_boundary: bool,
    /// True when some factor is ≤ 0: the state is outside C_ij.
    pub outside: bool,
    /// Number of factors with a non-zero gradient (the "active" neighbours).
    pub active: u32,
    /// The smallest level or value of any factor multiplied in one by one
    /// (the far factors α ε1 > 0, put in as one power, are left out; +∞
    /// for none; NaN if some factor is NaN): how deep outside C_ij the
    /// state is when it is negative (sampled mode's (S15), docs/design.md §20).
    pub least: f64,
}

/// `least` ← min(`least`, x), where a NaN wins and stays: not `f64::min`,
/// which skips a NaN, so a NaN factor would look like a good one.
#[inline]
pub(crate) fn lower(least: &mut f64, x: f64) {
    if !least.is_nan() && !(x >= *least) {
        *least = x;
    }
}

impl LocalBarrier {
    /// The empty product: B = 1, ∇B = 0.
    #[must_use]
    pub fn one() -> Self {
        Self {
            value: 1.0,
            d_dp: Vec3::zeros(),
            d_dq: Vec3::zeros(),
            in_boundary: false,
            outside: false,
            active: 0,
            least: f64::INFINITY,
        }
    }

    /// B ← B·f, ∇B ← ∇B·f + B·∇f. A flat factor only scales.
    #[inline]
    pub fn multiply(&mut self, f: &Factor, eps1: f64) {
        if f.is_flat() {
            self.value *= f.value;
            self.d_dp *= f.value;
            self.d_dq *= f.value;
        } else {
            self.d_dp = self.d_dp * f.value + f.d_dp * self.value;
            self.d_dq = self.d_dq * f.value + f.d_dq * self.value;
            self.value *= f.value;
            self.active += 1;
        }
        if f.level < eps1 {
            self.in_boundary = true;
        }
        if !(f.level > 0.0 && f.value > 0.0) {
            self.outside = true;
        }
        lower(&mut self.least, f.level);
        lower(&mut self.least, f.value);
    }

    /// B ← B·c^k for a constant factor c repeated k times (the
    /// Π_{j ∉ N_i} α_z¹(ε1) of (20)).
    pub fn multiply_constant_power(&mut self, c: f64, k: usize) {
        if c == 1.0 || k == 0 {
            return;
        }
        let s = c.powi(i32::try_from(k).unwrap_or(i32::MAX));
        self.value *= s;
        self.d_dp *= s;
        self.d_dq *= s;
    }

    /// The directional derivative ∂B/∂x_i · ẋ_i for ẋ_i = col(ṗ, q̇).
    #[must_use]
    pub fn rate(&self, p_dot: &Vec3, q_dot: &Vec3) -> f64 {
        self.d_dp.dot(p_dot) + self.d_dq.dot(q_dot)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn least_is_the_deepest_factor_and_a_nan_is_never_good() {
        let mut b = LocalBarrier::one();
        assert_eq!(b.least, f64::INFINITY, "no factor yet");
        b.multiply(&Factor::constant(0.8, 0.5), 1.0);
        b.multiply(&Factor::constant(0.9, -0.2), 1.0);
        b.multiply(&Factor::constant(1.0, 1.0), 1.0);
        assert_eq!(b.least, -0.2);
        assert!(b.outside);
        b.multiply(&Factor::constant(f64::NAN, 0.7), 1.0);
        assert!(b.least.is_nan(), "a NaN factor is not skipped: {}", b.least);
        let mut least = f64::NAN;
        lower(&mut least, -5.0);
        assert!(least.is_nan(), "nothing is below a NaN");
    }
}
