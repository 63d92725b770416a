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
    let aged = system.aged(0, &perception(&nbs)).expect("age > 0 predicts");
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
    assert!(sampled_system(0, 5, Vec3::zeros()).aged(0, &perception(&nbs)).is_none());
    let mut paper = sampled_system(10, 10, Vec3::zeros());
    paper.safety.mode = crate::sampled::SafetyMode::Paper;
    assert!(paper.aged(0, &perception(&nbs)).is_none());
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
    let hold = system.hold(&nbs);
    assert_eq!(hold.steps.len(), 1);
    // (S1): agents held, the obstacle moved on by one tick.
    assert_eq!(hold.steps[0][0].state.p, nbs[0].state.p + nbs[0].state.q * 0.0);
    assert_eq!(hold.steps[0][1].state.p, nbs[1].state.p + nbs[1].state.q * (0.0 + 1e-3));
    let (b0, _) = system.local_barrier(0, &own(), &nbs);
    assert_eq!(hold.target(b0.value), (1.0 - 8.0 * 1e-3) * b0.value);
    for u in [Vec3::new(1.0, 2.0, 0.0), Vec3::new(-30.0, 4.0, 0.0), Vec3::zeros()] {
        let next = rk4_step(&Model::DoubleIntegrator, &own(), &u, 1e-3);
        let (b1, _) = system.local_barrier(0, &next, &hold.steps[0]);
        let score = system.hold_score(0, &own(), &hold, &u);
        assert_eq!((score.inside, score.value), (1, b1.value));
    }
    assert_eq!(hold.span(1e-3), 1e-3);
}

#[test]
fn a_hold_sees_the_neighbors_move_and_weighs_every_tick() {
    let system = sampled_system(0, 50, Vec3::zeros());
    let nbs = sensed();
    let hold = system.hold(&nbs);
    assert_eq!(hold.steps.len(), 50);
    let last = &hold.steps[49];
    assert!((last[0].state.p - (nbs[0].state.p + nbs[0].state.q * 0.049)).norm() < 1e-12);
    assert!((last[1].state.p - (nbs[1].state.p + nbs[1].state.q * 0.050)).norm() < 1e-12);
    let rho: f64 = 1.0 - 8.0 * 1e-3;
    assert!((hold.target(2.0) - 2.0 * rho.powi(50)).abs() < 1e-12);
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
    let one_tick = one.hold_score(0, &me, &one.hold(&nbs), &coast);
    assert!(one_tick.inside == 1 && one_tick.value > 0.0, "{one_tick:?}");
    let coasting = long.hold_score(0, &me, &long.hold(&nbs), &coast);
    assert_eq!(coasting.value, f64::NEG_INFINITY);
    assert!(coasting.inside < 200, "{coasting:?}");
    // The rule with the long hold therefore brakes harder than with one tick.
    let p = Perception { own: me, neighbors: &nbs, leader: None, t: 0.0 };
    let u_one = one.control(0, &p, true).expect("finite").u;
    let u_long = long.control(0, &p, true).expect("finite").u;
    assert!(u_long.x < u_one.x, "long hold u {u_long} vs one tick {u_one}");
}
