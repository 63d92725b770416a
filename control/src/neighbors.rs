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
    /// `points[entries[k]]`, stored in bucket order (a query reads its
    /// buckets' points contiguously).
    sorted: Vec<Vec3>,
    keys: Vec<usize>,
    points: Vec<Vec3>,
    /// Per point i < `rows.len()` after [`Grid::tabulate`], every (j, d_ij)
    /// with d_ij < cell, in the order a query visits them.
    rows: Vec<Vec<(u32, f64)>>,
    /// How many leading points have a current row (0 after a rebuild).
    tabulated: usize,
}

/// Cell coordinates of a point.
fn cell_of(p: &Vec3, cell: f64) -> [i64; 3] {
    // Saturating float→int casts: a huge or non-finite coordinate lands in an
    // extreme cell instead of panicking; distances are checked exactly anyway.
    [(p.x / cell).floor() as i64, (p.y / cell).floor() as i64, (p.z / cell).floor() as i64]
}

/// A cheap, well-mixed hash of cell coordinates (multiply-xorshift).
fn hash_cell(c: [i64; 3]) -> usize {
    let mut h = (c[0] as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
        ^ (c[1] as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F)
        ^ (c[2] as u64).wrapping_mul(0x1656_67B1_9E37_79F9);
    h ^= h >> 29;
    h = h.wrapping_mul(0xBF58_476D_1CE4_E5B9);
    h ^= h >> 32;
    h as usize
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
        self.sorted.extend(self.entries.iter().map(|&idx| self.points[idx as usize]));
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
        let zs: &[i64] = if self.planar { &[0] } else { &[-1, 0, 1] };
        // Distinct buckets only: two neighbour cells may hash alike.
        let mut seen = [usize::MAX; 27];
        let mut n_seen = 0;
        for dx in -1..=1_i64 {
            for dy in -1..=1_i64 {
                for &dz in zs {
                    let key = [c[0].saturating_add(dx), c[1].saturating_add(dy), c[2].saturating_add(dz)];
                    let b = hash_cell(key) & self.mask;
                    if seen[..n_seen].contains(&b) {
                        continue;
                    }
                    seen[n_seen] = b;
                    n_seen += 1;
                    let bucket = self.starts[b]..self.starts[b + 1];
                    for (&idx, q) in self.entries[bucket.clone()].iter().zip(&self.sorted[bucket]) {
                        let d = (q - point).norm();
                        if d < radius {
                            visit(idx as usize, d);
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
