//! The safety controller (21)–(22) in its cancellation-free form.

use crate::barrier::LocalBarrier;
use crate::dynamics::Dynamics;
use crate::math::Vec3;

/// Every term of (21)–(22) for one agent at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SafetyTerms {
    /// L_f B_i = ∂B/∂p·q + ∂B/∂q·f̂.
    pub lf_b: f64,
    /// b_i = −(L_g B_i)ᵀ = −ĝᵀ ∂B/∂q, eq. (22a).
    pub b: Vec3,
    /// a_i = −L_f B − L_g B û − κ B, eq. (22b).
    pub a: f64,
    /// δ_i of (21).
    pub delta: Vec3,
}

/// a_i, b_i (22) and δ_i (21) from B_i, the model (any [`Dynamics`],
/// statically dispatched), the state and û_i.
#[must_use]
pub fn safety_terms<D: Dynamics + ?Sized>(
    barrier: &LocalBarrier,
    model: &D,
    p: &Vec3,
    q: &Vec3,
    u_nominal: &Vec3,
    kappa: f64,
    gamma: f64,
) -> SafetyTerms {
    let drift = model.drift(p, q);
    let lf_b = barrier.d_dp.dot(q) + barrier.d_dq.dot(&drift);
    // L_g B is the row (∂B/∂q) ĝ; as a column vector it is ĝᵀ ∂B/∂q.
    let b = -(model.gain(p, q).transpose() * barrier.d_dq);
    // −L_g B û = bᵀû.
    let a = -lf_b + b.dot(u_nominal) - kappa * barrier.value;
    SafetyTerms { lf_b, b, a, delta: delta(a, &b, gamma) }
}

/// δ = −(a + √(a² + γ‖b‖⁴)) / ‖b‖² · b for b ≠ 0, and exactly 0 for b = 0 (21).
///
/// For a < 0 the numerator is evaluated as γ‖b‖⁴ / (√(a² + γ‖b‖⁴) − a), which
/// equals it algebraically but does not cancel as ‖b‖ → 0, so δ goes to zero
/// smoothly (docs/design.md §7); the root is a `hypot`, which neither overflows nor
/// underflows for extreme a or b.
#[must_use]
pub fn delta(a: f64, b: &Vec3, gamma: f64) -> Vec3 {
    let b2 = b.norm_squared();
    if b2 == 0.0 {
        return Vec3::zeros();
    }
    let w = gamma.sqrt() * b2; // √γ ‖b‖²
    let root = a.hypot(w); // √(a² + γ‖b‖⁴)
    let numerator = if a >= 0.0 { a + root } else { w * w / (root - a) };
    b * (-numerator / b2)
}

/// The textbook form of (21), kept only to show in tests what the stable form
/// avoids.
#[cfg(test)]
#[must_use]
pub fn delta_naive(a: f64, b: &Vec3, gamma: f64) -> Vec3 {
    let b2 = b.norm_squared();
    if b2 == 0.0 {
        return Vec3::zeros();
    }
    b * (-(a + (a * a + gamma * b2 * b2).sqrt()) / b2)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn delta_is_exactly_zero_for_zero_b() {
        assert_eq!(delta(-3.0, &Vec3::zeros(), 0.1), Vec3::zeros());
        assert_eq!(delta(2.0, &Vec3::zeros(), 0.1), Vec3::zeros());
    }

    #[test]
    fn delta_is_continuous_as_b_vanishes_with_negative_a() {
        // With a < 0, ‖δ‖ = γ‖b‖³ / (√(a² + γ‖b‖⁴) + |a|) → 0 like ‖b‖³.
        let (a, gamma) = (-8.0, 0.1);
        let dir = Vec3::new(0.6, -0.8, 0.0);
        let mut naive_wrong = false;
        for k in 1..=30 {
            let s = 10f64.powi(-k);
            let b = dir * s;
            let d = delta(a, &b, gamma);
            // The same quantity written as a sum of positive terms (no cancellation).
            let expect = gamma * s * s * s / ((a * a + gamma * s.powi(4)).sqrt() + a.abs());
            assert!((d.norm() - expect).abs() <= 1e-9 * expect, "‖b‖ = {s}: {} vs {expect}", d.norm());
            let dn = delta_naive(a, &b, gamma).norm();
            if (dn - expect).abs() > 0.5 * expect {
                naive_wrong = true;
            }
        }
        assert!(naive_wrong, "the naive form should lose all digits for small ‖b‖");
    }

    #[test]
    fn delta_satisfies_the_lemma_1_identity() {
        // −bᵀδ = a + √(a² + γ‖b‖⁴), the step from (25) to (26).
        for &(a, b) in
            &[(-2.0, Vec3::new(0.3, 0.1, 0.0)), (5.0, Vec3::new(-1e-3, 2e-3, 0.0)), (0.0, Vec3::new(1.0, 1.0, 1.0))]
        {
            let g = 0.1;
            let lhs = -b.dot(&delta(a, &b, g));
            let rhs = a + (a * a + g * b.norm_squared().powi(2)).sqrt();
            assert!((lhs - rhs).abs() <= 1e-12 * (1.0 + rhs.abs()));
        }
    }
}
