//! The corner-case escape (`[safety] escape`, docs/design.md §16): in an
//! exactly symmetric encounter the paper's δ_i (21) cancels û_i and the
//! agent stops short of its goal. With the right-hand escape an agent that
//! sees itself stalled — from its own state and its own u only — turns its
//! nominal to the right, and δ_i filters the turned nominal like any other,
//! so the escape is as safe as the paper's controller.

use crate::math::Vec3;

/// Which escape the agents apply (default none: the paper's controller,
/// bit-identical).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Escape {
    /// No escape (the paper's controller).
    #[default]
    None,
    /// Turn û_i to the right by [`ESCAPE_ANGLE`] while stalled (E1).
    RightHand,
}

impl Escape {
    /// The scenario's name: "none" or "right-hand".
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::None => "none",
            Self::RightHand => "right-hand",
        }
    }
}

/// Below this speed ‖q_i‖ an agent may be stalled [m/s] (0.005).
pub const STALL_SPEED: f64 = 0.005;

/// Above this ‖û_i‖ the nominal still wants to move [m/s²] (0.1).
pub const STALL_NOMINAL: f64 = 0.1;

/// δ_i cancels û_i when ‖û_i + δ_i‖ ≤ this fraction of ‖û_i‖
/// (dimensionless, 0.01).
pub const STALL_CANCEL: f64 = 0.01;

/// The turn of (E1) [rad] (π/2: the nominal's full strength goes sideways).
pub const ESCAPE_ANGLE: f64 = std::f64::consts::FRAC_PI_2;

/// The agent's own stall test (E0): ‖q‖ ≤ [`STALL_SPEED`], ‖û‖ ≥
/// [`STALL_NOMINAL`] and ‖u‖ ≤ [`STALL_CANCEL`] ‖û‖, with u = û + δ the
/// filtered control. Memoryless, so every process computes it alike.
#[must_use]
pub fn stalled_view(q: &Vec3, u_nominal: &Vec3, u: &Vec3) -> bool {
    let un = u_nominal.norm();
    q.norm() <= STALL_SPEED && un >= STALL_NOMINAL && u.norm() <= STALL_CANCEL * un
}

/// (E1): û turned clockwise seen from +z by [`ESCAPE_ANGLE`] about the z
/// axis (x, y, z) ↦ (x cos θ + y sin θ, −x sin θ + y cos θ, z); a planar
/// û stays planar. A û along z (3-D only) has no right in the plane and is
/// turned about the x axis instead.
#[must_use]
pub fn right_hand(u: &Vec3) -> Vec3 {
    clockwise(u, ESCAPE_ANGLE)
}

/// u turned clockwise seen from +z by `angle` [rad] about the z axis (about
/// the x axis when u is vertical), as (E1); a negative angle turns it
/// anticlockwise. The guarded mode's turns (docs/design.md §21, (G9)) use it.
#[must_use]
pub fn clockwise(u: &Vec3, angle: f64) -> Vec3 {
    let (s, c) = angle.sin_cos();
    if u.x == 0.0 && u.y == 0.0 {
        return Vec3::new(u.x, u.y * c + u.z * s, -u.y * s + u.z * c);
    }
    Vec3::new(u.x * c + u.y * s, -u.x * s + u.y * c, u.z)
}

impl crate::System {
    /// û_i, the terms of (22) and δ_i of the configured mode, with the
    /// escape (E1) applied when configured and the agent's own view (E0)
    /// says it is stalled: then û_i is turned and filtered afresh.
    #[inline]
    pub(crate) fn filtered(
        &self,
        i: usize,
        perception: &crate::Perception<'_>,
        safety: bool,
        u_nominal: Vec3,
        barrier: &crate::barrier::LocalBarrier,
    ) -> (Vec3, crate::safety::SafetyTerms, Vec3) {
        let (own, p, model) = (&perception.own, &self.params, &self.agents[i].model);
        let once = |un: Vec3| {
            let terms = crate::safety::safety_terms(barrier, model, &own.p, &own.q, &un, p.kappa, p.gamma);
            let delta = if safety {
                crate::sampled::mode_delta(self, i, perception, &un, barrier, &terms)
            } else {
                Vec3::zeros()
            };
            (un, terms, delta)
        };
        let first = once(u_nominal);
        // The guarded mode always escapes (docs/design.md §21, (G10)).
        let escapes = self.safety.escape != Escape::None || self.safety.mode == crate::sampled::SafetyMode::Guarded;
        if !safety || !escapes || !stalled_view(&own.q, &first.0, &(first.0 + first.2)) {
            return first;
        }
        once(right_hand(&u_nominal))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn right_of_east_is_south_and_the_norm_is_kept() {
        let r = right_hand(&Vec3::new(2.0, 0.0, 0.0));
        assert!((r - Vec3::new(0.0, -2.0, 0.0)).norm() < 1e-12, "{r}");
        let u = Vec3::new(0.3, -1.2, 0.4);
        assert!((right_hand(&u).norm() - u.norm()).abs() < 1e-12);
        let up = right_hand(&Vec3::new(0.0, 0.0, 1.0));
        assert!((up - Vec3::new(0.0, 1.0, 0.0)).norm() < 1e-12, "{up}");
    }

    #[test]
    fn stalled_needs_rest_a_nominal_and_its_cancellation() {
        let un = Vec3::new(1.0, 0.0, 0.0);
        let small = Vec3::new(0.001, 0.0, 0.0);
        assert!(stalled_view(&small, &un, &small));
        assert!(!stalled_view(&Vec3::new(0.2, 0.0, 0.0), &un, &small), "moving");
        assert!(!stalled_view(&small, &(un * 0.01), &small), "no nominal");
        assert!(!stalled_view(&small, &un, &(un * 0.5)), "not cancelled");
    }
}
