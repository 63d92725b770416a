//! `agent --run-name NAME --id I`: one agent of a running world (SPEC §6);
//! normally spawned by `world run`. Exit 0 when the world stops it or on
//! Ctrl-C, 1 when the world died or a runtime failure, 2 on a bad command line.
//! The world runs it as itself named `agent` (this file is also its module).

use std::process::ExitCode;

use clap::Parser;
use safeswarm_agent::fault::Fault;
use safeswarm_agent::{Exit, run};
use safeswarm_interfaces::RunName;

#[derive(Parser)]
#[command(name = "agent", version, about = "One safeswarm agent: sense, control, command")]
struct Cli {
    /// The run to join.
    #[arg(long)]
    run_name: String,
    /// The agent's id, 0-based in scenario order.
    #[arg(long)]
    id: usize,
    /// Commit a fault (tests): nan@TICK, hang@TICK or exit@TICK.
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
    let name = match RunName::new(&cli.run_name) {
        Ok(n) => n,
        Err(e) => {
            eprintln!("agent: error: {e}");
            return ExitCode::from(2);
        }
    };
    if cli.rt {
        let g = safeswarm_interfaces::rt::request(safeswarm_interfaces::rt::AGENT_PRIORITY, &cli.rt_cpus);
        for r in &g.refused {
            eprintln!("agent {}: warning: real time: {r}", cli.id);
        }
    }
    match run(&name, cli.id, cli.inject, cli.sensing_log.as_deref()) {
        Ok(Exit::Stopped | Exit::Interrupted) => ExitCode::SUCCESS,
        Ok(Exit::WorldGone) => {
            eprintln!("agent {}: the world of run {name} is gone; exiting", cli.id);
            ExitCode::from(1)
        }
        Err(e) => {
            eprintln!("agent: error: {e}");
            ExitCode::from(1)
        }
    }
}
