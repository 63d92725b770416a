//! Neighbour search in near O(N): a uniform grid of cubic cells of side R,
//! stored as a hash table built by counting sort (no allocation after the
//! first build of a given size). A query at radius ≤ R visits the 3^n cells
//! around the query point.
//!
//! Once a tick: [`Grid::rebuild`] over the tick's positions, then
//! [`Grid::tabulate`] the first n points' neighbours within the cell side
//! (on a pool if given); every search of that tick about point i
//! ([`Grid::for_each_near`]: sensing, the verifier's distances, the
//! certificate's pairs, the guarded invariant) then reads its row instead
//! of searching again, in the same order with the same distances.

use rayon::prelude::*;

use crate::math::Vec3;

/// Fewest points a worker takes at a time in [`Grid::tabulate`].
const MIN_POINTS_PER_JOB: usize = 64;

/// A uniform grid over a set of points (agents then obstacles, in index order).
#[derive(Debug, Clone)]
pub struct Grid {
    cell: f64,
    planar: bool,
    mask: usize,
    /// starts[b]..starts[b+1] indexes `entries` for bucket b.
    starts: Vec<usize>,
    entries: Vec<u32>,
    /// (`points[entries[k]]`, `entries[k]`), stored in bucket order (a
    /// query reads its buckets' points contiguously).
    sorted: Vec<(Vec3, u32)>,
    keys: Vec<usize>,
    points: Vec<Vec3>,
    /// Per point i < `rows.len()` after [`Grid::tabulate`], every (j, d_ij)
    /// with d_ij < cell, in the order a query visits them.
    rows: Vec<Vec<(u32, f64)>>,
    /// How many leading points have a current row (0 after a rebuild).
    tabulated: usize,
}

/// Multipliers of the cell hash, one per axis, and of its final mix.
const HASH_X: u64 = 0x9E37_79B9_7F4A_7C15;
const HASH_Y: u64 = 0xC2B2_AE3D_27D4_EB4F;
const HASH_Z: u64 = 0x1656_67B1_9E37_79F9;
const HASH_MIX: u64 = 0xBF58_476D_1CE4_E5B9;

/// ⌊x⌋ as an i64, saturating at the ends, NaN → 0: the value of
/// `x.floor() as i64` without the library call `floor` is on a baseline
/// x86-64 (a third of a query's cost).
fn floor_i64(x: f64) -> i64 {
    let t = x as i64;
    if (t as f64) > x { t.saturating_sub(1) } else { t }
}

/// Cell coordinates of a point.
fn cell_of(p: &Vec3, cell: f64) -> [i64; 3] {
    // Saturating float→int casts: a huge or non-finite coordinate lands in an
    // extreme cell instead of panicking; distances are checked exactly anyway.
    [floor_i64(p.x / cell), floor_i64(p.y / cell), floor_i64(p.z / cell)]
}

/// ‖q − p‖ [m], the same bits as nalgebra's `(q - p).norm()` (which sums
/// 0 + x² + y² + z² left to right, then takes the root) in a few
/// instructions: the grid's inner loop.
#[inline]
fn distance(q: &Vec3, p: &Vec3) -> f64 {
    let (x, y, z) = (q.x - p.x, q.y - p.y, q.z - p.z);
    (x * x + y * y + z * z).sqrt()
}

/// One axis's share of the cell hash: coordinate c + d, times `k`.
fn axis_part(c: i64, d: i64, k: u64) -> u64 {
    (c.saturating_add(d) as u64).wrapping_mul(k)
}

/// The final mix of the axes' shares (xorshift-multiply).
fn mix(mut h: u64) -> usize {
    h ^= h >> 29;
    h = h.wrapping_mul(HASH_MIX);
    h ^= h >> 32;
    h as usize
}

/// A cheap, well-mixed hash of cell coordinates (multiply-xorshift).
fn hash_cell(c: [i64; 3]) -> usize {
    mix(axis_part(c[0], 0, HASH_X) ^ axis_part(c[1], 0, HASH_Y) ^ axis_part(c[2], 0, HASH_Z))
}

impl Grid {
    /// An empty grid with cell side `cell` [m] (use the sensing range R).
    /// `planar` skips the z-neighbour cells (all points have z = 0).
    #[must_use]
    pub fn new(cell: f64, planar: bool) -> Self {
        Self {
            cell,
            planar,
            mask: 0,
            starts: Vec::new(),
            entries: Vec::new(),
            sorted: Vec::new(),
            keys: Vec::new(),
            points: Vec::new(),
            rows: Vec::new(),
            tabulated: 0,
        }
    }

