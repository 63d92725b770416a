//! `world run`: its flags checked once into a [`Plan`] (the scenario
//! resolved, the output files writable, the options of the way it runs),
//! then the run, in this process or one process per agent.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use safeswarm_scenario::Scenario;
use safeswarm_wire::exit::{self, HasExitCode};
use safeswarm_wire::run_info::Overrides;
use safeswarm_world::inprocess;
use safeswarm_world::runtime::{self, MultiOptions};

use super::args::RunArgs;
use super::choices::{self, Mode};
use super::error::{UsageError, WorldError};
use super::{bounds, failed, hosts, run_meta, run_report};

/// A `world run` whose flags passed every check that needs no run.
struct Plan {
    /// The scenario with the command line's overrides.
    scenario: Scenario,
    /// `--summary`.
    summary: Option<PathBuf>,
    /// In this process, or one process per agent.
    how: How,
}

/// How a checked run runs.
enum How {
    /// `--in-process`.
    InProcess(Box<inprocess::RunOptions>),
    /// One process per agent.
    MultiProcess(Box<MultiOptions>),
}

impl Plan {
    /// Checks `a`, in the order a user reads their mistakes: the flags that
    /// do not apply, the scenario, the output files, then the options of
    /// the way it runs.
    fn check(a: RunArgs) -> Result<Self, WorldError> {
        if a.in_process {
            bounds::refuse_multi_process_flags(&a)?;
        } else {
            bounds::agents_over_the_wire(a.agents)?;
        }
        let mut overrides = choices::overrides(a.duration, a.dt, a.agents, a.safety);
        let scenario = safeswarm_wire::run_info::resolve(&a.scenario, &overrides)?;
        if !a.in_process {
            let remote = match (&a.listen, a.remote.as_deref()) {
                (Some(_), Some(ids)) => hosts::remote_ids(ids, scenario.system.n_agents())?,
                _ => Vec::new(),
            };
            overrides.wake = a.wake.path(&scenario, a.agent_bin.is_some(), &remote);
        }
        bounds::outputs_writable(a.summary.as_deref(), a.record.as_deref(), a.monitor && !a.in_process)?;
        let options = inprocess::RunOptions {
            safety: !a.no_safety,
            record: a.record.clone(),
            progress: std::io::stderr().is_terminal(),
            threads: a.threads.map(usize::from),
            run_meta: run_meta::of_run(&a, &scenario, &overrides)?,
        };
        let summary = a.summary.clone();
        let how = if a.in_process {
            bounds::in_process_programs(&scenario, a.agent_bin.as_deref())?;
            How::InProcess(Box::new(options))
        } else {
            How::MultiProcess(Box::new(multi_options(a, &scenario, overrides, &options)?))
        };
        Ok(Self { scenario, summary, how })
    }
}

/// The options of a multi-process run: those of any run, and the flags of
/// multi-process runs checked.
fn multi_options(
    a: RunArgs,
    sc: &Scenario,
    overrides: Overrides,
    run: &inprocess::RunOptions,
) -> Result<MultiOptions, WorldError> {
    bounds::over_the_wire(sc, a.agents.is_some())?;
    let name = bounds::run_name(a.run_name.as_deref(), &sc.name)?;
    if a.mode == Mode::Lockstep && a.rate_hz.is_some() {
        return Err(UsageError("--rate-hz applies to --mode realtime".into()).into());
    }
    bounds::run(a.rate_hz, a.agent_timeout_ms, a.floor_ticks)?;
    let mut o = MultiOptions::new(name);
    o.mode = a.mode.wire();
    o.rate_hz = a.rate_hz;
    o.safety = run.safety;
    o.record.clone_from(&run.record);
    o.run_meta.clone_from(&run.run_meta);
    o.progress = run.progress;
    o.overrides = overrides;
    o.floor_ticks = a.floor_ticks;
    o.restart_dead = a.restart_dead;
    o.sensing_log_dir = a.sensing_log_dir;
    o.agent_bin = bounds::agent_bin(a.agent_bin.as_deref())?;
    o.agent_faults = bounds::injections(&a.inject, sc.system.n_agents())?;
    if let Some(ms) = a.agent_timeout_ms {
        o.agent_timeout = Duration::from_millis(ms);
    }
    o.remote = hosts::remote_of(a.listen, a.remote.as_deref(), &a.link, &o.exe, sc.system.n_agents())?;
    if a.monitor {
        o.monitor = Some(a.summary.as_ref().map(|p| p.with_extension("monitor.json")));
    }
    Ok(o)
}

/// `world run`: exit 0 clean, 3 violation, 4 degraded (1 a run that
/// failed, 2 one refused).
pub fn run_cmd(args: RunArgs) -> Result<ExitCode, WorldError> {
    let Plan { scenario: sc, summary, how } = Plan::check(args)?;
    let started = Instant::now();
    // A run that started and failed (exit 1) still writes its summary; a
    // refused one (exit 2, bad input) writes nothing.
    let failure = |e: WorldError| {
        if e.exit_code() == exit::RUNTIME {
            failed::write(&sc.name, started, summary.as_deref(), &e);
        }
        e
    };
    let (outcome, summ, bridge) = match how {
        How::InProcess(o) => {
            let run = inprocess::run_in_process(&sc, &o).map_err(|e| failure(e.into()))?;
            run_report::print_parallel(&run);
            (run.outcome, run.summary, None)
        }
        How::MultiProcess(o) => {
            let (outcome, summ, timing) = runtime::run_multi_process(&sc, &o).map_err(|e| failure(e.into()))?;
            run_report::print_timing(&timing, o.overrides.wake, sc.system.n_agents());
            (outcome, summ, runtime::bridge_figures(&timing))
        }
    };
    run_report::report(&summ, bridge, outcome, summary.as_deref())
}
