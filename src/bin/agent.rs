//! `agent --run-name NAME --id I`: one agent of a running world (docs/runtime.md §1);
//! spawned by `world run`, which hands it its key on stdin
//! (`--key-from-stdin`). Exit 0 when the world stops it or on SIGINT,
//! SIGTERM or SIGHUP, 1 when the world died, no world runs the run, or a
//! runtime failure, 2 on a bad command line, when not started by a world
//! (no credentials), or on an unusable run directory.
//! The world runs it as itself named `agent` (this file is also its module).
#![forbid(unsafe_code)]

use std::process::ExitCode;

/// The agent's entry point (also the world's, when it runs as `agent`):
/// the scenario's own nominal controller under the paper's δ.
#[must_use]
pub fn main() -> ExitCode {
    safeswarm_agent::main_with(|system, id| system.agents[id].nominal)
}
