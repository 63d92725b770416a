//! Bounded actuators (docs/design.md §17): the norm clip the world applies
//! to every command, and the paper's barrier condition Ḃ_i ≥ −κB_i (16),
//! (24) evaluated at the control actually applied.

use crate::math::Vec3;
use crate::system::ControlOutput;

/// Relative tolerance of [`at_bound`]: the clip's rounding (a few ulps)
/// and nothing more.
pub const AT_BOUND_TOLERANCE: f64 = 1e-12;

/// u clipped to ‖u‖ ≤ `u_max` [m/s²], direction kept:
/// u · min(1, u_max / ‖u‖). A u within the bound, or a non-finite u (the
/// runaway rule's to report), is returned unchanged, bit for bit.
#[must_use]
pub fn clip(u: &Vec3, u_max: f64) -> Vec3 {
    let norm = u.norm();
    if norm > u_max && norm.is_finite() { u * (u_max / norm) } else { *u }
}

/// The applied u is at the actuator's bound: ‖u‖ ≥ u_max (1 − 10⁻¹²), the
/// bound up to the clip's rounding. Every tick [`clip`] changed is at the
/// bound; so is a command that was exactly at it.
#[must_use]
pub fn at_bound(u: &Vec3, u_max: f64) -> bool {
    u.norm() >= u_max * (1.0 - AT_BOUND_TOLERANCE)
}

/// Ḃ_i + κB_i at the applied u, agent i's own motion with its neighbours
/// held (24): L_f B_i + L_g B_i u = L_f B_i − b_iᵀu by (22a), so
///
/// ```text
/// Ḃ_i + κ B_i = L_f B_i − b_iᵀ u + κ B_i  (= −a_i − b_iᵀ(u − û_i) by (22b)).
/// ```
///
/// The paper's condition (16) holds at u when this is ≥ 0; at u = û + δ of
/// (21) it equals √(a_i² + γ‖b_i‖⁴) ≥ 0 (Lemma 1). NaN when B_i is
/// undefined.
#[must_use]
pub fn barrier_rate_margin(out: &ControlOutput, u: &Vec3, kappa: f64) -> f64 {
    out.lf_b - out.b.dot(u) + kappa * out.barrier
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clip_keeps_the_direction_and_reaches_the_bound() {
        // (u, u_max, expected u)
        let table = [
            (Vec3::new(3.0, 4.0, 0.0), 10.0, Vec3::new(3.0, 4.0, 0.0)),
            (Vec3::new(3.0, 4.0, 0.0), 5.0, Vec3::new(3.0, 4.0, 0.0)),
            (Vec3::new(3.0, 4.0, 0.0), 2.5, Vec3::new(1.5, 2.0, 0.0)),
            (Vec3::new(0.0, -900.0, 0.0), 1.0, Vec3::new(0.0, -1.0, 0.0)),
            (Vec3::zeros(), 1.0, Vec3::zeros()),
        ];
        for (u, u_max, expect) in table {
            let c = clip(&u, u_max);
            assert!((c - expect).norm() <= 1e-12, "clip({u:?}, {u_max}) = {c:?}");
            assert!(c.norm() <= u_max * (1.0 + 4.0 * f64::EPSILON));
            assert_eq!(at_bound(&c, u_max), u.norm() >= u_max, "at_bound of {u:?} at {u_max}");
        }
    }

    #[test]
    fn clip_leaves_a_control_within_the_bound_bit_identical() {
        let u = Vec3::new(0.1, -0.2, 0.3);
        assert_eq!(clip(&u, 1.0), u);
        let nan = Vec3::new(f64::NAN, 0.0, 0.0);
        assert!(clip(&nan, 1.0).x.is_nan());
    }

    fn output(lf_b: f64, b: Vec3, barrier: f64, kappa: f64, u_nominal: Vec3) -> ControlOutput {
        let a = -lf_b + b.dot(&u_nominal) - kappa * barrier;
        let delta = crate::safety::delta(a, &b, 0.1);
        ControlOutput {
            u_nominal,
            delta,
            u: u_nominal + delta,
            barrier,
            a,
            b,
            lf_b,
            c: 1.0,
            h0: 1.0,
            active: 1,
            in_boundary: true,
            outside: false,
            lost_links: 0,
        }
    }

    #[test]
    fn the_margin_is_lemma_1_at_the_paper_control_and_negative_when_clipped_away() {
        // B falls fast (L_f B = −5, κB = 1): the paper's δ pushes along b.
        let (kappa, gamma) = (1.0_f64, 0.1_f64);
        let o = output(-5.0, Vec3::new(-1.0, 0.0, 0.0), 1.0, kappa, Vec3::zeros());
        let at_paper = barrier_rate_margin(&o, &o.u, kappa);
        let lemma = o.a.hypot(gamma.sqrt() * o.b.norm_squared());
        assert!((at_paper - lemma).abs() <= 1e-12 * lemma, "{at_paper} vs {lemma}");
        // (22b) form: −a − bᵀ(u − û).
        let by_a = -o.a - o.b.dot(&(o.u - o.u_nominal));
        assert!((at_paper - by_a).abs() <= 1e-12);
        // ‖u‖ ≥ 4 is needed (−bᵀu ≥ 4); a bound of 2 leaves Ḃ + κB = −2.
        let clipped = clip(&o.u, 2.0);
        assert!((barrier_rate_margin(&o, &clipped, kappa) + 2.0).abs() <= 1e-12);
        assert!(barrier_rate_margin(&o, &clip(&o.u, 4.5), kappa) > 0.0);
    }
}
