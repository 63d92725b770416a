//! The placement generator for users' own studies: N agents on a circle, or a
//! random safe placement from a seed.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use safeswarm_control::Vec3;
use std::collections::HashMap;

/// A generated agent: initial position (at rest) and swap target.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Placed {
    /// p(0) [m].
    pub p: Vec3,
    /// Swap target p* [m].
    pub target: Vec3,
}

/// `count` agents evenly on a circle of `radius` about the origin, agent k at
/// angle `angle_offset + 2πk/count`, each swapping with its antipode
/// k + count/2 (the swap experiment's start).
#[must_use]
pub fn circle(count: usize, radius: f64, angle_offset: f64) -> Vec<Placed> {
    let at = |k: usize| {
        let th = angle_offset + std::f64::consts::TAU * k as f64 / count as f64;
        Vec3::new(radius * th.cos(), radius * th.sin(), 0.0)
    };
    (0..count).map(|k| Placed { p: at(k), target: at((k + count / 2) % count) }).collect()
}

/// Why a random placement failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("could not place agent {placed} of {count} after {attempts} attempts: the box is too small for the spacing")]
pub struct PlacementError {
    /// Agents placed so far.
    pub placed: usize,
    /// Agents asked for.
    pub count: usize,
    /// Attempts made.
    pub attempts: usize,
}

/// `count` agents uniformly at random in the box |p_k| ≤ `extent` (z = 0 when
/// `dim` is 2), every pair and every agent–obstacle pair at least
/// `min_spacing` apart, each `accept`ed (e.g. deep inside its constraint);
/// targets are −p(0) (a swap through the origin). Same seed, same placement.
pub fn random(
    dim: usize,
    count: usize,
    seed: u64,
    extent: f64,
    min_spacing: f64,
    obstacles: &[Vec3],
    accept: impl Fn(&Vec3) -> bool,
) -> Result<Vec<Placed>, PlacementError> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut taken = Taken::new(min_spacing.max(1e-9), dim == 2);
    obstacles.iter().for_each(|p| taken.insert(*p));
    let mut placed = Vec::with_capacity(count);
    let max_attempts = 1000 * count.max(1);
    let mut attempts = 0;
    while placed.len() < count {
        if attempts >= max_attempts {
            return Err(PlacementError { placed: placed.len(), count, attempts });
        }
        attempts += 1;
        let mut p = Vec3::zeros();
        for k in 0..dim {
            p[k] = rng.random_range(-extent..extent);
        }
        if taken.any_within(&p, min_spacing) || !accept(&p) {
            continue;
        }
        taken.insert(p);
        placed.push(Placed { p, target: -p });
    }
    Ok(placed)
}

/// The points placed so far, by cell of side `cell` (the spacing): a point
/// is added in O(1), so placing N agents is O(N) (a grid rebuilt per agent
/// made it O(N²): a minute at N = 100 000).
struct Taken {
    cell: f64,
    planar: bool,
    cells: HashMap<[i64; 3], Vec<Vec3>>,
}

impl Taken {
    fn new(cell: f64, planar: bool) -> Self {
        Self { cell, planar, cells: HashMap::new() }
    }

    /// The cell of `p` (saturating casts: a far point lands in an extreme cell).
    fn cell_of(&self, p: &Vec3) -> [i64; 3] {
        [(p.x / self.cell).floor() as i64, (p.y / self.cell).floor() as i64, (p.z / self.cell).floor() as i64]
    }

    fn insert(&mut self, p: Vec3) {
        let key = self.cell_of(&p);
        self.cells.entry(key).or_default().push(p);
    }

    /// Whether a point is at distance < `radius` (≤ the cell) from `p`.
    fn any_within(&self, p: &Vec3, radius: f64) -> bool {
        let c = self.cell_of(p);
        let zs: &[i64] = if self.planar { &[0] } else { &[-1, 0, 1] };
        let near = |key: [i64; 3]| self.cells.get(&key).is_some_and(|v| v.iter().any(|q| (q - p).norm() < radius));
        (-1..=1_i64).any(|dx| {
            (-1..=1_i64).any(|dy| {
                zs.iter().any(|&dz| near([c[0].saturating_add(dx), c[1].saturating_add(dy), c[2].saturating_add(dz)]))
            })
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn random_placement_is_reproducible_and_spaced() {
        let a = random(2, 50, 4, 10.0, 1.0, &[Vec3::zeros()], |_| true).expect("fits");
        let b = random(2, 50, 4, 10.0, 1.0, &[Vec3::zeros()], |_| true).expect("fits");
        assert_eq!(a, b);
        for (i, x) in a.iter().enumerate() {
            assert!(x.p.norm() >= 1.0);
            for y in &a[i + 1..] {
                assert!((x.p - y.p).norm() >= 1.0);
            }
        }
    }

    #[test]
    fn circle_pairs_antipodes() {
        let c = circle(8, 1.6, 0.0);
        assert!((c[0].p - Vec3::new(1.6, 0.0, 0.0)).norm() < 1e-15);
        assert_eq!(c[0].target, c[4].p);
        assert_eq!(c[5].target, c[1].p);
    }
}
