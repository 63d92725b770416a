//! The scenario generator (docs/falsify.md §1): case k of seed S is drawn
//! from a ChaCha8 stream seeded with a hash of (S, k) alone, so a case is
//! the same whatever `--runs` and whatever thread draws it. Every range
//! below is a named constant; docs/falsify.md lists them.

use std::f64::consts::{PI, TAU};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use safeswarm_control::Vec3;

use super::draw::mix;
use super::scene::{Family, Placed, Region, Scene};

/// Agents per scenario, N (2 … 24).
pub const AGENTS: (usize, usize) = (2, 24);
/// Sensing range R [m], uniform in [1.5, 3].
pub const SENSING_RANGE: (f64, f64) = (1.5, 3.0);
/// Minimum distance r [m], uniform in [0.2, 0.4].
pub const MIN_DISTANCE: (f64, f64) = (0.2, 0.4);
/// Every start (and every target) is at least r + this apart from the
/// others and from every obstacle [m] (0.2).
pub const CLEARANCE: f64 = 0.2;
/// The chance that a scenario is 3-D (1/3).
pub const P_3D: f64 = 1.0 / 3.0;
/// The chance of static obstacles (0.4), then 1 … 4 of them.
pub const P_OBSTACLES: f64 = 0.4;
/// Most obstacles of a scenario (4).
pub const MAX_OBSTACLES: usize = 4;
/// The chance of an actuator bound (0.25), then u_max uniform in [3, 30] m/s².
pub const P_U_MAX: f64 = 0.25;
/// The range of u_max [m/s²].
pub const U_MAX: (f64, f64) = (3.0, 30.0);
/// The chance of the right-hand escape (0.25).
pub const P_ESCAPE: f64 = 0.25;
/// The chances of no constraint and of a disc (0.4 each; a half-plane otherwise).
pub const P_REGION: (f64, f64) = (0.4, 0.4);
/// The margin of a disc or half-plane beyond the farthest start or target [m], uniform in [1, 2].
pub const REGION_MARGIN: (f64, f64) = (1.0, 2.0);
/// Swap gains k1 [1/s²] uniform in [0.5, 1.5] and k2 [1/s] in [1, 2].
pub const GAINS: ((f64, f64), (f64, f64)) = ((0.5, 1.5), (1.0, 2.0));
/// Positions are rounded to whole millimetres (this many per metre), so
/// the text is the scene.
pub const GRID_PER_M: f64 = 1000.0;

/// Case `case` of `seed`, lasting `duration` [s].
#[must_use]
pub fn scene(seed: u64, case: usize, duration: f64) -> Scene {
    let mut rng = ChaCha8Rng::seed_from_u64(mix(&[seed, case as u64, 0x7363656e65]));
    let family = Family::ALL[rng.random_range(0..Family::ALL.len())];
    let dim = if rng.random_bool(P_3D) { 3 } else { 2 };
    let r = round(uniform(&mut rng, MIN_DISTANCE), 100.0);
    let sensing_range = round(uniform(&mut rng, SENSING_RANGE), 100.0);
    let gains = (round(uniform(&mut rng, GAINS.0), 100.0), round(uniform(&mut rng, GAINS.1), 100.0));
    let mut draw = Draw { rng, dim, spacing: r + CLEARANCE };
    let agents = match family {
        Family::Antipodal => draw.antipodal(),
        Family::Random => draw.random_pairs(),
        Family::Crossing => draw.crossing(),
        Family::Clusters => draw.clusters(),
    };
    let obstacles = if draw.rng.random_bool(P_OBSTACLES) { draw.obstacles(&agents, r) } else { Vec::new() };
    let region = draw.region(&agents);
    let rng = &mut draw.rng;
    let u_max = rng.random_bool(P_U_MAX).then(|| round(uniform(rng, U_MAX), 10.0));
    let escape = rng.random_bool(P_ESCAPE);
    Scene {
        name: format!("falsify-{seed}-{case}"),
        description: format!("world falsify: {} family, seed {seed}, case {case}", family.name()),
        family,
        dim,
        duration,
        sensing_range,
        r,
        gains,
        region,
        agents,
        obstacles,
        u_max,
        escape,
    }
}

