//! The verifier on the swap's initial state, with one agent moved onto its
//! neighbour: onsets are events, every tick is counted, and the verdict
//! comes from the truth only.

use safeswarm_control::{AgentState, Vec3};
use safeswarm_scenario::Scenario;

use super::{Frame, Verifier};
use crate::EventKind;

fn swap() -> Scenario {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/swap.toml");
    Scenario::load(&path).expect("the swap loads")
}

/// Observes `agents` at each tick of `ticks`, controls zero.
fn observe(v: &mut Verifier, sc: &Scenario, agents: &[AgentState], ticks: impl Iterator<Item = u64>) {
    let obstacles: Vec<_> = sc.obstacle_states(0.0).collect();
    let zeros = vec![Vec3::zeros(); agents.len()];
    for tick in ticks {
        let frame = Frame {
            tick,
            t: tick as f64 * sc.dt,
            agents,
            obstacles: &obstacles,
            leader: None,
            controls: &zeros,
            nominal: &zeros,
            outputs: None,
            grid: None,
        };
        v.observe(&frame);
    }
}

/// The swap's start with agent 0 at 0.05 m from agent 1 (r = 0.3).
fn collided(sc: &Scenario) -> Vec<AgentState> {
    let mut agents = sc.initial.clone();
    agents[0].p = agents[1].p + Vec3::new(0.05, 0.0, 0.0);
    agents
}

#[test]
fn the_initial_state_is_safe() {
    let sc = swap();
    let mut v = Verifier::new(&sc);
    observe(&mut v, &sc, &sc.initial, 0..3);
    let s = v.summary(1.5);
    assert_eq!((s.ticks, s.first_tick, s.last_tick), (3, Some(0), Some(2)));
    assert_eq!(s.safety_violations + s.certificate_violations, 0);
    assert!(s.violations.is_empty());
    assert_eq!(s.verdict, "safe");
    assert_eq!(s.wall_time, 1.5);
}

#[test]
fn a_collision_is_one_event_while_it_lasts_and_counted_every_tick() {
    let sc = swap();
    let mut v = Verifier::new(&sc);
    observe(&mut v, &sc, &collided(&sc), 10..15);
    let s = v.summary(0.0);
    let collisions: Vec<_> = s.violations.iter().filter(|e| e.kind == EventKind::Collision).collect();
    assert_eq!(collisions.len(), 1, "{:?}", s.violations);
    assert_eq!((collisions[0].tick, collisions[0].agents.clone()), (10, vec![0, 1]));
    assert!(s.safety_violations >= 5, "every tick counts: {}", s.safety_violations);
    assert_eq!(s.min_agent_distance.map(|d| (d * 1e6).round() / 1e6), Some(0.05));
    assert_eq!(s.verdict, "violated");
}

#[test]
fn a_gap_in_observation_starts_a_new_event() {
    let sc = swap();
    let mut v = Verifier::new(&sc);
    let agents = collided(&sc);
    observe(&mut v, &sc, &agents, 10..12);
    observe(&mut v, &sc, &agents, 20..21);
    let ticks: Vec<u64> =
        v.current().violations.iter().filter(|e| e.kind == EventKind::Collision).map(|e| e.tick).collect();
    assert_eq!(ticks, vec![10, 20]);
}

#[test]
fn a_runaway_is_a_violation() {
    let sc = swap();
    let mut v = Verifier::new(&sc);
    observe(&mut v, &sc, &sc.initial, 0..2);
    v.runaway(2, 4, "‖u‖ beyond the bound".into());
    let s = v.summary(0.0);
    let r = s.runaway.clone().expect("the runaway");
    assert_eq!((r.kind, r.tick, r.agents), (EventKind::Runaway, 2, vec![4]));
    assert_eq!(s.violations.last().map(|e| e.kind), Some(EventKind::Runaway));
    assert_eq!(s.verdict, "violated");
}

#[test]
fn the_verifier_keeps_no_fault_counters() {
    let sc = swap();
    let mut v = Verifier::new(&sc);
    observe(&mut v, &sc, &sc.initial, 0..2);
    let s = v.summary(0.0);
    assert!(s.faults.is_empty());
    assert_eq!((s.rejected_messages, s.stale_commands, s.deadline_misses), (0, 0, 0));
    assert!(s.deadline_misses_per_agent.is_empty(), "the ledger sets them: {:?}", s.deadline_misses_per_agent);
}

/// One tick of the swap with agent 0's applied u and its control terms
/// L_f B = −κB + `lf_shift`, b = (−1, 0, 0), B = 1 (so Ḃ + κB = lf_shift + u_x);
/// agent 0 bounded by `u_max`, the others unbounded.
fn saturation_of(u0: Vec3, u_max: Option<f64>, lf_shift: f64) -> (u64, u64) {
    let mut sc = swap();
    sc.u_max = vec![None; sc.initial.len()];
    sc.u_max[0] = u_max;
    let kappa = sc.system.params.kappa;
    let mut outputs = vec![super::UNDEFINED_OUTPUT; sc.initial.len()];
    outputs[0].lf_b = -kappa + lf_shift;
    outputs[0].b = Vec3::new(-1.0, 0.0, 0.0);
    outputs[0].barrier = 1.0;
    let mut controls = vec![Vec3::new(50.0, 0.0, 0.0); sc.initial.len()];
    controls[0] = u0;
    let obstacles: Vec<_> = sc.obstacle_states(0.0).collect();
    let zeros = vec![Vec3::zeros(); sc.initial.len()];
    let mut v = Verifier::new(&sc);
    v.observe(&Frame {
        tick: 7,
        t: 7.0 * sc.dt,
        agents: &sc.initial,
        obstacles: &obstacles,
        leader: None,
        controls: &controls,
        nominal: &zeros,
        outputs: Some(&outputs),
        grid: None,
    });
    let b = &v.current().beyond;
    for f in [&b.saturated_ticks, &b.saturated_unsafe] {
        assert!(f.agents.iter().all(|a| a.agent == 0 && a.first_tick == 7), "{f:?}");
    }
    (b.saturated_ticks.ticks, b.saturated_unsafe.ticks)
}

#[test]
fn saturated_ticks_and_saturated_unsafe_from_the_applied_control() {
    // (u_0, u_max_0, L_f B + κB, (saturated, unsafe))
    let table = [
        (Vec3::new(1.0, 0.0, 0.0), Some(2.0), -1.0, (0, 0)),
        (Vec3::new(2.0, 0.0, 0.0), Some(2.0), -1.0, (1, 0)),
        (Vec3::new(-2.0, 0.0, 0.0), Some(2.0), -1.0, (1, 1)),
        (Vec3::new(0.0, 2.0, 0.0), Some(2.0), -1.0, (1, 1)),
        (Vec3::new(0.0, 2.0, 0.0), Some(2.0), 0.0, (1, 0)),
        (Vec3::new(-2.0, 0.0, 0.0), None, -1.0, (0, 0)),
    ];
    for (u, u_max, shift, expect) in table {
        assert_eq!(saturation_of(u, u_max, shift), expect, "u = {u:?}, u_max = {u_max:?}, shift {shift}");
    }
}
