//! `agent --run-name NAME --id I`: one agent of a running world (docs/runtime.md §1);
//! spawned by `world run`, which hands it its key on stdin
//! (`--key-from-stdin`). Exit 0 when the world stops it or on SIGINT,
//! SIGTERM or SIGHUP, 1 when the world died, no world runs the run, or a
//! runtime failure, 2 on a bad command line, when not started by a world
//! (no credentials), or on an unusable run directory.
//! The world runs it as itself named `agent` (this file is also its module).

/// `eprintln!` that never panics on a closed or full stderr (see
/// `safeswarm_interfaces::stderr`); it shadows std's in this whole crate.
macro_rules! eprintln {
    ($($arg:tt)*) => {
        safeswarm_interfaces::quiet_eprintln!($($arg)*)
    };
}

use std::process::ExitCode;

use clap::Parser;
use safeswarm_agent::fault::Fault;
use safeswarm_agent::{Exit, run};
use safeswarm_interfaces::RunName;
use safeswarm_interfaces::auth::{KEY_TIMEOUT, Key, KeyError};

#[derive(Parser)]
#[command(name = "agent", version, about = "One safeswarm agent: sense, control, command")]
struct Cli {
    /// The run to join.
    #[arg(long)]
    run_name: String,
    /// The agent's id, 0-based in scenario order.
    #[arg(long)]
    id: usize,
    /// Read this process's key from stdin (how `world run` hands it over);
    /// without it the agent has no credentials and exits 2.
    #[arg(long, hide = true)]
    key_from_stdin: bool,
    /// Commit a fault (tests): nan@TICK, hang@TICK, exit@TICK, hash@TICK,
    /// future@TICK, past@TICK, tamper@TICK or hijack@TICK.
    #[arg(long, hide = true)]
    inject: Option<Fault>,
    /// Log every received entity and its distance (tests): FILE.csv.
    #[arg(long, hide = true)]
    sensing_log: Option<std::path::PathBuf>,
    /// Ask for SCHED_FIFO and locked memory (`world stress --rt`).
    #[arg(long, hide = true)]
    rt: bool,
    /// With --rt: the CPUs to run on, e.g. 1,3.
    #[arg(long, hide = true, value_delimiter = ',')]
    rt_cpus: Vec<usize>,
}

/// The agent's entry point (also the world's, when it runs as `agent`).
#[must_use]
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    if let Err(e) = safeswarm_interfaces::signals::install() {
        eprintln!("agent: error: installing the signal handlers: {e}");
        return ExitCode::from(1);
    }
    let name = match RunName::new(&cli.run_name) {
        Ok(n) => n,
        Err(e) => {
            eprintln!("agent: error: {e}");
            return ExitCode::from(2);
        }
    };
    let key = if cli.key_from_stdin { Key::from_stdin(KEY_TIMEOUT) } else { Err(KeyError::Missing) };
    let key = match key {
        Ok(k) => k,
        Err(e) => {
            eprintln!("agent {}: error: {e}", cli.id);
            return ExitCode::from(2);
        }
    };
    if cli.rt {
        let g = safeswarm_interfaces::rt::request(safeswarm_interfaces::rt::AGENT_PRIORITY, &cli.rt_cpus);
        for r in &g.refused {
            eprintln!("agent {}: warning: real time: {r}", cli.id);
        }
    }
    let result = run(&name, cli.id, &key, cli.inject, cli.sensing_log.as_deref());
    // Whatever happened: a world that is gone left its files to the last one out.
    let _ = safeswarm_interfaces::naming::leave(&name);
    match result {
        Ok(Exit::Stopped | Exit::Interrupted) => ExitCode::SUCCESS,
        Ok(Exit::WorldGone) => {
            eprintln!("agent {}: the world of run {name} is gone; exiting", cli.id);
            ExitCode::from(1)
        }
        Err(e) => {
            eprintln!("agent: error: {e}");
            ExitCode::from(if bad_environment(&e) { 2 } else { 1 })
        }
    }
}

/// An unusable run directory or another user's files: exit 2.
fn bad_environment(e: &safeswarm_agent::AgentError) -> bool {
    use safeswarm_agent::AgentError;
    use safeswarm_interfaces::naming::NodeError;
    matches!(e, AgentError::Root(_) | AgentError::Node(NodeError::Root(_) | NodeError::Foreign { .. }))
}
