//! The age (S8) and hold (S9)–(S11) of sampled mode: predictions, and the
//! reduction to (S1)–(S2) at age 0, hold 1.

use super::*;
use crate::constraint::Constraint;
use crate::dynamics::Model;
use crate::nominal::Nominal;
use crate::params::BarrierParams;
use crate::sampled::SafetyConfig;
use crate::system::{AgentSpec, LinkMode};

/// Two double integrators in a disc of radius 2 and one obstacle, in sampled
/// mode at dt = 1 ms.
fn sampled_system(age_ticks: u32, hold_ticks: u32, u_in_force: Vec3) -> System {
    let spec = |target: Vec3| AgentSpec {
        model: Model::DoubleIntegrator,
        constraint: Constraint::Disc { radius: 2.0 },
        nominal: Nominal::Swap { k1: 1.0, k2: 1.0, target },
        offset: Vec3::zeros(),
        informed: false,
    };
    let agents = vec![spec(Vec3::new(1.5, 0.0, 0.0)), spec(Vec3::new(-1.5, 0.0, 0.0))];
    let mut s = System::new(2, BarrierParams::default(), agents, 1, vec![], LinkMode::Directed);
    s.safety =
        SafetyConfig { mode: SampledMode, age_ticks, hold_ticks, u_in_force, dt: 1e-3, ..SafetyConfig::default() };
    s
}

use crate::sampled::SafetyMode::Sampled as SampledMode;

fn own() -> AgentState {
    AgentState::new(Vec3::new(-0.6, 0.1, 0.0), Vec3::new(0.8, -0.2, 0.0))
}

fn sensed() -> Vec<Neighbor> {
    vec![
        Neighbor { index: 1, state: AgentState::new(Vec3::new(0.4, 0.0, 0.0), Vec3::new(-0.5, 0.1, 0.0)) },
        Neighbor { index: 2, state: AgentState::new(Vec3::new(0.0, 0.9, 0.0), Vec3::new(0.05, -0.02, 0.0)) },
    ]
}

fn perception(neighbors: &[Neighbor]) -> Perception<'_> {
    Perception { own: own(), neighbors, leader: None, t: 2.0 }
}

#[test]
fn an_aged_neighbor_is_where_its_velocity_takes_it_in_k_ticks() {
    let u = Vec3::new(0.3, -1.2, 0.0);
    let k = 37;
    let system = sampled_system(k, 1, u);
    let nbs = sensed();
    let aged = Aged::of(&system, 0, &perception(&nbs)).expect("age > 0 predicts");
    for (a, s) in aged.neighbors.iter().zip(&nbs) {
        let mut p = s.state.p;
        for _ in 0..k {
            p += s.state.q * 1e-3;
        }
        assert!((a.state.p - p).norm() < 1e-12, "{} vs {p}", a.state.p);
        assert_eq!(a.state.q, s.state.q);
    }
    // Its own state: k ticks of the world's integrator under the u in force.
    let mut x = own();
    for _ in 0..k {
        x = rk4_step(&Model::DoubleIntegrator, &x, &u, 1e-3);
    }
    assert_eq!(aged.own, x);
    // A double integrator under constant u: p + q T + u T²/2 exactly (to rounding).
    let t = f64::from(k) * 1e-3;
    assert!((aged.own.p - (own().p + own().q * t + u * (t * t / 2.0))).norm() < 1e-12);
    assert!((aged.t - (2.0 + t)).abs() < 1e-12);
}

#[test]
fn age_zero_or_paper_mode_predicts_nothing() {
    let nbs = sensed();
    assert!(Aged::of(&sampled_system(0, 5, Vec3::zeros()), 0, &perception(&nbs)).is_none());
    let mut paper = sampled_system(10, 10, Vec3::zeros());
    paper.safety.mode = crate::sampled::SafetyMode::Paper;
    assert!(Aged::of(&paper, 0, &perception(&nbs)).is_none());
    // And paper mode's control ignores the age and hold entirely.
    let mut plain = paper.clone();
    plain.safety = SafetyConfig::default();
    let a = paper.control(0, &perception(&nbs), true).expect("finite");
    let b = plain.control(0, &perception(&nbs), true).expect("finite");
    assert_eq!(a, b);
}

