//! `world run SCENARIO --in-process`: the whole closed loop in one process
//! (docs/runtime.md §1), with the same sensing, control, integration and verification
//! code as the multi-process run.

use std::path::PathBuf;
use std::time::Instant;

use safeswarm_control::Perception;
use safeswarm_control::system::ControlOutput;
use safeswarm_scenario::Scenario;
use safeswarm_verify::record::RecordError;
use safeswarm_verify::record_run::RunMeta;
use safeswarm_verify::{Ledger, Summary};

use safeswarm_wire::exit::{self, HasExitCode};

use crate::drive::{
    AgentControl as _, Collected, Controls, DriveOptions, Judges, Observe, Source, Tick, Workers, drive,
};
use crate::outcome::Outcome;
use crate::parallel::{Controllers, Parallel, ThreadsError, thread_count};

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
    /// What made the run, carried by an MCAP recording (`world replay`).
    pub run_meta: Option<RunMeta>,
}

/// The controllers in this process: agent i's control is computed from
/// its view as soon as it is sensed, or every agent's on the pool
/// ([`Parallel`]) when the run has one and enough agents.
struct Local<'a> {
    controllers: Controllers<'a>,
    outputs: Vec<ControlOutput>,
    parallel: Parallel,
}

impl Local<'_> {
    /// Takes agent i's control (agents come in index order each tick).
    fn take(&mut self, i: usize, o: ControlOutput, controls: &mut Controls) {
        controls.u[i] = o.u;
        controls.nominal[i] = o.u_nominal;
        self.outputs.push(o);
    }
}

impl Source for Local<'_> {
    type Error = InProcessError;

    /// Every command was computed by the agents' own rule from this tick's
    /// truth (or is the nominal alone, `--no-safety`): the stage would
    /// repeat it, unless a sensing sample may have been capped (more than
    /// MAX_NEIGHBORS + 1 bodies), when the stage sees what the sample left out.
    fn actuator_guard(&self) -> bool {
        let scenario = self.controllers.scenario;
        let bodies = scenario.system.n_agents() + scenario.obstacles.len();
        self.controllers.safety && bodies > safeswarm_scenario::capacity::MAX_NEIGHBORS + 1
    }

    fn begin(&mut self, _k: u64) -> Result<(), InProcessError> {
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
        let o = self.controllers.control(i, view)?;
        self.take(i, o, controls);
        Ok(())
    }

    fn workers(&self) -> Option<Workers<'_>> {
        self.parallel.workers(&self.controllers)
    }

    fn controlled(&mut self, i: usize, output: &ControlOutput, controls: &mut Controls) {
        self.take(i, *output, controls);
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
        controllers: Controllers { scenario, safety: options.safety },
        outputs: Vec::with_capacity(scenario.system.n_agents()),
        parallel,
    };
    let mut judges = Judges::new(scenario);
    if let Some(pool) = local.parallel.pool() {
        judges.verifier.set_pool(pool);
    }
    let drive_options = DriveOptions {
        record: options.record.clone(),
        progress: options.progress,
        observe: Observe::InLoop,
        run_meta: options.run_meta.clone(),
    };
    let ended = drive(scenario, &mut local, &mut judges, &drive_options)?;
    let summary = judges.ledger.merged(judges.verifier.summary(start.elapsed().as_secs_f64()));
    Ok(InProcessRun {
        outcome: Outcome::of(&summary),
        summary,
        threads: local.parallel.threads(),
        parallel_ticks: ended.parallel_ticks,
    })
}
