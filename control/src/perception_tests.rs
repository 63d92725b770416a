//! The sensing rule: the neighbours within R up to the capacity, the
//! leader by a_i0 of (46) and, when range-limited, strictly within R.

use super::*;
use crate::Vec3;
use crate::constraint::Constraint;
use crate::dynamics::Model;
use crate::nominal::Nominal;
use crate::system::{AgentSpec, LinkMode};

/// R of [`BarrierParams::default`] [m].
fn range() -> f64 {
    BarrierParams::default().sensing_range
}

/// Three planar double integrators, agent 1 informed, and one obstacle.
fn system() -> System {
    let spec = |informed| AgentSpec {
        model: Model::DoubleIntegrator,
        constraint: Constraint::None,
        nominal: Nominal::Flocking { consensus_gain: 2.0, leader_gain: 2.0 },
        offset: Vec3::zeros(),
        informed,
    };
    System::new(2, BarrierParams::default(), vec![spec(false), spec(true), spec(false)], 1, vec![], LinkMode::Directed)
}

fn at(x: f64, y: f64) -> AgentState {
    AgentState::new(Vec3::new(x, y, 0.0), Vec3::new(0.1 * x, -0.2, 0.0))
}

fn leader(x: f64, range_limited: bool) -> LeaderSignal {
    LeaderSignal { state: at(x, 0.0), range_limited }
}

#[test]
fn a_broadcast_leader_is_heard_by_informed_agents_only_at_any_distance() {
    let (s, own) = (system(), at(0.0, 0.0));
    let far = leader(100.0 * range(), false);
    assert_eq!(far.sensed_by(&s, 1, &own), Some(far.state), "informed: a_i0 = 1");
    assert_eq!(far.sensed_by(&s, 0, &own), None, "not informed: a_i0 = 0");
    assert_eq!(far.sensed_by(&s, 3, &own), None, "an index outside the system is not informed");
}

#[test]
fn a_range_limited_leader_is_sensed_strictly_within_r() {
    let (s, own) = (system(), at(0.0, 0.0));
    let inside = leader(range() * (1.0 - 1e-12), true);
    assert_eq!(inside.sensed_by(&s, 1, &own), Some(inside.state));
    assert_eq!(leader(range(), true).sensed_by(&s, 1, &own), None, "d = R is not sensed");
    assert_eq!(inside.sensed_by(&s, 0, &own), None, "range does not inform an agent");
}

#[test]
fn perceive_is_the_neighbour_rule_and_the_leader_rule_at_the_scene() {
    let s = system();
    let r = range();
    // Agent 1 at the origin; agent 0 within R, agent 2 at exactly R, the
    // obstacle (index 3) within R.
    let states = [at(0.5 * r, 0.0), at(0.0, 0.0), at(0.0, r), at(-0.25 * r, 0.1)];
    let mut grid = Grid::new(r, true);
    grid.rebuild(states.iter().map(|x| x.p));
    let signal = leader(2.0 * r, true);
    let scene = Scene { states: &states, grid: &grid, leader: Some(signal), t: 1.5, capacity: 8 };
    let mut out = Vec::new();
    let (p, report) = perceive(&s, 1, &scene, &mut out);
    let indices: Vec<u32> = p.neighbors.iter().map(|n| n.index).collect();
    assert_eq!(indices, [0, 3], "within R, strictly, in index order");
    assert_eq!(p.neighbors[1].state, states[3]);
    assert_eq!((p.own, p.t, p.leader, report.dropped), (states[1], 1.5, None, 0), "the leader is 2R away");
    let near = Scene { leader: Some(leader(0.5 * r, true)), capacity: 1, ..scene };
    let (p, report) = perceive(&s, 1, &near, &mut out);
    assert_eq!(p.neighbors.iter().map(|n| n.index).collect::<Vec<_>>(), [3], "the nearest one kept");
    assert_eq!((p.leader, report.dropped), (Some(at(0.5 * r, 0.0)), 1));
    let (p, _) = perceive(&s, 0, &near, &mut out);
    assert_eq!(p.leader, None, "agent 0 is not informed");
}
