//! Individual constraints c_i(x_i) > 0 of (4), all of the second-order form
//! `c = h + ḣ` for a position function h (so c has relative degree 1, §3.2).

use crate::math::Vec3;

/// A constraint c_i on an agent's own state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Constraint {
    /// The paper's family (42), (45): `c = −2 pᵀq + (ρ² − pᵀp)`, i.e.
    /// h = ρ² − ‖p‖² (stay in the disc/ball of radius ρ about the origin).
    Disc {
        /// ρ [m]; the paper uses ρ² = 4 (swap) and ρ² = 18 (flocking).
        radius: f64,
    },
    /// A half-plane (wall): h = w − n̂ᵀp with unit outward normal n̂ and offset
    /// w [m], so `c = (w − n̂ᵀp) − n̂ᵀq`; the agent must stay on the side
    /// n̂ᵀp < w.
    HalfPlane {
        /// Unit outward normal n̂ (normalised when the scenario is loaded).
        normal: Vec3,
        /// Offset w [m] of the wall along n̂.
        offset: f64,
    },
    /// No individual constraint: h⁰ ≡ ε1 (the factor drops out of B_i).
    None,
}

/// c and its gradient with respect to the agent's own p and q.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConstraintValue {
    /// c_i(x_i); `+∞` for [`Constraint::None`].
    pub c: f64,
    /// ∂c/∂p.
    pub dc_dp: Vec3,
    /// ∂c/∂q.
    pub dc_dq: Vec3,
}

impl Constraint {
    /// c_i(x_i) and ∇c_i.
    #[must_use]
    pub fn evaluate(&self, p: &Vec3, q: &Vec3) -> ConstraintValue {
        match self {
            Constraint::Disc { radius } => ConstraintValue {
                c: -2.0 * p.dot(q) + (radius * radius - p.dot(p)),
                dc_dp: -2.0 * q - 2.0 * p,
                dc_dq: -2.0 * p,
            },
            Constraint::HalfPlane { normal, offset } => {
                ConstraintValue { c: (offset - normal.dot(p)) - normal.dot(q), dc_dp: -normal, dc_dq: -normal }
            }
            Constraint::None => ConstraintValue { c: f64::INFINITY, dc_dp: Vec3::zeros(), dc_dq: Vec3::zeros() },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::Vec3;

    const FD_STEP: f64 = 1e-6;
    const FD_TOL: f64 = 1e-6;

    #[test]
    fn gradients_match_finite_differences() {
        let cs =
            [Constraint::Disc { radius: 2.0 }, Constraint::HalfPlane { normal: Vec3::new(0.6, 0.8, 0.0), offset: 1.5 }];
        let p = Vec3::new(0.3, -0.7, 0.2);
        let q = Vec3::new(-0.4, 0.9, 0.1);
        for c in cs {
            let g = c.evaluate(&p, &q);
            for k in 0..3 {
                let mut e = Vec3::zeros();
                e[k] = FD_STEP;
                let fdp = (c.evaluate(&(p + e), &q).c - c.evaluate(&(p - e), &q).c) / (2.0 * FD_STEP);
                let fdq = (c.evaluate(&p, &(q + e)).c - c.evaluate(&p, &(q - e)).c) / (2.0 * FD_STEP);
                assert!((fdp - g.dc_dp[k]).abs() <= FD_TOL * (1.0 + fdp.abs()));
                assert!((fdq - g.dc_dq[k]).abs() <= FD_TOL * (1.0 + fdq.abs()));
            }
        }
    }
}