/// The generator's state while it places one scene.
struct Draw {
    rng: ChaCha8Rng,
    dim: usize,
    /// The least distance between two starts (or two targets), r + [`CLEARANCE`] [m].
    spacing: f64,
}

impl Draw {
    /// N agents on a circle (a Fibonacci sphere in 3-D) of radius [1.2, 3]
    /// m, grown until neighbours are `spacing` apart; each bound for −p.
    fn antipodal(&mut self) -> Vec<Placed> {
        let n = self.rng.random_range(AGENTS.0..=AGENTS.1);
        let offset = self.rng.random_range(0.0..TAU);
        let unit: Vec<Vec3> = if self.dim == 2 {
            (0..n).map(|k| angle(offset + TAU * k as f64 / n as f64)).collect()
        } else {
            fibonacci_sphere(n, offset)
        };
        let closest = min_distance(&unit).unwrap_or(2.0);
        let radius = self.rng.random_range(1.2..3.0_f64).max((self.spacing + 0.005) / closest);
        let starts: Vec<Vec3> = unit.iter().map(|u| snap(&(u * radius))).collect();
        starts.iter().map(|p| Placed { p: *p, target: -p }).collect()
    }

    /// N random starts and N random targets in the box |x_k| ≤ e, e = f ·
    /// 0.75 spacing · N^(1/dim), f uniform in [1, 2], e ≥ 1 m.
    fn random_pairs(&mut self) -> Vec<Placed> {
        let n = self.rng.random_range(AGENTS.0..=AGENTS.1);
        let f = self.rng.random_range(1.0..2.0);
        let extent = (f * 0.75 * self.spacing * (n as f64).powf(1.0 / self.dim as f64)).max(1.0);
        let starts = self.scatter(n, extent, &Vec3::zeros());
        let targets = self.scatter(n, extent, &Vec3::zeros());
        starts.into_iter().zip(targets).map(|(p, target)| Placed { p, target }).collect()
    }

    /// Two streams at an angle in [45°, 135°], or four at right angles;
    /// 1 … 6 agents per stream in a column `gap` apart, starting L ∈ [1, 2]
    /// m before the centre and ending as far past it (the front agent
    /// farthest); 3-D streams at heights in [−0.3, 0.3] m.
    fn crossing(&mut self) -> Vec<Placed> {
        let streams = if self.rng.random_bool(0.5) { 2 } else { 4 };
        let per = self.rng.random_range(1..=(AGENTS.1 / streams).min(6));
        let theta = self.rng.random_range(0.0..TAU);
        let turn = self.rng.random_range(PI / 4.0..3.0 * PI / 4.0);
        let gap = self.spacing + 0.005 + self.rng.random_range(0.0..0.3);
        let lines: Vec<(Vec3, Vec3)> = (0..streams)
            .map(|s| {
                let a = if streams == 2 { theta + turn * s as f64 } else { theta + PI / 2.0 * s as f64 };
                let lateral = self.rng.random_range(-0.3..0.3);
                let height = if self.dim == 3 { self.rng.random_range(-0.3..0.3) } else { 0.0 };
                (angle(a), angle(a + PI / 2.0) * lateral + Vec3::z() * height)
            })
            .collect();
        let mut length = self.rng.random_range(1.0..2.0);
        for _ in 0..30 {
            let agents = columns(&lines, per, gap, length);
            if spaced(agents.iter().map(|a| a.p), self.spacing) && spaced(agents.iter().map(|a| a.target), self.spacing)
            {
                return agents;
            }
            length *= 1.25;
        }
        columns(&lines, per, gap, length)
    }