    /// Rebuilds the grid over `points` in O(len).
    pub fn rebuild(&mut self, points: impl IntoIterator<Item = Vec3>) {
        self.points.clear();
        self.points.extend(points);
        let n = self.points.len();
        let buckets = (2 * n).next_power_of_two().max(16);
        self.mask = buckets - 1;
        self.starts.clear();
        self.starts.resize(buckets + 1, 0);
        self.keys.clear();
        for p in &self.points {
            let b = hash_cell(cell_of(p, self.cell)) & self.mask;
            self.keys.push(b);
            self.starts[b + 1] += 1;
        }
        for b in 0..buckets {
            self.starts[b + 1] += self.starts[b];
        }
        self.entries.clear();
        self.entries.resize(n, 0);
        // Fill each bucket from its end, the indices in decreasing order (so
        // increasing within a bucket, no copy of `starts`): starts[b + 1]
        // ends at bucket b's start, and one shift restores the bounds.
        for (idx, &b) in self.keys.iter().enumerate().rev() {
            self.starts[b + 1] -= 1;
            self.entries[self.starts[b + 1]] = idx as u32;
        }
        self.starts.copy_within(1.., 0);
        self.starts[buckets] = n;
        self.sorted.clear();
        self.sorted.extend(self.entries.iter().map(|&idx| (self.points[idx as usize], idx)));
        self.tabulated = 0;
    }

    /// The points the grid was built over.
    #[must_use]
    pub fn points(&self) -> &[Vec3] {
        &self.points
    }

    /// Calls `visit(index, distance)` for every point with ‖p − point‖ < radius
    /// (radius ≤ the cell side), in no particular order; includes `point`'s
    /// own index if it is one of the points.
    pub fn for_each_within(&self, point: &Vec3, radius: f64, mut visit: impl FnMut(usize, f64)) {
        debug_assert!(radius <= self.cell, "query radius exceeds the cell size");
        let c = cell_of(point, self.cell);
        // The axes' hash shares of the 3^n neighbour cells, once each.
        let xs = [-1, 0, 1].map(|d| axis_part(c[0], d, HASH_X));
        let ys = [-1, 0, 1].map(|d| axis_part(c[1], d, HASH_Y));
        let z3 = [-1, 0, 1].map(|d| axis_part(c[2], d, HASH_Z));
        let zs: &[u64] = if self.planar { &z3[1..2] } else { &z3 };
        // Distinct buckets only: two neighbour cells may hash alike.
        let mut seen = [usize::MAX; 27];
        let mut n_seen = 0;
        for &x in &xs {
            for &y in &ys {
                for &z in zs {
                    let b = mix(x ^ y ^ z) & self.mask;
                    if seen[..n_seen].contains(&b) {
                        continue;
                    }
                    seen[n_seen] = b;
                    n_seen += 1;
                    for (q, idx) in &self.sorted[self.starts[b]..self.starts[b + 1]] {
                        let d = distance(q, point);
                        if d < radius {
                            visit(*idx as usize, d);
                        }
                    }
                }
            }
        }
    }
}

impl Grid {
    /// Tabulates the neighbours of the first `n` points (agents before
    /// obstacles: `n` is the agent count) within the cell side, on `pool`
    /// if given (each point into its own row: the same rows either way).
    /// Valid until the next [`Grid::rebuild`].
    pub fn tabulate(&mut self, n: usize, pool: Option<&rayon::ThreadPool>) {
        let n = n.min(self.points.len());
        let mut rows = std::mem::take(&mut self.rows);
        rows.resize_with(n.max(rows.len()), Vec::new);
        let this = &*self;
        let fill = |(i, row): (usize, &mut Vec<(u32, f64)>)| {
            row.clear();
            this.for_each_within(&this.points[i], this.cell, |j, d| row.push((j as u32, d)));
        };
        match pool {
            Some(pool) => pool.install(|| {
                rows[..n].par_iter_mut().enumerate().with_min_len(MIN_POINTS_PER_JOB).for_each(fill);
            }),
            None => rows[..n].iter_mut().enumerate().for_each(fill),
        }
        self.rows = rows;
        self.tabulated = n;
    }

