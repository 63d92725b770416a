//! The scene's arrows for u and û: a `foxglove.ArrowPrimitive` points along
//! its pose's +x axis, so an arrow for a vector v is posed with the rotation
//! that takes +x onto v / ‖v‖, and its shaft is [`ARROW_SCALE_S`] · ‖v‖ long.

use safeswarm_control::Vec3;

use crate::record_scene_types::{Arrow, Pose, Quat, Rgba, Xyz};

/// Length of a drawn control arrow's shaft per unit of control, as a time
/// [s] (default 0.05 s): for u in m/s², the shaft is 0.05 s · ‖u‖ long, the
/// velocity change u gives in 50 ms, drawn in metres.
pub const ARROW_SCALE_S: f64 = 0.05;

/// Smallest ‖v‖ drawn as an arrow [the vector's unit, m/s² for a control]
/// (default 1e-9): below it (zero included) there is no arrow, since the
/// direction of a vector that small is rounding.
pub const MIN_ARROW_NORM: f64 = 1e-9;

/// An arrow head's length [m] (default 0.04 m), drawn past the shaft.
const HEAD_LENGTH_M: f64 = 0.04;

/// An arrow head's diameter [m] (default 0.04 m).
const HEAD_DIAMETER_M: f64 = 0.04;

/// An arrow shaft's diameter [m] (default 0.012 m).
const SHAFT_DIAMETER_M: f64 = 0.012;

/// The unit quaternion rotating +x onto the direction of `v`; `None` when
/// ‖v‖ ≤ [`MIN_ARROW_NORM`] or `v` is not finite.
///
/// With n = v / ‖v‖, q ∝ (1 + n·x̂, x̂ × n) = (1 + n_x; 0, −n_z, n_y), the
/// half-way rotation. Near −x̂ the sum 1 + n_x cancels; it is computed as
/// (n_y² + n_z²) / (1 − n_x), equal for a unit n and exact to rounding.
/// At −x̂ itself every component is zero: a half turn about z (in the
/// plane of a planar system) is taken.
#[must_use]
pub(crate) fn rotation_from_x(v: &Vec3) -> Option<Quat> {
    let norm = v.norm();
    if !(norm > MIN_ARROW_NORM && norm.is_finite()) {
        return None;
    }
    let n = v / norm;
    let side = n[1] * n[1] + n[2] * n[2];
    let w = if n[0] >= 0.0 { 1.0 + n[0] } else { side / (1.0 - n[0]) };
    let (y, z) = (-n[2], n[1]);
    let len = (w * w + y * y + z * z).sqrt();
    if len > 0.0 {
        Some(Quat { x: 0.0, y: y / len, z: z / len, w: w / len })
    } else {
        Some(Quat { x: 0.0, y: 0.0, z: 1.0, w: 0.0 })
    }
}

/// The arrow for `v` with its tail at `p`; `None` for a vector too small to
/// draw ([`rotation_from_x`]).
#[must_use]
pub(crate) fn arrow(p: &Vec3, v: &Vec3, color: Rgba) -> Option<Arrow> {
    let orientation = rotation_from_x(v)?;
    Some(Arrow {
        pose: Pose { position: Xyz::from(p), orientation },
        shaft_length: ARROW_SCALE_S * v.norm(),
        shaft_diameter: SHAFT_DIAMETER_M,
        head_length: HEAD_LENGTH_M,
        head_diameter: HEAD_DIAMETER_M,
        color,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::record_scene_types::rgba;

    /// Tolerance on the rotated unit vector's components [1].
    const EPS: f64 = 1e-12;

    /// R(q) x̂ for a unit q: the first column of its rotation matrix.
    fn rotate_x(q: &Quat) -> Vec3 {
        Vec3::new(1.0 - 2.0 * (q.y * q.y + q.z * q.z), 2.0 * (q.x * q.y + q.w * q.z), 2.0 * (q.x * q.z - q.w * q.y))
    }

    /// A deterministic stream of numbers in [−1, 1) (xorshift64).
    struct Stream(u64);

    impl Stream {
        fn next(&mut self) -> f64 {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 7;
            self.0 ^= self.0 << 17;
            (self.0 >> 11) as f64 / (1u64 << 52) as f64 - 1.0
        }
    }

    fn assert_onto(v: &Vec3) {
        let q = rotation_from_x(v).unwrap_or_else(|| panic!("{v:?} has an arrow"));
        let len = (q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w).sqrt();
        assert!((len - 1.0).abs() < EPS, "{v:?}: |q| = {len}");
        let got = rotate_x(&q);
        let want = v / v.norm();
        assert!((got - want).norm() < EPS, "{v:?}: R(q) x̂ = {got:?}, want {want:?}");
    }

    #[test]
    fn the_rotation_takes_x_onto_random_vectors() {
        let mut s = Stream(0x9e37_79b9_7f4a_7c15);
        for _ in 0..10_000 {
            let scale = 10f64.powf(3.0 * s.next());
            assert_onto(&(Vec3::new(s.next(), s.next(), s.next()) * scale));
            assert_onto(&(Vec3::new(s.next(), s.next(), 0.0) * scale));
        }
    }

    #[test]
    fn the_rotation_takes_x_onto_vectors_near_minus_x() {
        let mut s = Stream(7);
        for k in 1..=17 {
            let e = 10f64.powi(-k);
            assert_onto(&Vec3::new(-1.0, e * s.next(), e * s.next()));
            assert_onto(&Vec3::new(-3.0, e, 0.0));
            assert_onto(&Vec3::new(-1.0, 0.0, -e));
        }
        assert_onto(&Vec3::new(-1.0, 0.0, 0.0));
        assert_onto(&Vec3::new(-1e-3, 0.0, 0.0));
        assert_onto(&Vec3::new(1.0, 0.0, 0.0));
    }

    #[test]
    fn a_zero_or_undefined_vector_has_no_arrow() {
        let p = Vec3::new(1.0, 2.0, 0.0);
        for v in [
            Vec3::zeros(),
            Vec3::new(1e-10, 0.0, 0.0),
            Vec3::new(f64::NAN, 1.0, 0.0),
            Vec3::new(f64::INFINITY, 0.0, 0.0),
        ] {
            assert!(arrow(&p, &v, rgba(0.0, 0.0, 0.0)).is_none(), "{v:?} has no arrow");
        }
    }

    #[test]
    fn an_arrow_starts_at_p_and_scales_with_the_norm() {
        let (p, v) = (Vec3::new(1.0, 2.0, 0.0), Vec3::new(0.0, -4.0, 0.0));
        let a = arrow(&p, &v, rgba(0.0, 0.0, 0.0)).expect("an arrow");
        assert_eq!(a.pose.position, Xyz { x: 1.0, y: 2.0, z: 0.0 });
        assert!((a.shaft_length - 4.0 * ARROW_SCALE_S).abs() < EPS, "{a:?}");
        assert!((rotate_x(&a.pose.orientation) - Vec3::new(0.0, -1.0, 0.0)).norm() < EPS, "{a:?}");
    }
}