    /// Two or three clusters of 2 … 8 agents packed `spacing` + [0, 0.1] m
    /// apart in a ball, centred on a circle of radius [1.5, 3] m (grown
    /// until the balls are apart); cluster q is bound for cluster q + 1's
    /// place, its shape kept.
    fn clusters(&mut self) -> Vec<Placed> {
        let count = self.rng.random_range(2..=3);
        let per = self.rng.random_range(2..=(AGENTS.1 / count).min(8));
        let dense = self.spacing + self.rng.random_range(0.0..0.1);
        let ball = 0.75 * dense * (per as f64).powf(1.0 / self.dim as f64);
        let chord = 2.0 * (PI / count as f64).sin();
        let radius = self.rng.random_range(1.5..3.0_f64).max((2.0 * ball + 2.0 * dense) / chord);
        let offset = self.rng.random_range(0.0..TAU);
        let centres: Vec<Vec3> =
            (0..count).map(|q| snap(&(angle(offset + TAU * q as f64 / count as f64) * radius))).collect();
        let shapes: Vec<Vec<Vec3>> = (0..count).map(|_| self.scatter_in_ball(per, ball, dense)).collect::<Vec<_>>();
        let mut agents = Vec::new();
        for (q, shape) in shapes.iter().enumerate() {
            let next = centres[(q + 1) % count];
            agents.extend(shape.iter().map(|o| Placed { p: snap(&(centres[q] + o)), target: snap(&(next + o)) }));
        }
        agents
    }

    /// `n` points in the box |x_k| ≤ `extent` about `centre`, `spacing`
    /// apart (the box grows by 20 % after 200 n failed draws).
    fn scatter(&mut self, n: usize, extent: f64, centre: &Vec3) -> Vec<Vec3> {
        let mut extent = extent;
        loop {
            let mut points: Vec<Vec3> = Vec::with_capacity(n);
            for _ in 0..200 * n {
                let p = snap(&(centre + self.in_box(extent)));
                if points.iter().all(|q| (p - q).norm() >= self.spacing) {
                    points.push(p);
                    if points.len() == n {
                        return points;
                    }
                }
            }
            extent *= 1.2;
        }
    }

    /// `n` offsets in the ball of radius `ball`, `spacing` apart (the ball
    /// grows by 20 % after 200 n failed draws).
    fn scatter_in_ball(&mut self, n: usize, ball: f64, spacing: f64) -> Vec<Vec3> {
        let mut ball = ball;
        loop {
            let mut points: Vec<Vec3> = Vec::with_capacity(n);
            for _ in 0..200 * n {
                let p = snap(&self.in_box(ball));
                if p.norm() <= ball && points.iter().all(|q| (p - q).norm() >= spacing) {
                    points.push(p);
                    if points.len() == n {
                        return points;
                    }
                }
            }
            ball *= 1.2;
        }
    }

    /// A uniform point of the box |x_k| ≤ `extent` (z = 0 in 2-D).
    fn in_box(&mut self, extent: f64) -> Vec3 {
        let mut v = Vec3::zeros();
        for axis in 0..self.dim {
            v[axis] = self.rng.random_range(-extent..=extent);
        }
        v
    }
}

impl Draw {
    /// 1 … 4 static obstacles, uniform in the middle 60 % of the box of
    /// every start and target, each at least r + [`CLEARANCE`] from every
    /// start and target and 2r + [`CLEARANCE`] from the other obstacles
    /// (one that does not fit in 100 draws is left out).
    fn obstacles(&mut self, agents: &[Placed], r: f64) -> Vec<Vec3> {
        let count = self.rng.random_range(1..=MAX_OBSTACLES);
        let points: Vec<Vec3> = agents.iter().flat_map(|a| [a.p, a.target]).collect();
        let (lo, hi) = bounds(&points);
        let mut obstacles: Vec<Vec3> = Vec::new();
        for _ in 0..count {
            for _ in 0..100 {
                let mut o = Vec3::zeros();
                for axis in 0..self.dim {
                    let (mid, half) = ((lo[axis] + hi[axis]) / 2.0, 0.3 * (hi[axis] - lo[axis]));
                    o[axis] = mid + half * self.rng.random_range(-1.0..=1.0);
                }
                let o = snap(&o);
                let clear = points.iter().all(|p| (p - o).norm() >= r + CLEARANCE)
                    && obstacles.iter().all(|q| (q - o).norm() >= 2.0 * r + CLEARANCE);
                if clear {
                    obstacles.push(o);
                    break;
                }
            }
        }
        obstacles
    }

