//! The choice of the guarded command (docs/design.md §21, (G6)–(G9)): the
//! admissibility test of one tick, the slide, the turns and the bisection
//! towards the brake.

use crate::constraint::Constraint;
use crate::guard::cell::{self, Limits};
use crate::guard::geometry::HalfSpace;
use crate::guard::{CONSTRAINT_MARGIN, braking};
use crate::math::{AgentState, Vec3};

/// The share of the effort the cell took off a blocked command that is
/// given back along the right-hand tangent of the blocking plane (G9).
const TANGENT_SHARE: f64 = 1.0;

/// Bisection steps between the requested command and the brake (G9): the
/// applied command is within 2⁻¹⁴ of the line's admissible end.
const BISECTIONS: u32 = 14;

/// Below this speed a blocked agent may back off (G9) [m/s] (0.05).
const BACK_OFF_SPEED: f64 = 0.05;

/// The turns of the requested command tried when it is blocked (G9) [rad]:
/// right-hand turns first, so that of two candidates that progress equally
/// the right-hand one wins, and two agents blocked head-on turn the same way
/// relative to each other and pass.
const TURNS: [f64; 6] = [
    -std::f64::consts::FRAC_PI_4,
    -std::f64::consts::FRAC_PI_2,
    -3.0 * std::f64::consts::FRAC_PI_4,
    std::f64::consts::FRAC_PI_4,
    std::f64::consts::FRAC_PI_2,
    3.0 * std::f64::consts::FRAC_PI_4,
];

/// u turned anticlockwise by `angle` about the vertical axis (about x when
/// u is vertical): a negative angle is a right-hand turn.
fn turned(u: &Vec3, angle: f64) -> Vec3 {
    crate::escape::clockwise(u, -angle)
}

/// One tick's admissibility test of agent i (G6)–(G7).
pub(super) struct Check<'a> {
    pub(super) own: &'a AgentState,
    pub(super) cell: &'a [HalfSpace],
    pub(super) constraint: &'a Constraint,
    pub(super) limits: Limits,
    pub(super) dt: f64,
}

impl Check<'_> {
    /// The points a held u puts in the cell (G6): the middle control point
    /// p + q dt/2 of the tick's arc (the arc lies in the triangle of p, it
    /// and p'), the next position p' and the end of the next stopping segment.
    fn points(&self, u: &Vec3) -> (AgentState, [Vec3; 3]) {
        let (p, q) = (&self.own.p, &self.own.q);
        let (p1, q1) = braking::step(p, q, u, self.dt);
        let next = AgentState::new(p1, q1);
        let end = braking::stop_point(&p1, &q1, self.limits.brake, self.dt);
        (next, [p + q * (0.5 * self.dt), p1, end])
    }

    /// (G6)–(G7) at a held u: the next stopping segment no longer than ℓ_i,
    /// every point in every half-space, the look-ahead inside the constraint.
    pub(super) fn admissible(&self, u: &Vec3) -> bool {
        if !u.iter().all(|v| v.is_finite()) {
            return false;
        }
        let (next, points) = self.points(u);
        let stop = braking::stop_distance(next.q.norm(), self.limits.brake, self.dt);
        stop <= self.limits.reach
            && self.cell.iter().all(|h| points.iter().all(|x| h.excess(x) <= 0.0))
            && cell::constraint_excess(self.constraint, &next, self.limits.brake, CONSTRAINT_MARGIN) <= 0.0
    }

    /// u with its push into every half-space it breaks taken off, and the
    /// effort taken off given back along the first such plane's right-hand
    /// tangent (so two agents blocked head-on pass each other on their
    /// right); `None` when no half-space is broken.
    pub(super) fn slide(&self, u: &Vec3) -> Option<Vec3> {
        let (_, points) = self.points(u);
        let mut out = *u;
        let mut first = None;
        for h in self.cell.iter().filter(|h| points.iter().any(|x| h.excess(x) > 0.0)) {
            let push = h.normal.dot(&out);
            if push > 0.0 {
                out -= h.normal * push;
            }
            first.get_or_insert(h.normal);
        }
        let n = first?;
        let tangent = Vec3::new(n.y, -n.x, 0.0);
        let lost = (u.norm() - out.norm()).max(0.0) * TANGENT_SHARE;
        if tangent.norm() > 0.0 {
            out += tangent.normalize() * lost;
        }
        Some(self.limits.u_max.map_or(out, |m| crate::saturation::clip(&out, m)))
    }

    /// Of the slide and the turns of `u` (G9), the admissible one that
    /// progresses most along u (largest uᵀv ≥ 0; a turn across, uᵀv = 0,
    /// still moves the agent round what blocks it), the first of equals; an
    /// agent nearly at rest (‖q‖ < 0.05 m/s) with none of those admissible
    /// may also back off along a turn beyond π/2, which opens the gap a
    /// gridlock (four agents pressed into a square) needs.
    pub(super) fn best_turn(&self, u: &Vec3, slid: Option<Vec3>) -> Option<Vec3> {
        let clip = |v: Vec3| self.limits.u_max.map_or(v, |m| crate::saturation::clip(&v, m));
        let candidates: Vec<Vec3> = slid.into_iter().chain(TURNS.iter().map(|a| clip(turned(u, *a)))).collect();
        let pick = |floor: f64| {
            let mut best: Option<(f64, Vec3)> = None;
            for v in &candidates {
                let progress = u.dot(v);
                if progress >= floor
                    && *v != Vec3::zeros()
                    && best.is_none_or(|(b, _)| progress > b)
                    && self.admissible(v)
                {
                    best = Some((progress, *v));
                }
            }
            best.map(|(_, v)| v)
        };
        pick(0.0).or_else(|| (self.own.q.norm() < BACK_OFF_SPEED).then(|| pick(f64::NEG_INFINITY)).flatten())
    }

    /// The admissible point nearest `start` on the line from `start` to the
    /// brake, by bisection; the brake itself when none is found.
    pub(super) fn toward_brake(&self, start: &Vec3, brake: &Vec3) -> Vec3 {
        let mix = |s: f64| start * (1.0 - s) + brake * s;
        let (mut lo, mut hi) = (0.0, 1.0);
        for _ in 0..BISECTIONS {
            let mid = 0.5 * (lo + hi);
            if self.admissible(&mix(mid)) {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        if hi < 1.0 { mix(hi) } else { *brake }
    }
}
