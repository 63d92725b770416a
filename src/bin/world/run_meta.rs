//! What a `world run` embeds in its MCAP recording (docs/runtime.md §23):
//! the scenario file's text, the flags that change the run and the
//! versions, so that `world replay` can run it again.

use safeswarm_scenario::{LoadError, Scenario};
use safeswarm_verify::record::is_mcap;
use safeswarm_verify::record_run::{RunFlags, RunMeta};
use safeswarm_wire::run_info::Overrides;

use super::args::RunArgs;
use super::choices::Mode;

/// The run's metadata when it records an MCAP file (`None` otherwise: a
/// CSV recording carries none).
///
/// # Errors
/// The scenario file cannot be read again (it was read a moment ago).
pub fn of_run(a: &RunArgs, scenario: &Scenario, overrides: &Overrides) -> Result<Option<RunMeta>, LoadError> {
    if !a.record.as_deref().is_some_and(is_mcap) {
        return Ok(None);
    }
    let text = safeswarm_scenario::input_file::read_text(&a.scenario)
        .map_err(|error| LoadError::Read { file: a.scenario.clone(), error })?;
    let flags = RunFlags {
        mode: if a.mode == Mode::Realtime { "realtime" } else { "lockstep" }.into(),
        in_process: a.in_process,
        safety: !a.no_safety,
        rate_hz: a.rate_hz,
        threads: a.threads.map(usize::from),
        injected_faults: a.inject.len(),
        remote_agents: a.remote.is_some(),
        agent_bin: a.agent_bin.as_ref().map(|p| p.display().to_string()),
        ..RunFlags::lockstep()
    }
    .with_overrides(overrides);
    let path = a.scenario.display().to_string();
    Ok(Some(RunMeta::new("world run", &path, text, scenario.hash(), flags)))
}