    /// None, a disc about the origin or a half-plane of random normal, the
    /// disc or plane [`REGION_MARGIN`] beyond the farthest start or target.
    fn region(&mut self, agents: &[Placed]) -> Region {
        let pick = self.rng.random::<f64>();
        let margin = round(uniform(&mut self.rng, REGION_MARGIN), 100.0);
        let points = agents.iter().flat_map(|a| [a.p, a.target]);
        if pick < P_REGION.0 {
            Region::None
        } else if pick < P_REGION.0 + P_REGION.1 {
            let far = points.map(|p| p.norm()).fold(0.0, f64::max);
            Region::Disc { radius: round_up(far + margin, 100.0) }
        } else {
            // The file's normal is the rounded one; the scenario normalises it.
            let normal = snap(&super::draw::direction(self.rng.random(), self.dim));
            let unit = normal / normal.norm();
            let far = points.map(|p| unit.dot(&p)).fold(f64::NEG_INFINITY, f64::max);
            Region::HalfPlane { normal, offset: round_up(far + margin, 100.0) }
        }
    }
}

/// The agents of crossing streams: per stream (direction d, offset o),
/// agent j starts at −(L + j gap) d + o and ends at (L + (per−1−j) gap) d + o.
fn columns(lines: &[(Vec3, Vec3)], per: usize, gap: f64, length: f64) -> Vec<Placed> {
    let mut agents = Vec::new();
    for (d, o) in lines {
        for j in 0..per {
            let p = o - d * (length + j as f64 * gap);
            let target = o + d * (length + (per - 1 - j) as f64 * gap);
            agents.push(Placed { p: snap(&p), target: snap(&target) });
        }
    }
    agents
}

/// `n` points of a Fibonacci lattice on the unit sphere, turned by `turn` about z.
fn fibonacci_sphere(n: usize, turn: f64) -> Vec<Vec3> {
    let golden = PI * (3.0 - 5.0_f64.sqrt());
    (0..n)
        .map(|k| {
            let z = 1.0 - 2.0 * (k as f64 + 0.5) / n as f64;
            let a = turn + golden * k as f64;
            let rho = (1.0 - z * z).sqrt();
            Vec3::new(rho * a.cos(), rho * a.sin(), z)
        })
        .collect()
}

/// The unit vector at angle `a` in the xy plane.
fn angle(a: f64) -> Vec3 {
    Vec3::new(a.cos(), a.sin(), 0.0)
}

/// The least distance between two of `points` (None for fewer than two).
fn min_distance(points: &[Vec3]) -> Option<f64> {
    let mut best: Option<f64> = None;
    for (k, p) in points.iter().enumerate() {
        for q in &points[k + 1..] {
            let d = (p - q).norm();
            best = Some(best.map_or(d, |b| b.min(d)));
        }
    }
    best
}

/// Every two of `points` at least `spacing` apart.
fn spaced(points: impl Iterator<Item = Vec3>, spacing: f64) -> bool {
    let v: Vec<Vec3> = points.collect();
    min_distance(&v).is_none_or(|d| d >= spacing)
}

/// The componentwise box of `points`.
fn bounds(points: &[Vec3]) -> (Vec3, Vec3) {
    let lo = points.iter().fold(Vec3::repeat(f64::INFINITY), |a, p| a.inf(p));
    let hi = points.iter().fold(Vec3::repeat(f64::NEG_INFINITY), |a, p| a.sup(p));
    (lo, hi)
}

/// A uniform draw in [lo, hi].
fn uniform(rng: &mut ChaCha8Rng, (lo, hi): (f64, f64)) -> f64 {
    rng.random_range(lo..=hi)
}

/// `x` rounded to whole 1/`per` (`per` = 100: to 0.01), the nearest
/// float to that decimal.
fn round(x: f64, per: f64) -> f64 {
    (x * per).round() / per
}

/// `x` rounded up to whole 1/`per`.
fn round_up(x: f64, per: f64) -> f64 {
    (x * per).ceil() / per
}

/// `v` rounded to whole millimetres in every component.
fn snap(v: &Vec3) -> Vec3 {
    v.map(|x| round(x, GRID_PER_M))
}

#[cfg(test)]
#[path = "generate_tests.rs"]
mod tests;
