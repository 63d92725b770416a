//! What `world run` checks on its command line before anything starts:
//! the numeric options within what can run, and the output files writable.

use std::path::{Path, PathBuf};

use safeswarm_scenario::error::short_number;
use safeswarm_world::stress::{MAX_RATE_HZ, MIN_RATE_HZ};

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
