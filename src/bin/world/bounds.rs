//! What `world run` checks on its command line before anything starts:
//! the flags that apply to the way it runs, the numeric options within what
//! can run, the faults to inject, the agents' program, and the output files
//! writable.

use std::path::{Path, PathBuf};

use safeswarm_scenario::Scenario;
use safeswarm_scenario::error::short_number;
use safeswarm_wire::RunName;
use safeswarm_world::stress::{MAX_RATE_HZ, MIN_RATE_HZ};

use super::args::RunArgs;
use super::choices::{Mode, Wake};
use super::error::UsageError;

/// Shortest lockstep wait for one agent's command [ms]: below it every
/// agent is declared hung every tick.
pub const MIN_AGENT_TIMEOUT_MS: u64 = 10;
/// Longest lockstep wait for one agent's command [ms] (10 minutes).
pub const MAX_AGENT_TIMEOUT_MS: u64 = 600_000;
/// Most ticks of the raw floor measurement (about 3 hours at 1 kHz).
pub const MAX_FLOOR_TICKS: u64 = 10_000_000;

/// A command-line value out of its bounds, or an output path that cannot
/// be written (exit 2).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct BoundError(String);

/// `--rate-hz`, `--agent-timeout-ms` and `--floor-ticks` within their bounds.
///
/// # Errors
/// One is out of bounds; the message gives the bounds.
pub fn run(rate_hz: Option<f64>, agent_timeout_ms: Option<u64>, floor_ticks: u64) -> Result<(), BoundError> {
    if let Some(r) = rate_hz
        && !(MIN_RATE_HZ..=MAX_RATE_HZ).contains(&r)
    {
        let got = short_number(r);
        return Err(BoundError(format!("--rate-hz must be in [{MIN_RATE_HZ}, {MAX_RATE_HZ}] Hz (got {got})")));
    }
    if let Some(ms) = agent_timeout_ms
        && !(MIN_AGENT_TIMEOUT_MS..=MAX_AGENT_TIMEOUT_MS).contains(&ms)
    {
        return Err(BoundError(format!(
            "--agent-timeout-ms must be in [{MIN_AGENT_TIMEOUT_MS}, {MAX_AGENT_TIMEOUT_MS}] ms (got {ms})"
        )));
    }
    if floor_ticks > MAX_FLOOR_TICKS {
        return Err(BoundError(format!("--floor-ticks must be at most {MAX_FLOOR_TICKS} (got {floor_ticks})")));
    }
    Ok(())
}

/// The recording's sidecar, `FILE.meta.json`.
#[must_use]
pub fn meta_path(record: &Path) -> PathBuf {
    PathBuf::from(format!("{}.meta.json", record.display()))
}

/// Checks that `path` (given with `flag`) can be written, before the run.
///
/// # Errors
/// It cannot; the message names the flag, the path and the reason.
pub fn writable(flag: &str, path: Option<&Path>) -> Result<(), BoundError> {
    path.map_or(Ok(()), |p| safeswarm_os::output_file::check_writable(flag, p).map_err(BoundError))
}

/// Every file `world run` will write can be written: the summary, the
/// recording and its sidecar, and an attached monitor's summary.
///
/// # Errors
/// One cannot; the message names the flag, the path and the reason.
pub fn outputs_writable(summary: Option<&Path>, record: Option<&Path>, monitor: bool) -> Result<(), BoundError> {
    writable("--summary", summary)?;
    writable("--record", record)?;
    writable("--record", record.map(meta_path).as_deref())?;
    if monitor {
        writable("--summary", summary.map(|p| p.with_extension("monitor.json")).as_deref())?;
    }
    Ok(())
}

/// `--in-process` with a flag of multi-process runs is a bad command line.
///
/// # Errors
/// Such a flag is given; the message lists them all.
pub fn refuse_multi_process_flags(a: &RunArgs) -> Result<(), UsageError> {
    if a.mode == Mode::Realtime
        || a.rate_hz.is_some()
        || a.monitor
        || a.run_name.is_some()
        || a.restart_dead
        || a.agent_timeout_ms.is_some()
        || !a.inject.is_empty()
        || a.sensing_log_dir.is_some()
        || a.floor_ticks > 0
        || a.wake != Wake::Auto
        || a.listen.is_some()
    {
        return Err(UsageError(
            "--mode, --rate-hz, --monitor, --run-name, --restart-dead, --agent-timeout-ms, \
             --floor-ticks, --wake, --listen and --remote apply to multi-process runs, not --in-process"
                .into(),
        ));
    }
    Ok(())
}

