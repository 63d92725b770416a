//! Segments and the half-spaces that separate them (docs/design.md §21,
//! (G5)): the closest points of two segments, of a segment and a point, and
//! the plane through the middle of the gap.

use crate::math::Vec3;

/// A closed segment [a, b] (a point when a = b).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Segment {
    /// One end [m].
    pub a: Vec3,
    /// The other end [m].
    pub b: Vec3,
}

/// A half-space {x : nᵀx ≤ bound} with a unit normal n.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HalfSpace {
    /// Unit outward normal.
    pub normal: Vec3,
    /// nᵀx ≤ bound [m] inside.
    pub bound: f64,
}

impl HalfSpace {
    /// How far x lies beyond the boundary [m] (≤ 0: inside).
    #[must_use]
    #[inline]
    pub fn excess(&self, x: &Vec3) -> f64 {
        self.normal.dot(x) - self.bound
    }
}

/// The point of `s` closest to `x`.
#[must_use]
pub fn closest_to_point(s: &Segment, x: &Vec3) -> Vec3 {
    let d = s.b - s.a;
    let len2 = d.norm_squared();
    if len2 == 0.0 {
        return s.a;
    }
    s.a + d * ((x - s.a).dot(&d) / len2).clamp(0.0, 1.0)
}

/// A pair of closest points (on `s`, on `t`) of two segments (the
/// clamped-parameter method; exact for points and parallel segments too).
#[must_use]
pub fn closest_points(s: &Segment, t: &Segment) -> (Vec3, Vec3) {
    let (d1, d2, r) = (s.b - s.a, t.b - t.a, s.a - t.a);
    let (a, e, f) = (d1.norm_squared(), d2.norm_squared(), d2.dot(&r));
    if a == 0.0 && e == 0.0 {
        return (s.a, t.a);
    }
    if a == 0.0 {
        return (s.a, closest_to_point(t, &s.a));
    }
    let c = d1.dot(&r);
    if e == 0.0 {
        return (closest_to_point(s, &t.a), t.a);
    }
    let b = d1.dot(&d2);
    let denom = a * e - b * b;
    let mut sp = if denom > 0.0 { ((b * f - c * e) / denom).clamp(0.0, 1.0) } else { 0.0 };
    let mut tp = (b * sp + f) / e;
    if tp < 0.0 {
        tp = 0.0;
        sp = (-c / a).clamp(0.0, 1.0);
    } else if tp > 1.0 {
        tp = 1.0;
        sp = ((b - c) / a).clamp(0.0, 1.0);
    }
    (s.a + d1 * sp, t.a + d2 * tp)
}

/// The plane through the middle of the gap between `first` and `second`,
/// normal along the gap (G5): n = (c₂ − c₁)/‖c₂ − c₁‖ for the closest
/// points c₁, c₂, and the gap d = ‖c₂ − c₁‖. Then nᵀx ≤ nᵀm − d/2 on all
/// of `first` and nᵀx ≥ nᵀm + d/2 on all of `second`, m = (c₁ + c₂)/2
/// (the supporting planes of two convex sets at their closest points).
/// Returned as (n, nᵀm, d); `None` when the segments touch (d = 0).
#[must_use]
pub fn separating_plane(first: &Segment, second: &Segment) -> Option<(Vec3, f64, f64)> {
    let (c1, c2) = closest_points(first, second);
    let w = c2 - c1;
    let d = w.norm();
    if !(d > 0.0) {
        return None;
    }
    let n = w / d;
    Some((n, n.dot(&((c1 + c2) * 0.5)), d))
}
