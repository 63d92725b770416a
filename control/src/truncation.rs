//! The truncated function χ of (18), in the paper's example form (§5.1):
//!
//! ```text
//! χ(τ) = ε1 (τ−1)³ + ε1   for τ < 1,      χ(τ) = ε1   for τ ≥ 1
//! ```
//!
//! It is C² (χ, χ', χ'' all vanish or meet at τ = 1), strictly increasing for
//! τ < 1, χ(0) = 0, and exactly constant for τ ≥ 1, which is what makes the
//! safety controller exactly zero in the internal set (Remark 3).

/// χ(τ), eq. (18) with the example of §5.1.
#[must_use]
#[inline]
pub fn chi(eps1: f64, tau: f64) -> f64 {
    if tau < 1.0 {
        let d = tau - 1.0;
        eps1 * d * d * d + eps1
    } else {
        eps1
    }
}

/// χ'(τ) = 3 ε1 (τ−1)² for τ < 1, exactly 0 for τ ≥ 1.
#[must_use]
#[inline]
pub fn chi_d1(eps1: f64, tau: f64) -> f64 {
    if tau < 1.0 {
        let d = tau - 1.0;
        3.0 * eps1 * d * d
    } else {
        0.0
    }
}

/// χ''(τ) = 6 ε1 (τ−1) for τ < 1, exactly 0 for τ ≥ 1.
#[must_use]
#[inline]
pub fn chi_d2(eps1: f64, tau: f64) -> f64 {
    if tau < 1.0 { 6.0 * eps1 * (tau - 1.0) } else { 0.0 }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Relative tolerance of a central difference with step 1e-6.
    const FD_TOL: f64 = 1e-6;

    #[test]
    fn chi_satisfies_18() {
        let eps1 = 0.7;
        assert_eq!(chi(eps1, 0.0), 0.0);
        assert_eq!(chi(eps1, 1.0), eps1);
        assert_eq!(chi(eps1, 3.0), eps1);
        assert_eq!(chi_d1(eps1, 1.0), 0.0);
        assert_eq!(chi_d2(eps1, 1.5), 0.0);
        for k in 0..100 {
            let tau = -2.0 + 0.0299 * f64::from(k);
            assert!(chi_d1(eps1, tau) > 0.0, "χ' > 0 below 1 at {tau}");
        }
    }

    #[test]
    fn derivatives_match_finite_differences() {
        let eps1 = 1.3;
        let h = 1e-6;
        for k in 0..50 {
            let tau = -1.5 + 0.05 * f64::from(k) + 0.001;
            let fd1 = (chi(eps1, tau + h) - chi(eps1, tau - h)) / (2.0 * h);
            let fd2 = (chi_d1(eps1, tau + h) - chi_d1(eps1, tau - h)) / (2.0 * h);
            assert!((fd1 - chi_d1(eps1, tau)).abs() <= FD_TOL * (1.0 + fd1.abs()));
            assert!((fd2 - chi_d2(eps1, tau)).abs() <= FD_TOL * (1.0 + fd2.abs()));
        }
    }
}
