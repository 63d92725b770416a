//! The summary of a run that failed before it could report (agents that
//! never connected, a recording that could not be written, …): the summary
//! of nothing observed, `verdict` "failed" and the reason under `error`,
//! written to `--summary FILE` like a finished run's (docs/runtime.md §12).
//! Only for failures of exit code 1 (a run refused for bad input, exit 2,
//! writes nothing); the exit code stays the failure's own.

use std::path::Path;
use std::time::Instant;

use safeswarm_verify::Summary;
use serde::Serialize;

/// The `verdict` of a run that failed before its summary.
pub const FAILED: &str = "failed";

/// A failure summary: every field of [`Summary`] plus the reason.
#[derive(Serialize)]
struct Failed<'a> {
    #[serde(flatten)]
    summary: Summary,
    /// Why the run failed (the message the world prints on stderr).
    error: &'a str,
}

/// Writes the failure summary of `scenario` for `error` to `path` (when
/// `--summary` names one); a summary that cannot be written is reported on
/// stderr, the run's own error stays the one returned.
pub fn write<E: std::fmt::Display>(scenario: &str, started: Instant, path: Option<&Path>, error: &E) {
    let Some(path) = path else { return };
    let mut summary = Summary::empty(scenario);
    summary.verdict = FAILED.into();
    summary.wall_time = started.elapsed().as_secs_f64();
    let reason = error.to_string();
    let written = serde_json::to_string_pretty(&Failed { summary, error: &reason })
        .map_err(std::io::Error::other)
        .and_then(|text| std::fs::write(path, text));
    if let Err(e) = written {
        eprintln!("world: writing the failure summary {}: {e}", path.display());
    }
}