#[test]
fn hold_one_is_the_one_tick_condition_bit_for_bit() {
    let system = sampled_system(0, 1, Vec3::zeros());
    let nbs = sensed();
    let hold = Hold::new(&system, &nbs);
    assert_eq!(hold.steps.len(), 1);
    // (S1): agents held, the obstacle moved on by one tick.
    assert_eq!(hold.steps[0][0].state.p, nbs[0].state.p + nbs[0].state.q * 0.0);
    assert_eq!(hold.steps[0][1].state.p, nbs[1].state.p + nbs[1].state.q * (0.0 + 1e-3));
    let (b0, _) = system.local_barrier(0, &own(), &nbs);
    assert_eq!(hold.target(b0.value), (1.0 - 8.0 * 1e-3) * b0.value);
    for u in [Vec3::new(1.0, 2.0, 0.0), Vec3::new(-30.0, 4.0, 0.0), Vec3::zeros()] {
        let next = rk4_step(&Model::DoubleIntegrator, &own(), &u, 1e-3);
        let (b1, _) = system.local_barrier(0, &next, &hold.steps[0]);
        let score = hold.score(&system, 0, &own(), &u);
        assert_eq!((score.inside, score.value), (1, b1.value));
    }
    assert_eq!(hold.span(1e-3), 1e-3);
}

#[test]
fn a_hold_sees_the_neighbors_move_and_weighs_every_tick() {
    let system = sampled_system(0, 50, Vec3::zeros());
    let nbs = sensed();
    let hold = Hold::new(&system, &nbs);
    assert_eq!(hold.steps.len(), 50);
    let last = &hold.steps[49];
    assert!((last[0].state.p - (nbs[0].state.p + nbs[0].state.q * 0.049)).norm() < 1e-12);
    assert!((last[1].state.p - (nbs[1].state.p + nbs[1].state.q * 0.050)).norm() < 1e-12);
    let rho: f64 = 1.0 - 8.0 * 1e-3;
    // (S14): β_50 = (1 + ρ^100)/2.
    assert!((hold.target(2.0) - (1.0 + rho.powi(100))).abs() < 1e-12);
    assert!((hold.span(1e-3) - 0.05).abs() < 1e-15);
}

#[test]
fn a_long_hold_sees_what_one_tick_does_not() {
    // Agent 0 heads for agent 1 at 1 m/s, 0.9 m apart: one tick of coasting
    // stays inside C_01; 200 ticks of it leave C_01 (at 115 ticks).
    let nbs = vec![Neighbor { index: 1, state: AgentState::new(Vec3::new(0.9, 0.0, 0.0), Vec3::zeros()) }];
    let me = AgentState::new(Vec3::zeros(), Vec3::new(1.0, 0.0, 0.0));
    let one = sampled_system(0, 1, Vec3::zeros());
    let long = sampled_system(0, 200, Vec3::zeros());
    let coast = Vec3::zeros();
    let one_tick = Hold::new(&one, &nbs).score(&one, 0, &me, &coast);
    assert!(one_tick.inside == 1 && one_tick.value > 0.0, "{one_tick:?}");
    let coasting = Hold::new(&long, &nbs).score(&long, 0, &me, &coast);
    assert_eq!(coasting.value, f64::NEG_INFINITY);
    assert!(coasting.inside < 200, "{coasting:?}");
    // The rule with the long hold therefore brakes harder than with one tick.
    let p = Perception { own: me, neighbors: &nbs, leader: None, t: 0.0 };
    let u_one = one.control(0, &p, true).expect("finite").u;
    let u_long = long.control(0, &p, true).expect("finite").u;
    assert!(u_long.x < u_one.x, "long hold u {u_long} vs one tick {u_one}");
}

