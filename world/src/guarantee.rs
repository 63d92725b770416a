//! `world check`'s word on the Guarantee (docs/design.md §21): whether the
//! scenario meets the guarded mode's assumptions and starts inside its
//! invariant set (G8), and why not.

use safeswarm_control::obstacle::ObstacleMotion;
use safeswarm_control::sampled::SafetyMode;
use safeswarm_scenario::Scenario;
use serde::Serialize;

/// What `world check` says of the Guarantee.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GuaranteeReport {
    /// The scenario's safety mode.
    pub safety_mode: String,
    /// The mode is the guarded one, its assumptions hold and the start lies
    /// in the invariant set: no collision and no constraint breach for any
    /// nominal controller (docs/design.md §21).
    pub holds: bool,
    /// Why it does not, one sentence each (empty when it holds).
    pub reasons: Vec<String>,
    /// The braking deceleration a_i of the first agent [m/s²].
    pub brake_accel: f64,
    /// The longest stopping segment ℓ of the first agent [m].
    pub reach: f64,
    /// The speed bound that ℓ implies for the first agent, √(2 a ℓ) [m/s].
    pub speed_limit: f64,
}

/// The Guarantee's report of `scenario`.
#[must_use]
pub fn guarantee(scenario: &Scenario) -> GuaranteeReport {
    let system = &scenario.system;
    let mut reasons = Vec::new();
    if system.safety.mode != SafetyMode::Guarded {
        reasons.push(format!(
            "the safety mode is \"{}\": only the guarded mode guarantees safety for any controller",
            system.safety.mode.name()
        ));
    }
    reasons.extend(system.guard_assumption_breaks());
    for (k, o) in scenario.obstacles.iter().enumerate() {
        if !matches!(o, ObstacleMotion::Static { .. }) {
            reasons.push(format!("obstacle {k} moves: the guarantee covers static obstacles only"));
        }
    }
    let obstacles: Vec<_> = scenario.obstacle_states(0.0).collect();
    const SHOWN: usize = 10;
    let breaches = system.guard_breaches(&scenario.initial, &obstacles);
    reasons.extend(breaches.iter().take(SHOWN).map(|b| format!("the start is outside the invariant set: {b}")));
    if breaches.len() > SHOWN {
        reasons.push(format!("… and {} more breaches of the invariant set at the start", breaches.len() - SHOWN));
    }
    let first = system.guard_limits(0);
    GuaranteeReport {
        safety_mode: system.safety.mode.name().into(),
        holds: reasons.is_empty(),
        reasons,
        brake_accel: first.brake,
        reach: first.reach,
        speed_limit: safeswarm_control::guard::braking::speed_bound(first.reach, first.brake),
    }
}
