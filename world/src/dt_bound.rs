//! The tick bound of `world check` (docs/design.md §15, (S7)): the largest
//! dt + delay at which the sampled condition (S1) can still hold, from the
//! closing speeds, r, r0 and the barrier's far value α ε1.

use safeswarm_scenario::Scenario;
use serde::Serialize;

/// What `world check` reports about dt.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DtBound {
    /// Closing speed v used [m/s]: the larger of 2V (the speed bound) and
    /// the fastest closing pair at t = 0 (agents and obstacles).
    pub closing_speed: f64,
    /// L of (S7): the uncontrolled rate of a collision factor z¹ [1/s].
    pub factor_rate: f64,
    /// dt_max = α ε1 / L [s]: one tick (plus delay) of uncontrolled motion
    /// may not use up the factor's whole far value α ε1.
    pub dt_max: f64,
    /// The largest sensing-to-actuation delay that still fits, dt_max − dt [s]
    /// (0 when dt alone exceeds the bound).
    pub delay_max: f64,
    /// The scenario's dt [s].
    pub dt: f64,
    /// dt ≤ dt_max.
    pub holds: bool,
}

/// The fastest closing speed −eᵀv/‖e‖ over all pairs at t = 0 [m/s].
fn initial_closing_speed(scenario: &Scenario) -> f64 {
    let mut states = scenario.initial.clone();
    states.extend(scenario.obstacle_states(0.0));
    let mut fastest = 0.0_f64;
    for i in 0..scenario.initial.len() {
        for x in &states[i + 1..] {
            let e = states[i].p - x.p;
            let d = e.norm();
            if d > 0.0 {
                fastest = fastest.max(-e.dot(&(states[i].q - x.q)) / d);
            }
        }
    }
    fastest
}

/// (S7): with ṡ ≤ 2 r0 v / D, |χ'| ≤ 3 ε1, |χ''| ≤ 6 ε1 on the band,
/// L = 6 ε1 ṡ² + 3 ε1 · 2 v² / D + 3 α ε1 ṡ bounds |ż¹| under zero relative
/// acceleration, and dt_max = α ε1 / L.
#[must_use]
pub fn dt_bound(scenario: &Scenario, speed_bound: f64) -> DtBound {
    let p = &scenario.system.params;
    let v = initial_closing_speed(scenario).max(2.0 * speed_bound);
    let d = p.collision_denominator();
    let s_dot = 2.0 * p.r0 * v / d;
    let rate = 6.0 * p.eps1 * s_dot * s_dot + 6.0 * p.eps1 * v * v / d + 3.0 * p.alpha * p.eps1 * s_dot;
    let dt_max = if rate > 0.0 { p.far_factor() / rate } else { f64::INFINITY };
    DtBound {
        closing_speed: v,
        factor_rate: rate,
        dt_max,
        delay_max: (dt_max - scenario.dt).max(0.0),
        dt: scenario.dt,
        holds: scenario.dt <= dt_max,
    }
}