    /// Calls `visit(j, d_ij)` for every point j with d_ij < radius (≤ the
    /// cell side) from point i, as [`Grid::for_each_within`] at point i's
    /// position does (the same points, order and distances), from its row
    /// when the grid is tabulated; includes i itself.
    pub fn for_each_near(&self, i: usize, radius: f64, mut visit: impl FnMut(usize, f64)) {
        if i >= self.tabulated {
            return self.for_each_within(&self.points[i], radius, visit);
        }
        debug_assert!(radius <= self.cell, "query radius exceeds the cell size");
        for &(j, d) in &self.rows[i] {
            if d < radius {
                visit(j as usize, d);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn distance_is_nalgebras_norm_bit_for_bit() {
        let mut rng = ChaCha8Rng::seed_from_u64(13);
        let mut v =
            || Vec3::new(rng.random_range(-50.0..50.0), rng.random_range(-50.0..50.0), rng.random_range(-1.0..1.0));
        for _ in 0..10_000 {
            let (q, p) = (v(), v());
            assert_eq!(distance(&q, &p).to_bits(), (q - p).norm().to_bits());
        }
        let nan = Vec3::new(f64::NAN, 0.0, 0.0);
        assert!(distance(&nan, &Vec3::zeros()).is_nan());
    }

    #[test]
    fn floor_i64_is_floor_as_i64_everywhere() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let edges = [0.0, -0.0, 0.5, -0.5, 1.0, -1.0, -1e-300, 2.0_f64.powi(63), -(2.0_f64.powi(63)), 1e300, -1e300];
        let special = [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, f64::MAX, f64::MIN, 4503599627370495.5];
        let random = (0..10_000).map(|_| rng.random_range(-1e4..1e4));
        for x in edges.into_iter().chain(special).chain(random) {
            assert_eq!(floor_i64(x), x.floor() as i64, "x = {x:e}");
        }
    }

    #[test]
    fn grid_finds_exactly_the_brute_force_neighbours() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for planar in [true, false] {
            let pts: Vec<Vec3> = (0..400)
                .map(|_| {
                    let z = if planar { 0.0 } else { rng.random_range(-5.0..5.0) };
                    Vec3::new(rng.random_range(-10.0..10.0), rng.random_range(-10.0..10.0), z)
                })
                .collect();
            let mut grid = Grid::new(2.0, planar);
            grid.rebuild(pts.iter().copied());
            for (i, p) in pts.iter().enumerate() {
                let mut got = Vec::new();
                grid.for_each_within(p, 2.0, |j, _| got.push(j));
                got.sort_unstable();
                let want: Vec<usize> = (0..pts.len()).filter(|&j| (pts[j] - p).norm() < 2.0).collect();
                assert_eq!(got, want, "point {i}");
            }
        }
    }

    /// Every visit of a query, in order.
    fn visits(grid: &Grid, i: usize, radius: f64) -> Vec<(usize, u64)> {
        let mut got = Vec::new();
        grid.for_each_near(i, radius, |j, d| got.push((j, d.to_bits())));
        got
    }

    #[test]
    fn a_tabulated_row_visits_what_a_query_visits_in_the_same_order() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let pts: Vec<Vec3> =
            (0..300).map(|_| Vec3::new(rng.random_range(-8.0..8.0), rng.random_range(-8.0..8.0), 0.0)).collect();
        let mut grid = Grid::new(2.0, true);
        grid.rebuild(pts.iter().copied());
        let searched: Vec<_> = (0..300).map(|i| (visits(&grid, i, 2.0), visits(&grid, i, 1.0))).collect();
        let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build().expect("two threads");
        for pool in [None, Some(&pool)] {
            grid.tabulate(250, pool);
            for (i, (full, near)) in searched.iter().enumerate() {
                assert_eq!((&visits(&grid, i, 2.0), &visits(&grid, i, 1.0)), (full, near), "point {i}");
            }
        }
        // A rebuild drops the rows: point 0 is now the last point.
        grid.rebuild(pts.iter().rev().copied());
        let mut after = visits(&grid, 0, 2.0);
        let mut want: Vec<_> = searched[299].0.iter().map(|&(j, d)| (299 - j, d)).collect();
        after.sort_unstable();
        want.sort_unstable();
        assert_eq!(after, want);
    }
}
