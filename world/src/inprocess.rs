//! `world run SCENARIO --in-process`: the whole closed loop in one process
//! (docs/runtime.md §1), with the same sensing, control, integration and verification
//! code as the multi-process run.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use safeswarm_control::Perception;
use safeswarm_control::system::ControlOutput;
use safeswarm_scenario::Scenario;
use safeswarm_verify::record::RecordError;
use safeswarm_verify::{Ledger, Summary};

use safeswarm_wire::exit::{self, HasExitCode};

use crate::drive::{Collected, Controls, DriveOptions, Judges, Observe, Sensed, Source, Tick, drive};
use crate::outcome::Outcome;
use crate::parallel::{Parallel, ThreadsError, control_of, thread_count};

/// Options of a run.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// Apply δ_i (false: `--no-safety`, the nominal controller alone).
    pub safety: bool,
    /// `--record FILE.csv`.
    pub record: Option<PathBuf>,
    /// Show a progress bar on a terminal (after the first second).
    pub progress: bool,
    /// Worker threads of the per-agent sensing and control (`--threads`;
    /// `None`: every core; 1: sequential, no pool).
    pub threads: Option<usize>,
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
/// its view as soon as it is sensed, or every agent's on the pool
/// ([`Parallel`]) when the run has one and enough agents.
struct Local<'a> {
    scenario: &'a Scenario,
    safety: bool,
    outputs: Vec<ControlOutput>,
    parallel: Parallel,
    sensed: Vec<Sensed>,
}

impl Source for Local<'_> {
    type Error = InProcessError;

    /// Every command was computed by the agents' own rule from this tick's
    /// truth (or is the nominal alone, `--no-safety`): the stage would
    /// repeat it, unless a sensing sample may have been capped (more than
    /// MAX_NEIGHBORS + 1 bodies), when the stage sees what the sample left out.
    fn actuator_guard(&self) -> bool {
        let bodies = self.scenario.system.n_agents() + self.scenario.obstacles.len();
        self.safety && bodies > safeswarm_scenario::capacity::MAX_NEIGHBORS + 1
    }

    fn begin(&mut self, _k: u64) -> Result<(), InProcessError> {
        if !self.parallel.applies() {
            self.outputs.clear();
        }
        Ok(())
    }

    fn sensed(
        &mut self,
        _tick: Tick<'_>,
        i: usize,
        view: &Perception<'_>,
        controls: &mut Controls,
    ) -> Result<(), String> {
        let o = control_of((self.scenario, self.safety), i, view)?;
        controls.u[i] = o.u;
        controls.nominal[i] = o.u_nominal;
        self.outputs.push(o);
        Ok(())
    }

    fn sense_all(&mut self, tick: Tick<'_>, controls: &mut Controls) -> Option<&[Sensed]> {
        let n = self.scenario.system.n_agents();
        if !self.parallel.applies() {
            return None;
        }
        self.outputs.resize(n, ControlOutput::default());
        self.sensed.resize(n, Sensed::default());
        self.parallel.sense_and_control((self.scenario, self.safety), tick, &mut self.outputs, &mut self.sensed);
        let mut count = n;
        for (i, (o, s)) in self.outputs.iter().zip(&self.sensed).enumerate() {
            if s.runaway.is_some() {
                count = i + 1;
                break;
            }
            controls.u[i] = o.u;
            controls.nominal[i] = o.u_nominal;
        }
        Some(&self.sensed[..count])
    }

    fn collect(&mut self, _: Tick<'_>, _: &mut Ledger, _: &mut Controls) -> Result<Collected, InProcessError> {
        Ok(Collected::Go)
    }

    fn outputs(&self) -> Option<&[ControlOutput]> {
        Some(&self.outputs)
    }
}

/// Why an in-process run could not go on.
#[derive(Debug, thiserror::Error)]
pub enum InProcessError {
    /// The recording cannot be written.
    #[error(transparent)]
    Record(#[from] RecordError),
    /// The worker threads could not be had.
    #[error(transparent)]
    Threads(#[from] ThreadsError),
}

impl HasExitCode for InProcessError {
    fn exit_code(&self) -> u8 {
        match self {
            InProcessError::Threads(ThreadsError::OutOfRange(_)) => exit::USAGE,
            InProcessError::Record(_) | InProcessError::Threads(ThreadsError::Pool { .. }) => exit::RUNTIME,
        }
    }
}

/// What an in-process run gave.
#[derive(Debug, Clone)]
pub struct InProcessRun {
    /// How it ended.
    pub outcome: Outcome,
    /// Its summary.
    pub summary: Summary,
    /// The thread count it ran with.
    pub threads: usize,
    /// Ticks whose sensing and control ran on the worker threads (0 with
    /// one thread or fewer than [`crate::parallel::PARALLEL_MIN_AGENTS`] agents).
    pub parallel_ticks: u64,
}

/// Runs the scenario in one process.
///
/// # Errors
/// The thread count is out of bounds or its threads cannot be started, or
/// the recording cannot be written.
pub fn run_in_process(scenario: &Scenario, options: &RunOptions) -> Result<InProcessRun, InProcessError> {
    let start = Instant::now();
    let parallel = Parallel::new(thread_count(options.threads)?, scenario.system.n_agents())?;
    let mut local = Local {
        scenario,
        safety: options.safety,
        outputs: Vec::with_capacity(scenario.system.n_agents()),
        parallel,
        sensed: Vec::new(),
    };
    let mut judges = Judges::new(scenario);
    if let Some(pool) = local.parallel.pool() {
        judges.verifier.set_pool(pool);
    }
    let drive_options =
        DriveOptions { record: options.record.clone(), progress: options.progress, observe: Observe::InLoop };
    drive(scenario, &mut local, &mut judges, &drive_options)?;
    let summary = judges.ledger.merged(judges.verifier.summary(start.elapsed().as_secs_f64()));
    Ok(InProcessRun {
        outcome: Outcome::of(&summary),
        summary,
        threads: local.parallel.threads(),
        parallel_ticks: local.parallel.ticks(),
    })
}