/// Agents 0 and 1 head-on along x, `gap` apart, each closing at `speed`:
/// each computes its command for an `hold`-tick hold seeing the other at
/// constant velocity; both are then held at once for the hold. The true
/// smallest level or value of the pair's factor over the hold.
fn both_held(gap: f64, speed: f64, hold: u32) -> f64 {
    let system = sampled_system(0, hold, Vec3::zeros());
    let x0 = AgentState::new(Vec3::new(-gap / 2.0, 0.0, 0.0), Vec3::new(speed, 0.0, 0.0));
    let x1 = AgentState::new(Vec3::new(gap / 2.0, 0.0, 0.0), Vec3::new(-speed, 0.0, 0.0));
    let seen = |index: u32, x: AgentState| vec![Neighbor { index, state: x }];
    let u0 = system.control(0, &Perception { own: x0, neighbors: &seen(1, x1), leader: None, t: 0.0 }, true);
    let u1 = system.control(1, &Perception { own: x1, neighbors: &seen(0, x0), leader: None, t: 0.0 }, true);
    let (u0, u1) = (u0.expect("finite").u, u1.expect("finite").u);
    let (mut a, mut b) = (x0, x1);
    let mut least = f64::INFINITY;
    for _ in 0..hold {
        a = rk4_step(&Model::DoubleIntegrator, &a, &u0, 1e-3);
        b = rk4_step(&Model::DoubleIntegrator, &b, &u1, 1e-3);
        least = least.min(system.local_barrier(0, &a, &seen(1, b)).0.least);
    }
    least
}

#[test]
fn the_shared_floor_is_s1_at_one_tick_and_composes_for_two_agents() {
    let rho = 1.0 - 8.0 * 1e-3;
    assert_eq!(floor(rho, 1, 1), rho, "H = 1 is (S1) exactly");
    for hold in [2, 50, 100, 10_000] {
        let mut last = 1.0;
        let mut ticks = vec![1, 2, hold / 2, hold];
        ticks.sort_unstable();
        ticks.dedup();
        for s in ticks {
            let beta = floor(rho, s, hold);
            // Two shares of the drop 1 − β_s leave 2β_s − 1 = ρ^(2s).
            let both = rho.powi(i32::try_from(2 * s).expect("small"));
            assert!((2.0 * beta - 1.0 - both).abs() < 1e-12, "H {hold} s {s}");
            assert!(beta >= rho.powi(i32::try_from(s).expect("small")), "stricter than ρ^s");
            assert!(beta >= 0.5 && beta <= last, "in [1/2, 1], falling with s");
            last = beta;
        }
    }
}

/// The weights make the weighted minimum reach β_H B exactly when every
/// tick meets its own floor: checked for commands that meet it and
/// commands that do not.
#[test]
fn the_weighted_minimum_is_every_tick_against_its_floor() {
    let system = sampled_system(0, 100, Vec3::zeros());
    let nbs = sensed();
    let hold = Hold::new(&system, &nbs);
    let rho = 1.0 - 8.0 * 1e-3;
    let (b0, _) = system.local_barrier(0, &own(), &nbs);
    let mut verdicts = Vec::new();
    for u in [Vec3::new(-0.4, 0.3, 0.0), Vec3::new(-3.0, 0.5, 0.0), Vec3::new(2.0, 0.0, 0.0), Vec3::zeros()] {
        let score = hold.score(&system, 0, &own(), &u);
        let mut x = own();
        let mut every_tick = true;
        for (s, neighbors) in (1..).zip(&hold.steps) {
            x = rk4_step(&Model::DoubleIntegrator, &x, &u, 1e-3);
            let b = system.local_barrier(0, &x, neighbors).0.value;
            every_tick &= b >= floor(rho, s, 100) * b0.value * (1.0 - 1e-12);
        }
        assert_eq!(score.value >= hold.target(b0.value) * (1.0 - 1e-12), every_tick, "u {u:?}: {score:?}");
        verdicts.push(every_tick);
    }
    assert!(verdicts.contains(&true) && verdicts.contains(&false), "both cases: {verdicts:?}");
}

/// (S14): two agents head-on, each computing its command for a long hold
/// with the other at constant velocity, then both held at once. With each
/// agent's own floor ρ^s these pairs left C_01 within the hold (measured
/// on a grid of 1648 starting states inside C_01: 22 that ρ^s lost and the
/// shared floor keeps, none the other way; docs/design.md §20).
#[test]
fn two_agents_acting_at_once_on_their_shared_budget_stay_inside() {
    for (hold, gap, speed) in [(150, 0.775, 0.1), (200, 0.82, 0.1), (200, 0.94, 0.2), (200, 1.12, 0.6)] {
        let least = both_held(gap, speed, hold);
        assert!(least > 0.0, "H {hold}, gap {gap} m, closing at 2 × {speed} m/s: least factor {least}");
    }
}

