//! The guarded mode's actuator stage (docs/design.md §21, "Runtime
//! assurance"): after the controls are collected and clipped, each agent's
//! command is passed once more through the agent's own rule (G9), on what
//! that agent senses at this tick — every agent and obstacle within R,
//! never a capped sample. A command the agent computed on this tick's
//! sample is admissible and passes unchanged; a late, stale, lying or
//! fallback command is replaced by the rule's choice. The guarantee under
//! delay and faults rests on this stage.

use safeswarm_control::sampled::SafetyMode;
use safeswarm_control::{Neighbor, Vec3};
use safeswarm_scenario::Scenario;

use crate::truth::Truth;

/// Whether the stage applies to `scenario`: in the guarded mode only.
#[must_use]
pub fn applies(scenario: &Scenario) -> bool {
    scenario.system.safety.mode == SafetyMode::Guarded
}

/// Passes every agent's command `u` through the rule (G9) at `truth`;
/// returns how many it changed. `scratch` is the neighbour buffer, kept
/// from tick to tick.
pub fn apply(scenario: &Scenario, truth: &Truth, u: &mut [Vec3], scratch: &mut Vec<Neighbor>) -> usize {
    let system = &scenario.system;
    let mut changed = 0;
    for (i, ui) in u.iter_mut().enumerate() {
        truth.sense_unbounded(scenario, i, scratch);
        let own = truth.agents()[i];
        let guarded = system.guarded(i, &own, scratch, ui);
        if guarded != *ui {
            changed += 1;
            *ui = guarded;
        }
    }
    changed
}
