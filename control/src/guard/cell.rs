//! Agent i's cell for one tick (docs/design.md §21, (G5)–(G7)): the
//! half-spaces its next stopping segment must stay in, one per sensed
//! agent and obstacle, and its individual constraint.

use crate::constraint::Constraint;
use crate::guard::braking;
use crate::guard::geometry::{HalfSpace, Segment, closest_to_point, separating_plane};
use crate::math::{AgentState, Vec3};
use crate::perception::Neighbor;

/// What the guard needs to know of one agent (docs/design.md §21).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// a_i: the braking deceleration of the backup [m/s²].
    pub brake: f64,
    /// ℓ_i: the longest stopping segment allowed (G4) [m].
    pub reach: f64,
    /// The actuator bound u_max,i [m/s²], if any.
    pub u_max: Option<f64>,
}

/// The stopping segment [p, p + q̂ S(‖q‖)] of a state (G2).
#[must_use]
pub fn stopping_segment(x: &AgentState, brake: f64, dt: f64) -> Segment {
    Segment { a: x.p, b: braking::stop_point(&x.p, &x.q, brake, dt) }
}

/// Agent i's cell: the half-spaces (G6) its points of the next tick must
/// lie in. For a sensed agent j the plane through the middle of the gap
/// between the two stopping segments, each side keeping `gap`/2 (both
/// compute it from the pair in one order, so both get the same plane);
/// for an obstacle the supporting plane at the segment's closest point,
/// `gap` short of the obstacle. A pair whose segments touch (outside the
/// invariant set) gets the plane normal to p_j − p_i through the midpoint.
#[must_use]
pub fn cell(
    own: &AgentState,
    neighbors: &[Neighbor],
    (own_brake, limits): (f64, impl Fn(usize) -> Limits),
    n_agents: usize,
    (gap, dt): (f64, f64),
) -> Vec<HalfSpace> {
    let mine = stopping_segment(own, own_brake, dt);
    neighbors
        .iter()
        .map(|nb| {
            let j = nb.index as usize;
            if j < n_agents {
                let theirs = stopping_segment(&nb.state, limits(j).brake, dt);
                pair_half_space(comes_first(&mine, &theirs), &mine, &theirs, gap)
            } else {
                obstacle_half_space(&mine, &nb.state.p, gap)
            }
        })
        .collect()
}

/// Whether `mine` comes before `theirs` in the pair's order: the
/// lexicographic order of (a, b), which both ends of the pair see alike
/// without knowing each other's index (a plain filter has none).
fn comes_first(mine: &Segment, theirs: &Segment) -> bool {
    let key = |s: &Segment| [s.a.x, s.a.y, s.a.z, s.b.x, s.b.y, s.b.z];
    key(mine).iter().zip(key(theirs)).map(|(x, y)| x.total_cmp(&y)).find(|o| o.is_ne())
        == Some(std::cmp::Ordering::Less)
}

/// The half-space of the pair for the agent whose segment is `mine`; `first`
/// when it comes first in the pair's order.
fn pair_half_space(first: bool, mine: &Segment, theirs: &Segment, gap: f64) -> HalfSpace {
    let (lo, hi) = if first { (mine, theirs) } else { (theirs, mine) };
    let (n, mid) = match separating_plane(lo, hi) {
        Some((n, mid, _)) => (n, mid),
        None => {
            let w = hi.a - lo.a;
            let n = if w.norm() > 0.0 { w.normalize() } else { Vec3::x() };
            (n, n.dot(&((lo.a + hi.a) * 0.5)))
        }
    };
    if first {
        HalfSpace { normal: n, bound: mid - 0.5 * gap }
    } else {
        HalfSpace { normal: -n, bound: -mid - 0.5 * gap }
    }
}

/// The obstacle's half-space: normal from the segment's closest point
/// towards the obstacle, `gap` short of it.
fn obstacle_half_space(mine: &Segment, obstacle: &Vec3, gap: f64) -> HalfSpace {
    let c = closest_to_point(mine, obstacle);
    let w = obstacle - c;
    let n = if w.norm() > 0.0 { w.normalize() } else { Vec3::x() };
    HalfSpace { normal: n, bound: n.dot(obstacle) - gap }
}

/// How far the look-ahead segment [p, p + q̂ M(‖q‖)] of a state reaches
/// beyond the constraint set shrunk by `margin` [m] (G3), (G7): ≤ 0 inside.
/// A disc or ball ‖x‖ ≤ ρ and a half-plane n̂ᵀx ≤ w are convex, so the two
/// ends decide. c = ρ² + ‖q‖² − ‖p + q‖² (disc) and c = w − n̂ᵀ(p + q)
/// (half-plane), so c > 0 wherever the look-ahead point p + q lies inside.
#[must_use]
pub fn constraint_excess(constraint: &Constraint, x: &AgentState, brake: f64, margin: f64) -> f64 {
    let far = braking::look_point(&x.p, &x.q, brake);
    match constraint {
        Constraint::Disc { radius } => x.p.norm().max(far.norm()) - (radius - margin),
        Constraint::HalfPlane { normal, offset } => normal.dot(&x.p).max(normal.dot(&far)) - (offset - margin),
        Constraint::None => f64::NEG_INFINITY,
    }
}
