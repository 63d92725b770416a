//! The command line the world starts every agent program with:
//! `--run-name=NAME --id=I --key-from-stdin` (each value joined to its
//! flag, so that a run name beginning with `-` is not read as one), plus
//! `--rt [--rt-cpus LIST]` under `world stress --rt` and the hidden test flags `--inject` and
//! `--sensing-log`. A user's program built on this library parses it with
//! [`AgentArgs`] (or [`crate::main_with`] does).

use crate::fault::Fault;

/// The agents' command line.
#[derive(Debug, Clone, clap::Parser)]
#[command(name = "agent", version, about = "One safeswarm agent: sense, control, command")]
pub struct AgentArgs {
    /// The run to join.
    #[arg(long)]
    pub run_name: String,
    /// The agent's id, 0-based in scenario order.
    #[arg(long)]
    pub id: usize,
    /// Read this process's key from stdin (how `world run` hands it over);
    /// without it the agent has no credentials and exits 2.
    #[arg(long, hide = true)]
    pub key_from_stdin: bool,
    /// Commit a fault (tests): nan@TICK, hang@TICK, exit@TICK, hash@TICK,
    /// future@TICK, past@TICK, tamper@TICK or hijack@TICK.
    #[arg(long, hide = true)]
    pub inject: Option<Fault>,
    /// Log every received entity and its distance (tests): FILE.csv.
    #[arg(long, hide = true)]
    pub sensing_log: Option<std::path::PathBuf>,
    /// Ask for SCHED_FIFO and locked memory (`world stress --rt`).
    #[arg(long, hide = true)]
    pub rt: bool,
    /// With --rt: the CPUs to run on, e.g. 1,3.
    #[arg(long, hide = true, value_delimiter = ',')]
    pub rt_cpus: Vec<usize>,
}
