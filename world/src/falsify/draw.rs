//! Deterministic draws without shared state: every random choice of an
//! adversary or of the delay is a pure function of a few words (the run's
//! seed, the agent, a segment or tick index, a salt naming the use), so a
//! run is the same on any thread and in any order (docs/falsify.md §3).

use safeswarm_control::Vec3;

/// SplitMix64's finaliser: a bijection of u64 that mixes every input bit
/// into every output bit.
#[must_use]
pub fn splitmix(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// One 64-bit hash of `words`, in order.
#[must_use]
pub fn mix(words: &[u64]) -> u64 {
    words.iter().fold(0x5AFE_5A4D_u64, |h, &w| splitmix(h ^ splitmix(w)))
}

/// A uniform number in [0, 1) from a hash (its top 53 bits).
#[must_use]
pub fn unit(h: u64) -> f64 {
    (h >> 11) as f64 / (1u64 << 53) as f64
}

/// A uniformly distributed unit vector in the first `dim` axes (2 or 3;
/// the z component is exactly 0 when `dim` is 2), from a hash.
#[must_use]
pub fn direction(h: u64, dim: usize) -> Vec3 {
    // Gaussian components (Box–Muller) give a uniform direction.
    let mut v = Vec3::zeros();
    for axis in 0..dim.min(3) {
        let a = unit(mix(&[h, 2 * axis as u64]));
        let b = unit(mix(&[h, 2 * axis as u64 + 1]));
        v[axis] = (-2.0 * (1.0 - a).ln()).sqrt() * (std::f64::consts::TAU * b).cos();
    }
    let n = v.norm();
    if n > 1e-12 { v / n } else { Vec3::x() }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn draws_are_pure_and_in_range() {
        assert_eq!(mix(&[1, 2, 3]), mix(&[1, 2, 3]));
        assert_ne!(mix(&[1, 2, 3]), mix(&[1, 3, 2]));
        for k in 0..1000 {
            let u = unit(mix(&[k]));
            assert!((0.0..1.0).contains(&u));
            for dim in [2, 3] {
                let d = direction(mix(&[k, 9]), dim);
                assert!((d.norm() - 1.0).abs() < 1e-12);
                if dim == 2 {
                    assert_eq!(d.z, 0.0);
                }
            }
        }
    }
}