/// (S15): 2 cm from r and closing at 1.2 m/s, already outside C_01, so
/// every candidate leaves. The nominal pulls on towards the target beyond
/// the neighbour and (S2′) caps δ at η κ ℓ / (H dt) = 0.8 m/s²: the
/// nominal with its δ, what the rule took by default, goes deeper than
/// braking. The rule takes the one that goes least deep.
#[test]
fn when_every_command_leaves_the_one_that_goes_least_deep_is_taken() {
    let system = sampled_system(0, 100, Vec3::zeros());
    let me = AgentState::new(Vec3::new(-0.16, 0.0, 0.0), Vec3::new(0.6, 0.0, 0.0));
    let nbs = vec![Neighbor { index: 1, state: AgentState::new(Vec3::new(0.16, 0.0, 0.0), Vec3::new(-0.6, 0.0, 0.0)) }];
    assert!(system.local_barrier(0, &me, &nbs).0.outside, "the test starts outside");
    let out = system.control(0, &Perception { own: me, neighbors: &nbs, leader: None, t: 0.0 }, true).expect("finite");
    let hold = Hold::new(&system, &nbs);
    let chosen = hold.score(&system, 0, &me, &out.u);
    assert_eq!(chosen.value, f64::NEG_INFINITY, "{chosen:?}");
    for base in [out.u_nominal, -2.0 * me.q, -8.0 * me.q] {
        let other = hold.score(&system, 0, &me, &base);
        assert!(chosen.least >= other.least, "chosen {chosen:?} vs {base}: {other:?}");
    }
    assert!(out.u.x < out.u_nominal.x, "it brakes against the nominal: {} vs {}", out.u, out.u_nominal);
}

/// (S16) is (S1) evaluated directly: B_i after one RK4 tick under u, the
/// agents held and the obstacle moved on a tick, against (1 − κ dt) B_i now,
/// whatever hold and age the system was configured with.
#[test]
fn the_held_command_check_is_s1_for_one_tick_at_age_zero() {
    for (age, hold_ticks) in [(0, 1), (40, 150)] {
        let system = sampled_system(age, hold_ticks, Vec3::new(3.0, 0.0, 0.0));
        let nbs = sensed();
        let p = perception(&nbs);
        let moved: Vec<Neighbor> = nbs
            .iter()
            .map(|nb| {
                let h = if nb.index < 2 { 0.0 } else { 1e-3 };
                Neighbor { index: nb.index, state: AgentState::new(nb.state.p + nb.state.q * h, nb.state.q) }
            })
            .collect();
        let (b0, _) = system.local_barrier(0, &own(), &nbs);
        let mut seen = [false; 2];
        for ux in [-4e5, -4e3, 0.0, 4e3, 4e4, 2e5, 4e5, 1e6] {
            let u = Vec3::new(ux, 0.5 * ux, 0.0);
            let next = rk4_step(&Model::DoubleIntegrator, &own(), &u, 1e-3);
            let (b1, _) = system.local_barrier(0, &next, &moved);
            let expected = !b1.outside && b1.value >= (1.0 - 8.0 * 1e-3) * b0.value;
            assert_eq!(meets_one_tick(&system, 0, &p, &u), expected, "u = {u}, age {age}, hold {hold_ticks}");
            seen[usize::from(expected)] = true;
        }
        assert_eq!(seen, [true, true], "the sweep has commands on both sides of (S1)");
    }
}

/// Agent 0 already inside agent 1's disc of radius r: no command meets
/// (S1) there, not even rest.
#[test]
fn outside_a_constraint_no_held_command_passes() {
    let system = sampled_system(0, 1, Vec3::zeros());
    let nbs = vec![Neighbor { index: 1, state: AgentState::new(own().p + Vec3::new(0.1, 0.0, 0.0), Vec3::zeros()) }];
    let p = perception(&nbs);
    assert!(system.local_barrier(0, &own(), &nbs).0.outside, "the premise: 0.1 m < r");
    for u in [Vec3::zeros(), Vec3::new(-50.0, 0.0, 0.0), Vec3::new(50.0, 0.0, 0.0)] {
        assert!(!meets_one_tick(&system, 0, &p, &u), "u = {u}");
    }
}
