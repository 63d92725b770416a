//! `world sweep-umax`: the scenario run in process once per actuator bound
//! u_max (every agent the same bound), each run judged from the truth, and
//! the smallest bound of the list from which on every run stays safe
//! (docs/design.md §17). In process, so every figure is deterministic.

use safeswarm_scenario::{LoadError, Scenario};
use safeswarm_verify::Summary;
use safeswarm_wire::exit::{self, HasExitCode};
use serde::Serialize;

use crate::inprocess::{InProcessError, RunOptions, run_in_process};

/// Why a sweep failed.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// No bound was given.
    #[error("--values: give at least one u_max [m/s²]")]
    Empty,
    /// A bound is not finite and > 0.
    #[error(transparent)]
    Value(#[from] LoadError),
    /// A run failed (the sweep records nothing: its worker threads could
    /// not be started).
    #[error(transparent)]
    Run(#[from] InProcessError),
}

impl HasExitCode for SweepError {
    fn exit_code(&self) -> u8 {
        match self {
            SweepError::Empty => exit::USAGE,
            SweepError::Value(e) => e.exit_code(),
            SweepError::Run(e) => e.exit_code(),
        }
    }
}

/// One run of the sweep.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SweepRow {
    /// The bound of every agent [m/s²].
    pub u_max: f64,
    /// The run's verdict ("safe", "violated").
    pub verdict: String,
    /// No safety violation and no runaway.
    pub safe: bool,
    /// Safety violations (ticks × items).
    pub safety_violations: u64,
    /// Ticks where the paper's certificate (23) failed.
    pub certificate_violations: u64,
    /// Agent-ticks at the bound.
    pub saturated_ticks: u64,
    /// Agent-ticks at the bound where Ḃ_i + κB_i < 0.
    pub saturated_unsafe: u64,
    /// The first of them.
    pub first_saturated_unsafe_tick: Option<u64>,
    /// A control or state ran away (the tick).
    pub runaway_tick: Option<u64>,
    /// min d over agent pairs [m].
    pub min_agent_distance: Option<f64>,
    /// min d over agent–obstacle pairs [m].
    pub min_obstacle_distance: Option<f64>,
    /// max goal error at the end [m].
    pub max_goal_error: Option<f64>,
}

impl SweepRow {
    fn of(u_max: f64, s: &Summary) -> Self {
        let b = &s.beyond;
        Self {
            u_max,
            verdict: s.verdict.clone(),
            safe: !b.safety_lost,
            safety_violations: s.safety_violations,
            certificate_violations: s.certificate_violations,
            saturated_ticks: b.saturated_ticks.ticks,
            saturated_unsafe: b.saturated_unsafe.ticks,
            first_saturated_unsafe_tick: b.saturated_unsafe.first_tick,
            runaway_tick: s.runaway.as_ref().map(|r| r.tick),
            min_agent_distance: s.min_agent_distance,
            min_obstacle_distance: s.min_obstacle_distance,
            max_goal_error: s.max_goal_error,
        }
    }
}

/// The sweep's report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SweepReport {
    /// The scenario's name.
    pub scenario: String,
    /// The safety mode ("paper", "sampled").
    pub mode: &'static str,
    /// One row per bound, smallest first.
    pub rows: Vec<SweepRow>,
    /// The smallest bound of the list from which on every run is safe
    /// (None: the largest is not).
    pub smallest_safe: Option<f64>,
}

/// Runs `scenario` once per bound of `values` [m/s²]; `on_run(k, u_max)`
/// is told before each run.
///
/// # Errors
/// No value, a value not finite and > 0 (named `--values`), or a run failed.
pub fn sweep_umax(
    scenario: &Scenario,
    values: &[f64],
    mut on_run: impl FnMut(usize, f64),
) -> Result<SweepReport, SweepError> {
    if values.is_empty() {
        return Err(SweepError::Empty);
    }
    let bounded: Vec<(f64, Scenario)> = values
        .iter()
        .map(|&v| Ok((v, scenario.clone().with_u_max("--values", v)?)))
        .collect::<Result<_, LoadError>>()?;
    let mut bounded = bounded;
    bounded.sort_by(|a, b| a.0.total_cmp(&b.0));
    bounded.dedup_by(|a, b| a.0 == b.0);
    let options = RunOptions { safety: true, record: None, progress: false, threads: None, run_meta: None };
    let mut rows = Vec::with_capacity(bounded.len());
    for (k, (v, sc)) in bounded.iter().enumerate() {
        on_run(k, *v);
        let summary = run_in_process(sc, &options)?.summary;
        rows.push(SweepRow::of(*v, &summary));
    }
    Ok(SweepReport {
        scenario: scenario.name.clone(),
        mode: scenario.system.safety.mode.name(),
        smallest_safe: smallest_safe(&rows),
        rows,
    })
}

/// The smallest u_max of `rows` (sorted ascending) such that it and every
/// larger one are safe.
fn smallest_safe(rows: &[SweepRow]) -> Option<f64> {
    let unsafe_above = rows.iter().rposition(|r| !r.safe);
    match unsafe_above {
        Some(k) => rows.get(k + 1).map(|r| r.u_max),
        None => rows.first().map(|r| r.u_max),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(u_max: f64, safe: bool) -> SweepRow {
        SweepRow {
            u_max,
            verdict: String::new(),
            safe,
            safety_violations: 0,
            certificate_violations: 0,
            saturated_ticks: 0,
            saturated_unsafe: 0,
            first_saturated_unsafe_tick: None,
            runaway_tick: None,
            min_agent_distance: None,
            min_obstacle_distance: None,
            max_goal_error: None,
        }
    }

    #[test]
    fn the_smallest_safe_bound_has_only_safe_bounds_above_it() {
        // (safe flags of bounds 1, 2, 3, 4, expected)
        let table: [(&[bool], Option<f64>); 5] = [
            (&[true, true, true, true], Some(1.0)),
            (&[false, true, true, true], Some(2.0)),
            (&[false, true, false, true], Some(4.0)),
            (&[true, true, true, false], None),
            (&[], None),
        ];
        for (flags, expect) in table {
            let rows: Vec<SweepRow> = flags.iter().enumerate().map(|(k, &s)| row(k as f64 + 1.0, s)).collect();
            assert_eq!(smallest_safe(&rows), expect, "{flags:?}");
        }
    }
}