/// A run over the wire carries at most the wire's agent capacity; the
/// message names where the count came from (`--agents` when `scaled`, else
/// the scenario's field) and that `--in-process` has no such limit.
///
/// # Errors
/// The scenario has more agents than the wire carries.
pub fn over_the_wire(sc: &Scenario, scaled: bool) -> Result<(), UsageError> {
    let field = if scaled { "--agents" } else { safeswarm_scenario::agents_field(&sc.source) };
    safeswarm_scenario::capacity::over_the_wire(field, sc.system.n_agents())
        .map_err(|e| UsageError(format!("{}: {e}", sc.source.display())))
}

/// `--agents N` of a run over the wire, checked before the scenario is
/// scaled (a scaled scenario's own problems would hide the limit).
///
/// # Errors
/// N is above the wire's capacity.
pub fn agents_over_the_wire(agents: Option<usize>) -> Result<(), UsageError> {
    match agents {
        Some(n) => safeswarm_scenario::capacity::over_the_wire("--agents", n).map_err(|e| UsageError(e.to_string())),
        None => Ok(()),
    }
}

/// An in-process run computes every control itself: a program of the
/// agents' own (`--agent-bin`, `agent_bin`) needs its own processes.
///
/// # Errors
/// `--agent-bin` is given, or an agent of the scenario names its program.
pub fn in_process_programs(sc: &Scenario, agent_bin: Option<&Path>) -> Result<(), UsageError> {
    let own = sc.agent_bins.iter().position(Option::is_some);
    match (agent_bin, own) {
        (Some(_), _) => Err(UsageError("--agent-bin runs agents as their own processes, not --in-process".into())),
        (None, Some(i)) => Err(UsageError(format!(
            "{}: agents[{i}].agent_bin runs the agent as its own process, not --in-process",
            sc.source.display()
        ))),
        (None, None) => Ok(()),
    }
}

/// `--agent-bin PATH` as the program every agent runs (relative to the
/// current folder), when given.
///
/// # Errors
/// The path names no program that can run.
pub fn agent_bin(given: Option<&Path>) -> Result<Option<PathBuf>, UsageError> {
    given
        .map(|b| safeswarm_scenario::program::agent_program(Path::new(""), b))
        .transpose()
        .map_err(|rule| UsageError(format!("--agent-bin: {rule}")))
}

/// `--run-name`, else the scenario's name made a run name.
///
/// # Errors
/// The given name is not a valid run name.
pub fn run_name(given: Option<&str>, scenario: &str) -> Result<RunName, UsageError> {
    match given {
        Some(n) => RunName::new(n).map_err(|e| UsageError(e.to_string())),
        None => Ok(RunName::from_scenario(scenario)),
    }
}

/// `--inject I:FAULT` per agent.
///
/// # Errors
/// A spec that is not `AGENT:FAULT@TICK`, an agent the scenario does not
/// have, or a fault that does not parse.
pub fn injections(inject: &[String], n: usize) -> Result<Vec<Option<String>>, UsageError> {
    let mut v = vec![None; n];
    for s in inject {
        let bad = || {
            UsageError(format!(
                "--inject {s:?}: expected AGENT:FAULT@TICK (FAULT: nan, hang, exit, hash, future, past, tamper, hijack) or AGENT:mute@TICK+TICKS"
            ))
        };
        let (i, f) = s.split_once(':').ok_or_else(bad)?;
        let i: usize = i.parse().map_err(|_| bad())?;
        if i >= n {
            return Err(UsageError(format!("--inject {s:?}: the scenario has agents 0..{n}")));
        }
        f.parse::<safeswarm_agent::fault::Fault>().map_err(|e| UsageError(e.to_string()))?;
        v[i] = Some(f.to_owned());
    }
    Ok(v)
}
