//! The guard's math (docs/design.md §21): the backup's identities, the
//! plane's symmetry, and the invariance of (G8) under the rule (G9) for
//! any requested command, at random states.

use super::braking::{brake, look_ahead, step, stop_distance, stop_point};
use super::cell::stopping_segment;
use super::geometry::{Segment, closest_points};
use crate::constraint::Constraint;
use crate::dynamics::Model;
use crate::math::{AgentState, Vec3};
use crate::nominal::Nominal;
use crate::params::BarrierParams;
use crate::perception::Neighbor;
use crate::sampled::SafetyMode;
use crate::system::{AgentSpec, LinkMode, System};

const DT: f64 = 1e-3;

/// A small deterministic generator (xorshift64*), so the tests need no crate.
struct Rng(u64);

impl Rng {
    fn unit(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }
    fn vec(&mut self, scale: f64, dim: usize) -> Vec3 {
        let z = if dim == 3 { self.range(-scale, scale) } else { 0.0 };
        Vec3::new(self.range(-scale, scale), self.range(-scale, scale), z)
    }
}

/// The tick-by-tick distance of the backup, braking tick by tick.
fn braked_distance(v0: f64, a: f64) -> f64 {
    let (mut p, mut q) = (Vec3::zeros(), Vec3::new(v0, 0.0, 0.0));
    for _ in 0..1_000_000 {
        if q.norm() == 0.0 {
            break;
        }
        (p, q) = step(&p, &q, &brake(&q, a, DT), DT);
    }
    p.x
}

#[test]
fn the_stop_distance_is_what_braking_tick_by_tick_travels() {
    for (v, a) in [(0.0, 5.0), (0.0004, 5.0), (0.005, 5.0), (1.0, 5.0), (2.75, 2.0), (10.0, 50.0)] {
        let s = stop_distance(v, a, DT);
        assert!(
            (s - braked_distance(v, a)).abs() <= 1e-12 * (1.0 + s),
            "v {v} a {a}: {s} vs {}",
            braked_distance(v, a)
        );
        // Above the continuous v²/(2a) by at most a dt²/8.
        assert!(s >= v * v / (2.0 * a) - 1e-15 && s <= v * v / (2.0 * a) + a * DT * DT / 8.0 + 1e-15);
    }
}

#[test]
fn a_braking_tick_leaves_the_rest_of_the_stopping_and_look_ahead_segments() {
    let mut rng = Rng(7);
    for _ in 0..2000 {
        let a = rng.range(0.5, 20.0);
        let x = AgentState::new(rng.vec(3.0, 3), rng.vec(4.0, 3));
        let (p1, q1) = step(&x.p, &x.q, &brake(&x.q, a, DT), DT);
        let (end0, end1) = (stop_point(&x.p, &x.q, a, DT), stop_point(&p1, &q1, a, DT));
        assert!((end0 - end1).norm() <= 1e-12, "stop point moved by {}", (end0 - end1).norm());
        // The new look-ahead reach stays within the old (G3).
        let (v0, v1) = (x.q.norm(), q1.norm());
        let gone = (p1 - x.p).norm();
        assert!(gone + look_ahead(v1, a) <= look_ahead(v0, a) + 1e-12, "v {v0} a {a}");
    }
}

#[test]
fn the_closest_points_of_two_segments_beat_a_fine_sampling() {
    let mut rng = Rng(11);
    for _ in 0..300 {
        let s = Segment { a: rng.vec(2.0, 3), b: rng.vec(2.0, 3) };
        let t = Segment { a: rng.vec(2.0, 3), b: rng.vec(2.0, 3) };
        let (c1, c2) = closest_points(&s, &t);
        let d = (c1 - c2).norm();
        let mut best = f64::INFINITY;
        for i in 0..=60 {
            for j in 0..=60 {
                let x = s.a + (s.b - s.a) * (f64::from(i) / 60.0);
                let y = t.a + (t.b - t.a) * (f64::from(j) / 60.0);
                best = best.min((x - y).norm());
            }
        }
        assert!(d <= best + 1e-12, "{d} > sampled {best}");
    }
}

