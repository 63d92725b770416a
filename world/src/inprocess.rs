//! `world run SCENARIO --in-process`: the whole closed loop in one process
//! (docs/runtime.md §1), with the same sensing, control, integration and verification
//! code as the multi-process run.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::Context;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use safeswarm_control::system::ControlOutput;
use safeswarm_control::{Neighbor, Perception, Vec3};
use safeswarm_interfaces::Scenario;
use safeswarm_verify::record::Recorder;
use safeswarm_verify::{Event, EventKind, Ledger, Summary, Verifier};

use crate::outcome::Outcome;
use crate::truth::Truth;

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

/// Runs the scenario in one process; returns the outcome and the summary.
pub fn run_in_process(scenario: &Scenario, options: &RunOptions) -> anyhow::Result<(Outcome, Summary)> {
    let start = Instant::now();
    let system = &scenario.system;
    let n = system.n_agents();
    let ticks = scenario.ticks();
    let mut truth = Truth::new(scenario);
    let mut verifier = Verifier::new(scenario);
    let mut ledger = Ledger::new(n);
    let mut recorder = options.record.as_ref().map(|p| Recorder::create(p, scenario)).transpose()?;
    let mut neighbors: Vec<Neighbor> = Vec::with_capacity(64);
    let mut outputs: Vec<ControlOutput> = Vec::with_capacity(n);
    let mut controls = vec![Vec3::zeros(); n];
    let mut nominal = vec![Vec3::zeros(); n];
    let mut progress = Progress::new(ticks, options.progress);
    'ticks: for k in 0..=ticks {
        let t = truth.time(scenario);
        outputs.clear();
        for i in 0..n {
            let (leader, report) = truth.sense(scenario, i, &mut neighbors);
            if report.dropped > 0 {
                ledger.fault(Event {
                    tick: k,
                    t,
                    kind: EventKind::NeighborOverflow,
                    agents: vec![i],
                    detail: format!("{} entities within R did not fit the sensing sample", report.dropped),
                });
            }
            let perception = Perception { own: truth.agents()[i], neighbors: &neighbors, leader, t };
            match system.control(i, &perception, options.safety) {
                Ok(o) => {
                    if let Some(detail) = scenario.runaway(&o.u) {
                        verifier.runaway(k, i, detail);
                        break 'ticks;
                    }
                    controls[i] = o.u;
                    nominal[i] = o.u_nominal;
                    outputs.push(o);
                }
                Err(e) => {
                    verifier.runaway(k, i, e.to_string());
                    break 'ticks;
                }
            }
        }
        let frame = truth.frame((k, t), &controls, &nominal, Some(&outputs));
        let record = verifier.observe(&frame);
        if let Some(r) = recorder.as_mut() {
            r.write_tick(&frame, record)?;
            r.write_events(verifier.current())?;
        }
        progress.set(k, String::new);
        if k == ticks {
            break;
        }
        truth.step(scenario, &controls);
        if let Some(i) = truth.first_non_finite() {
            verifier.runaway(k + 1, i, safeswarm_interfaces::messages::RUNAWAY_STATE.into());
            break;
        }
    }
    progress.finish();
    if let Some(r) = recorder.as_mut() {
        r.finish().context("finishing the recording")?;
    }
    let summary = ledger.merged(verifier.summary(start.elapsed().as_secs_f64()));
    let outcome = Outcome::of(&summary);
    Ok((outcome, summary))
}
