//! `world run SCENARIO --in-process`: the whole closed loop in one process
//! (docs/runtime.md §1), with the same sensing, control, integration and verification
//! code as the multi-process run.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use safeswarm_control::Perception;
use safeswarm_control::system::ControlOutput;
use safeswarm_interfaces::Scenario;
use safeswarm_verify::record::RecordError;
use safeswarm_verify::{Ledger, Summary};

use crate::drive::{Collected, Controls, DriveOptions, Judges, Source, Tick, drive};
use crate::outcome::Outcome;

/// Options of a run.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// Apply δ_i (false: `--no-safety`, the nominal controller alone).
    pub safety: bool,
    /// `--record FILE.csv`.
    pub record: Option<PathBuf>,
    /// Show a progress bar on a terminal (after the first second).
    pub progress: bool,
}

/// A progress bar that appears only on a terminal and only once the run has
/// lasted a second.
pub struct Progress {
    bar: ProgressBar,
    start: Instant,
    shown: bool,
    enabled: bool,
}

impl Progress {
    /// A hidden bar for `ticks` ticks.
    #[must_use]
    pub fn new(ticks: u64, enabled: bool) -> Self {
        let bar = ProgressBar::with_draw_target(Some(ticks), ProgressDrawTarget::hidden());
        bar.set_style(
            ProgressStyle::with_template("{bar:40} {pos}/{len} ticks  {per_sec}  eta {eta}  {msg}")
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        Self { bar, start: Instant::now(), shown: false, enabled }
    }

    /// Sets the position (cheap; call every tick).
    pub fn set(&mut self, tick: u64, message: impl FnOnce() -> String) {
        if !self.enabled || !tick.is_multiple_of(64) {
            return;
        }
        if !self.shown && self.start.elapsed() > Duration::from_secs(1) {
            self.bar.set_draw_target(ProgressDrawTarget::stderr());
            self.shown = true;
        }
        if self.shown {
            self.bar.set_position(tick);
            self.bar.set_message(message());
        }
    }

    /// Removes the bar.
    pub fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

/// The controllers in this process: agent i's control is computed from
/// its view as soon as it is sensed.
struct Local<'a> {
    scenario: &'a Scenario,
    safety: bool,
    outputs: Vec<ControlOutput>,
}

impl Source for Local<'_> {
    type Error = RecordError;

    fn begin(&mut self, _k: u64) -> Result<(), RecordError> {
        self.outputs.clear();
        Ok(())
    }

    fn sensed(
        &mut self,
        _tick: Tick<'_>,
        i: usize,
        view: &Perception<'_>,
        controls: &mut Controls,
    ) -> Result<(), String> {
        let o = self.scenario.system.control(i, view, self.safety).map_err(|e| e.to_string())?;
        if let Some(detail) = self.scenario.runaway(&o.u) {
            return Err(detail);
        }
        controls.u[i] = o.u;
        controls.nominal[i] = o.u_nominal;
        self.outputs.push(o);
        Ok(())
    }

    fn collect(&mut self, _: Tick<'_>, _: &mut Ledger, _: &mut Controls) -> Result<Collected, RecordError> {
        Ok(Collected::Go)
    }

    fn outputs(&self) -> Option<&[ControlOutput]> {
        Some(&self.outputs)
    }
}

/// Runs the scenario in one process; returns the outcome and the summary.
///
/// # Errors
/// The recording cannot be written.
pub fn run_in_process(scenario: &Scenario, options: &RunOptions) -> Result<(Outcome, Summary), RecordError> {
    let start = Instant::now();
    let mut local = Local { scenario, safety: options.safety, outputs: Vec::with_capacity(scenario.system.n_agents()) };
    let mut judges = Judges::new(scenario);
    let drive_options = DriveOptions { record: options.record.clone(), progress: options.progress };
    drive(scenario, &mut local, &mut judges, &drive_options)?;
    let summary = judges.ledger.merged(judges.verifier.summary(start.elapsed().as_secs_f64()));
    Ok((Outcome::of(&summary), summary))
}