fn swarm(n: usize, constraint: Constraint, u_max: Option<f64>) -> System {
    let spec = AgentSpec {
        model: Model::DoubleIntegrator,
        constraint,
        nominal: Nominal::Swap { k1: 1.0, k2: 1.0, target: Vec3::zeros() },
        offset: Vec3::zeros(),
        informed: false,
    };
    let mut s = System::new(2, BarrierParams::default(), vec![spec; n], 2, vec![], LinkMode::Directed);
    s.safety.mode = SafetyMode::Guarded;
    s.safety.dt = DT;
    s.u_max = vec![u_max; n];
    s
}

/// Random states inside the invariant set (G8): placed one by one, kept
/// when no breach appears.
fn inside(system: &System, rng: &mut Rng, obstacles: &[AgentState], dim: usize) -> Vec<AgentState> {
    let mut agents = Vec::new();
    while agents.len() < system.n_agents() {
        let x = AgentState::new(rng.vec(2.5, dim), rng.vec(2.0, dim));
        agents.push(x);
        if !system.guard_breaches(&agents, obstacles).is_empty() {
            agents.pop();
        }
    }
    agents
}

fn sensed(states: &[AgentState], i: usize, range: f64) -> Vec<Neighbor> {
    (0..states.len())
        .filter(|&j| j != i && (states[j].p - states[i].p).norm() < range)
        .map(|j| Neighbor { index: j as u32, state: states[j] })
        .collect()
}

/// The Guarantee's step (docs/design.md §21): from any state inside (G8),
/// whatever every agent requests — here huge random commands — the
/// guarded commands keep every agent inside (G8) a tick later, and no
/// distance falls to r, over many ticks of random requests.
#[test]
fn any_requests_keep_the_invariant_set_tick_after_tick() {
    for (seed, constraint, u_max, dim) in [
        (1, Constraint::Disc { radius: 3.0 }, None, 2),
        (2, Constraint::None, Some(3.0), 2),
        (3, Constraint::HalfPlane { normal: Vec3::new(0.6, 0.8, 0.0), offset: 2.6 }, Some(40.0), 3),
    ] {
        let mut rng = Rng(seed);
        let system = swarm(6, constraint, u_max);
        let obstacles = [AgentState::new(Vec3::new(0.4, -0.2, 0.0), Vec3::zeros()); 1];
        let mut agents = inside(&system, &mut rng, &obstacles, dim);
        let mut all: Vec<AgentState> = agents.iter().chain(&obstacles).copied().collect();
        for tick in 0..1500 {
            let us: Vec<Vec3> = (0..agents.len())
                .map(|i| {
                    let request = rng.vec(if tick % 3 == 0 { 500.0 } else { 20.0 }, dim);
                    let nb = sensed(&all, i, system.params.sensing_range);
                    system.guarded(i, &agents[i], &nb, &request)
                })
                .collect();
            for (x, u) in agents.iter_mut().zip(&us) {
                if let Some(m) = u_max {
                    assert!(u.norm() <= m * (1.0 + 1e-12), "‖u‖ {} above u_max {m}", u.norm());
                }
                let (p, q) = step(&x.p, &x.q, u, DT);
                *x = AgentState::new(p, q);
            }
            all = agents.iter().chain(&obstacles).copied().collect();
            let all = agents.len() + obstacles.len();
            let slack = super::invariant::VERIFY_SLACK;
            let breaches = system.guard_breaches_near(&agents, &obstacles, slack, |_, v| (0..all).for_each(&mut *v));
            assert!(breaches.is_empty(), "seed {seed} tick {tick}: {breaches:?}");
            for (i, x) in agents.iter().enumerate() {
                let c = constraint.evaluate(&x.p, &x.q).c;
                assert!(c > 0.0, "seed {seed} tick {tick}: c_{i} = {c}");
            }
        }
    }
}

