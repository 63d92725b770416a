//! The factors of B_i (20) and H (23): h⁰ (17), the collision factor z¹ (19),
//! and the preserved-link factor z̄¹ (45), each with its gradient with respect
//! to agent i's **own** state (x_j held fixed).

use crate::constraint::{Constraint, ConstraintValue};
use crate::math::Vec3;
use crate::params::BarrierParams;
use crate::truncation::{chi, chi_d1, chi_d2};

/// A factor's value and its gradient with respect to the owning agent's state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Factor {
    /// The zeroth-order value (h⁰, z⁰ or z̄⁰); the factor lies in the boundary
    /// set (15) iff `0 < level < ε1`.
    pub level: f64,
    /// The factor itself (h⁰, z¹ or z̄¹), as it enters B_i.
    pub value: f64,
    /// ∂value/∂p_i.
    pub d_dp: Vec3,
    /// ∂value/∂q_i.
    pub d_dq: Vec3,
}

impl Factor {
    /// A constant factor (zero gradient), e.g. α ε1 for a far pair.
    #[must_use]
    pub fn constant(level: f64, value: f64) -> Self {
        Self { level, value, d_dp: Vec3::zeros(), d_dq: Vec3::zeros() }
    }

    /// True when the gradient is exactly zero (the internal set, Remark 3).
    /// Component by component: on the hot path of B_i (20), where a matrix
    /// comparison through iterators cost a third of the control's time.
    #[must_use]
    #[inline]
    pub fn is_flat(&self) -> bool {
        let (p, q) = (&self.d_dp, &self.d_dq);
        p.x == 0.0 && p.y == 0.0 && p.z == 0.0 && q.x == 0.0 && q.y == 0.0 && q.z == 0.0
    }
}

/// h_i⁰ = χ(c_i/ε), eq. (17), with ∂h⁰/∂x_i = χ'(c/ε)/ε · ∇c_i.
#[must_use]
pub fn individual(params: &BarrierParams, constraint: &Constraint, p: &Vec3, q: &Vec3) -> Factor {
    individual_of(params, &constraint.evaluate(p, q))
}

/// h_i⁰ (17) from c_i and ∇c_i already evaluated (a caller that needs c_i
/// too evaluates the constraint once).
#[must_use]
#[inline]
pub fn individual_of(params: &BarrierParams, cv: &ConstraintValue) -> Factor {
    let tau = cv.c / params.eps;
    let h = chi(params.eps1, tau);
    let k = chi_d1(params.eps1, tau) / params.eps;
    // k is exactly 0 in the interior, so the gradient is exactly zero there.
    Factor { level: h, value: h, d_dp: cv.dc_dp * k, d_dq: cv.dc_dq * k }
}

/// The common shape of z¹ (19) and z̄¹ (45): with e = p_i − p_j, v = q_i − q_j,
///
/// ```text
/// s  = σ (‖e‖² − ρ²) / D,      ṡ = σ 2 eᵀv / D
/// z⁰ = χ(s),                   z¹ = χ'(s) ṡ + α χ(s)              (19b)
/// ∂z¹/∂p_i = χ''(s) ṡ (σ2e/D) + χ'(s) (σ2v/D) + α χ'(s) (σ2e/D)
/// ∂z¹/∂q_i = χ'(s) (σ2e/D)
/// ```
///
/// Collision: σ = +1, ρ = r, D = r0² − r² (19a). Preserved link: σ = −1,
/// ρ = R, D = R² − r1² (45). For s ≥ 1 every term is exactly constant.
#[must_use]
#[inline]
fn quadratic(params: &BarrierParams, sign: f64, rho: f64, denom: f64, e: &Vec3, v: &Vec3) -> Factor {
    let scale = sign / denom;
    let s = (e.norm_squared() - rho * rho) * scale;
    if s >= 1.0 {
        // Exactly the interior: χ = ε1, χ' = χ'' = 0.
        return Factor::constant(params.eps1, params.far_factor());
    }
    let s_dot = 2.0 * e.dot(v) * scale;
    let (c0, c1, c2) = (chi(params.eps1, s), chi_d1(params.eps1, s), chi_d2(params.eps1, s));
    let ds_dp = e * (2.0 * scale);
    Factor {
        level: c0,
        value: c1 * s_dot + params.alpha * c0,
        d_dp: ds_dp * (c2 * s_dot + params.alpha * c1) + v * (2.0 * scale * c1),
        d_dq: ds_dp * c1,
    }
}

/// The collision factor z_ij¹ of (19a)–(19b) for agent i against agent or
/// obstacle j (states relative: e = p_i − p_j, v = q_i − q_j).
#[must_use]
#[inline]
pub fn collision(params: &BarrierParams, e: &Vec3, v: &Vec3) -> Factor {
    quadratic(params, 1.0, params.r, params.collision_denominator(), e, v)
}

