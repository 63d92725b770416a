//! Sampled mode's actuator stage for held commands (docs/design.md §20,
//! "(S16) The held command"). In real time an agent's command stays in
//! force until its next one lands, or until the agent is hung (200 missed
//! deadlines): a command computed for an estimated hold of H ticks can be
//! applied for many more, unchecked, and a large evasive command held twice
//! as long as it was checked for breaks a constraint (tests/delay.rs'
//! crossing under heavy-tailed jitter, one run in about a hundred under
//! load). So each tick, a healthy agent's command that was not computed on
//! this tick's sample is checked by (S1) on the truth (one tick, age 0,
//! `safeswarm_control::hold::meets_one_tick`): one that meets it is applied
//! unchanged, one that does not is replaced, for this tick, by the rule's
//! own choice from the truth (the `takeover` fallback's control). The
//! agent's command stays its last one and is checked again next tick.
//! A command computed on this tick's sample is never checked: lockstep and
//! in-process runs are unchanged.

use safeswarm_control::sampled::SafetyMode;
use safeswarm_control::system::ControlOutput;
use safeswarm_control::{Neighbor, Vec3};
use safeswarm_scenario::Scenario;
use safeswarm_verify::Ledger;

use crate::drive::Controls;
use crate::truth::Truth;

/// Whether the stage applies to `scenario`: in sampled mode only.
#[must_use]
pub fn applies(scenario: &Scenario) -> bool {
    scenario.system.safety.mode == SafetyMode::Sampled
}

/// Agent i's held command `u` at `truth`: `Ok(None)` when it meets (S1)
/// there as it will be applied (clipped to the agent's `u_max`, as the
/// world clips every control), else the rule's own control from the truth
/// to apply instead. The view is the agent's sensing of the truth (the
/// `takeover` fallback's). `scratch` is a neighbour buffer kept from call
/// to call.
///
/// # Errors
/// The rule's control cannot be computed or exceeds the scenario's runaway
/// bound (the run stops as for any runaway, docs/design.md §12).
pub fn check(
    scenario: &Scenario,
    truth: &Truth,
    i: usize,
    u: &Vec3,
    scratch: &mut Vec<Neighbor>,
) -> Result<Option<ControlOutput>, String> {
    let (perception, _) = truth.perceive(scenario, i, scratch);
    let system = &scenario.system;
    let applied = scenario.u_max[i].map_or(*u, |m| safeswarm_control::saturation::clip(u, m));
    if safeswarm_control::hold::meets_one_tick(system, i, &perception, &applied) {
        return Ok(None);
    }
    let o = system.control(i, &perception, true).map_err(|e| format!("the held command's stage of agent {i}: {e}"))?;
    match scenario.runaway(&o.u) {
        Some(detail) => Err(format!("the held command's stage of agent {i}: {detail}")),
        None => Ok(Some(o)),
    }
}

/// The stage on agent i's held command in `controls` (not computed on
/// this tick's sample): when it fails [`check`], the rule's control from
/// the truth replaces it for this tick, flagged and counted in `ledger`
/// (`guard_overrides`). The world's agent processes and the falsifier's
/// silent agents (docs/falsify.md §3) go through this one function.
///
/// # Errors
/// As [`check`]: the rule's control ran away.
pub fn apply(
    scenario: &Scenario,
    truth: &Truth,
    i: usize,
    controls: &mut Controls,
    ledger: &mut Ledger,
    scratch: &mut Vec<Neighbor>,
) -> Result<(), String> {
    if let Some(o) = check(scenario, truth, i, &controls.u[i], scratch)? {
        (controls.u[i], controls.nominal[i], controls.replaced[i]) = (o.u, o.u_nominal, true);
        ledger.guard_overrides(1);
    }
    Ok(())
}

#[cfg(test)]
#[path = "sampled_stage_tests.rs"]
mod tests;