#[test]
fn an_admissible_request_is_applied_unchanged_and_the_rule_is_idempotent() {
    let system = swarm(2, Constraint::Disc { radius: 3.0 }, None);
    let states = [
        AgentState::new(Vec3::new(-1.0, 0.0, 0.0), Vec3::new(1.0, 0.0, 0.0)),
        AgentState::new(Vec3::new(1.0, 0.0, 0.0), Vec3::new(-1.0, 0.0, 0.0)),
    ];
    let nb = sensed(&states, 0, 2.0);
    // Gentle and away from the partner: unchanged, bit for bit.
    let away = Vec3::new(-0.5, 0.1, 0.0);
    assert_eq!(system.guarded(0, &states[0], &nb, &away), away);
    // Hard towards it: changed, and the changed command is kept as it is.
    let hard = Vec3::new(5000.0, 0.0, 0.0);
    let once = system.guarded(0, &states[0], &nb, &hard);
    assert_ne!(once, hard);
    assert_eq!(system.guarded(0, &states[0], &nb, &once), once);
}

#[test]
fn the_two_ends_of_a_pair_compute_the_same_plane() {
    let mut rng = Rng(5);
    let system = swarm(2, Constraint::None, None);
    for _ in 0..200 {
        let x = [AgentState::new(rng.vec(2.0, 3), rng.vec(2.0, 3)), AgentState::new(rng.vec(2.0, 3), rng.vec(2.0, 3))];
        let a = system.guard_limits(0).brake;
        let (s0, s1) = (stopping_segment(&x[0], a, DT), stopping_segment(&x[1], a, DT));
        let h0 = super::cell::cell(&x[0], &sensed(&x, 0, 10.0), (a, |j| system.guard_limits(j)), 2, (0.3, DT));
        let h1 = super::cell::cell(&x[1], &sensed(&x, 1, 10.0), (a, |j| system.guard_limits(j)), 2, (0.3, DT));
        if let (Some(f0), Some(f1)) = (h0.first(), h1.first()) {
            assert_eq!(f0.normal, -f1.normal);
            let left = f0.bound + f1.bound + 0.3;
            assert!(left.abs() <= 1e-12, "the two bounds leave the gap between them, up to rounding: {left}");
            // Each segment lies on its own side with half the gap to spare when they are that far apart.
            let (c0, c1) = closest_points(&s0, &s1);
            if (c0 - c1).norm() >= 0.3 {
                for p in [s0.a, s0.b] {
                    assert!(h0[0].excess(&p) <= 1e-12);
                }
                for p in [s1.a, s1.b] {
                    assert!(h1[0].excess(&p) <= 1e-12);
                }
            }
        }
    }
}

/// The applied u of a guarded agent is the guard's output exactly, however
/// large the nominal: û + (g − û) is 0 in floating point for ‖û‖ = 10¹⁷
/// where g brakes, which would let the agent coast into its neighbour. A
/// closed loop of such pushes keeps the pair inside S and apart.
#[test]
fn a_huge_nominal_is_guarded_exactly_not_rounded_away() {
    use crate::perception::Perception;
    let system = swarm(2, Constraint::None, None);
    let rest = AgentState::new(Vec3::new(1.5, 0.0, 0.0), Vec3::zeros());
    for push in [1e16, 1e17, f64::INFINITY] {
        let mut own = AgentState::new(Vec3::zeros(), Vec3::new(2.0, 0.0, 0.0));
        let nb = [Neighbor { index: 1, state: rest }];
        for tick in 0..2000 {
            let p = Perception { own, neighbors: &nb, leader: None, t: 0.0 };
            let out = system.control_with(0, &p, true, |_| Vec3::new(push, 0.0, 0.0)).expect("a finite command");
            assert_eq!(out.u, system.guarded(0, &own, &nb, &out.u), "û = {push}, tick {tick}: admissible as applied");
            let (p1, q1) = step(&own.p, &own.q, &out.u, DT);
            own = AgentState::new(p1, q1);
            assert!(system.guard_breaches(&[own, rest], &[]).is_empty(), "û = {push}, tick {tick}: {own:?}");
        }
        assert!((rest.p - own.p).norm() > 0.3 && own.q.norm() < 1e-9, "û = {push}: stopped short, {own:?}");
    }
}