/// The preserved-link factor z̄_ij¹ of (45) for a link (i, j) ∈ E(0):
/// z̄⁰ = χ((R² − d²)/(R² − r1²)), z̄¹ = ż̄⁰ + α z̄⁰.
#[must_use]
#[inline]
pub fn link(params: &BarrierParams, e: &Vec3, v: &Vec3) -> Factor {
    quadratic(params, -1.0, params.sensing_range, params.link_denominator(), e, v)
}

/// The total time derivative of a two-agent factor f(e, v) when both ends
/// move: with ė = v and v̇ = q̇_i − q̇_j, and ∂f/∂p_j = −∂f/∂p_i,
/// ∂f/∂q_j = −∂f/∂q_i (f depends on differences only),
/// `ḟ = ∂f/∂p_i · v + ∂f/∂q_i · (q̇_i − q̇_j)`.
#[must_use]
pub fn pair_rate(f: &Factor, v: &Vec3, relative_acceleration: &Vec3) -> f64 {
    f.d_dp.dot(v) + f.d_dq.dot(relative_acceleration)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    const FD_STEP: f64 = 1e-6;
    /// Relative tolerance of gradients against central differences (issue 2).
    const FD_TOL: f64 = 1e-6;

    fn rand_vec(rng: &mut ChaCha8Rng, scale: f64) -> Vec3 {
        Vec3::new(rng.random_range(-scale..scale), rng.random_range(-scale..scale), rng.random_range(-scale..scale))
    }

    fn check_gradient(f: impl Fn(&Vec3, &Vec3) -> Factor, p: Vec3, q: Vec3) {
        let g = f(&p, &q);
        for k in 0..3 {
            let mut d = Vec3::zeros();
            d[k] = FD_STEP;
            let fdp = (f(&(p + d), &q).value - f(&(p - d), &q).value) / (2.0 * FD_STEP);
            let fdq = (f(&p, &(q + d)).value - f(&p, &(q - d)).value) / (2.0 * FD_STEP);
            let scale = 1.0 + fdp.abs().max(g.d_dp[k].abs());
            assert!((fdp - g.d_dp[k]).abs() <= FD_TOL * scale, "∂/∂p[{k}] {fdp} vs {}", g.d_dp[k]);
            let scale = 1.0 + fdq.abs().max(g.d_dq[k].abs());
            assert!((fdq - g.d_dq[k]).abs() <= FD_TOL * scale, "∂/∂q[{k}] {fdq} vs {}", g.d_dq[k]);
        }
    }

    #[test]
    fn factor_gradients_match_finite_differences() {
        let params = BarrierParams { eps1: 1.3, alpha: 0.8, ..BarrierParams::default() };
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let pj = Vec3::new(0.1, -0.2, 0.05);
        let qj = Vec3::new(0.3, 0.1, -0.2);
        let disc = Constraint::Disc { radius: 2.0 };
        for _ in 0..200 {
            let p = pj + rand_vec(&mut rng, 1.0);
            let q = rand_vec(&mut rng, 1.0);
            check_gradient(|p, q| collision(&params, &(p - pj), &(q - qj)), p, q);
            check_gradient(|p, q| individual(&params, &disc, p, q), p, q * 0.3);
            let far = pj + rand_vec(&mut rng, 1.6);
            check_gradient(|p, q| link(&params, &(p - pj), &(q - qj)), far, q);
        }
    }

    #[test]
    fn factors_are_exactly_flat_in_the_interior() {
        let params = BarrierParams::default();
        let f = collision(&params, &Vec3::new(1.2, 0.0, 0.0), &Vec3::new(-3.0, 1.0, 0.0));
        assert!(f.is_flat());
        assert_eq!(f.value, params.far_factor());
        let params = BarrierParams { sensing_range: 3.5, ..params };
        let f = link(&params, &Vec3::new(1.0, 0.0, 0.0), &Vec3::new(5.0, 0.0, 0.0));
        assert!(f.is_flat());
    }

    #[test]
    fn pair_rate_is_the_total_derivative() {
        let params = BarrierParams::default();
        let (pi, qi, ai) = (Vec3::new(0.5, 0.1, 0.0), Vec3::new(-0.3, 0.2, 0.0), Vec3::new(0.7, -0.1, 0.0));
        let (pj, qj, aj) = (Vec3::new(0.0, 0.0, 0.0), Vec3::new(0.2, 0.1, 0.0), Vec3::new(-0.2, 0.4, 0.0));
        let at = |t: f64| {
            let e = (pi + qi * t + ai * (t * t / 2.0)) - (pj + qj * t + aj * (t * t / 2.0));
            let v = (qi + ai * t) - (qj + aj * t);
            collision(&params, &e, &v)
        };
        let h = 1e-6;
        let fd = (at(h).value - at(-h).value) / (2.0 * h);
        let f = at(0.0);
        let rate = pair_rate(&f, &(qi - qj), &(ai - aj));
        assert!((fd - rate).abs() <= FD_TOL * (1.0 + fd.abs()), "{fd} vs {rate}");
    }
}
