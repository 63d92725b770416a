//! The guarded mode's actuator stage (docs/design.md §21, "Runtime
//! assurance"): after the controls are collected and clipped, each agent's
//! command is passed once more through the agent's own rule (G9), on what
//! that agent senses at this tick — every agent and obstacle within R,
//! never a capped sample. A command the agent computed on this tick's
//! sample is admissible and passes unchanged; a late, stale, lying or
//! fallback command is replaced by the rule's choice. The guarantee under
//! delay and faults rests on this stage.

use rayon::prelude::*;
use safeswarm_control::sampled::SafetyMode;
use safeswarm_control::{Neighbor, Vec3};
use safeswarm_scenario::Scenario;

use crate::truth::Truth;

/// Whether the stage applies to `scenario`: in the guarded mode only.
#[must_use]
pub fn applies(scenario: &Scenario) -> bool {
    scenario.system.safety.mode == SafetyMode::Guarded
}

/// Fewest agents a worker takes at a time on the pool.
const MIN_AGENTS_PER_JOB: usize = 32;

/// Passes every agent's command `u` through the rule (G9) at `truth`, on
/// `pool` if given (each agent's command depends on the truth alone: the
/// same commands either way); marks the ones it changed in `replaced` and
/// returns how many. `scratch` is the neighbour buffer of the sequential
/// path, kept from tick to tick.
pub fn apply(
    scenario: &Scenario,
    truth: &Truth,
    (u, replaced): (&mut [Vec3], &mut [bool]),
    scratch: &mut Vec<Neighbor>,
    pool: Option<&rayon::ThreadPool>,
) -> usize {
    let guard = |i: usize, (ui, marked): (&mut Vec3, &mut bool), scratch: &mut Vec<Neighbor>| {
        truth.sense_unbounded(scenario, i, scratch);
        let guarded = scenario.system.guarded(i, &truth.agents()[i], scratch, ui);
        if guarded == *ui {
            return 0;
        }
        (*ui, *marked) = (guarded, true);
        1
    };
    match pool {
        None => u.iter_mut().zip(replaced.iter_mut()).enumerate().map(|(i, c)| guard(i, c, scratch)).sum(),
        Some(pool) => pool.install(|| {
            u.par_iter_mut()
                .zip(replaced.par_iter_mut())
                .enumerate()
                .with_min_len(MIN_AGENTS_PER_JOB)
                .map_init(Vec::new, |scratch, (i, c)| guard(i, c, scratch))
                .sum()
        }),
    }
}
