//! `safeswarm-bridge`: mirrors a run's services between hosts over Zenoh
//! (docs/runtime.md §19). `world run --listen
//! --remote` starts `serve`; `world join` starts `join`; `monitor --connect`
//! starts `watch` (docs/runtime.md §21). Exit codes: 0 done,
//! 1 runtime failure (link lost, the world gone), 2 bad command line or an
//! id host A does not run remotely, 4 (join) an agent ended with a failure.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use clap::{Parser, Subcommand};
use safeswarm_bridge::{BridgeError, EXIT_DEGRADED, EXIT_RUNTIME, EXIT_USAGE, join, serve, watch};
use safeswarm_interfaces::RunName;
use safeswarm_interfaces::capacity::MAX_AGENTS;
use safeswarm_interfaces::remote::parse_ids;

#[derive(Parser)]
#[command(name = "safeswarm-bridge", version, about = "Mirrors a safeswarm run's services between hosts over Zenoh")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Host A: stand in for the remote agents on the world's services
    /// (started by `world run --listen --remote`; keys on stdin).
    Serve {
        /// The run.
        #[arg(long)]
        run_name: String,
        /// tcp/HOST:PORT to listen on.
        #[arg(long)]
        listen: String,
        /// The agents that run on other hosts, e.g. 4,5,6,7.
        #[arg(long)]
        ids: String,
        /// Write the link's figures here (JSON) at the end.
        #[arg(long)]
        stats: Option<PathBuf>,
    },
    /// Host B: join a run and start its agents here (started by `world join`).
    Join {
        /// The run.
        #[arg(long)]
        run_name: String,
        /// tcp/HOST:PORT of host A's bridge.
        #[arg(long)]
        connect: String,
        /// The agents to run here, e.g. 4,5,6,7.
        #[arg(long)]
        ids: String,
        /// The agent program (started under the name `agent`).
        #[arg(long)]
        agent_exe: PathBuf,
        /// Start PATH as every agent here instead (same arguments and key).
        #[arg(long, value_name = "PATH")]
        agent_bin: Option<PathBuf>,
        /// This host's namespace for the run (default: the run's name).
        #[arg(long)]
        local_name: Option<String>,
        /// Waiting for host A's bridge [s].
        #[arg(long, default_value_t = 20.0)]
        connect_timeout_s: f64,
        /// How long host A's bridge may be gone before the agents here stop [s].
        #[arg(long, default_value_t = 10.0)]
        link_timeout_s: f64,
        /// Round trips of the raw link floor measured first.
        #[arg(long, default_value_t = 500)]
        floor_pings: u64,
    },
    /// Any host: mirror a run's truth for a monitor here (started by
    /// `monitor --connect`; prints one line once the run's data is there).
    Watch {
        /// The run, as host A names it.
        #[arg(long)]
        run_name: String,
        /// tcp/HOST:PORT of host A's bridge.
        #[arg(long)]
        connect: String,
        /// This host's namespace for the mirrored run.
        #[arg(long)]
        local_name: String,
        /// Waiting for host A's bridge [s].
        #[arg(long, default_value_t = 20.0)]
        connect_timeout_s: f64,
        /// How long host A's bridge may be gone before this bridge stops [s].
        #[arg(long, default_value_t = 10.0)]
        link_timeout_s: f64,
    },
}

fn seconds(flag: &str, s: f64) -> Result<Duration, String> {
    if !(s > 0.0 && s <= 86_400.0) {
        return Err(format!("{flag} {s}: must be in (0, 86400] s"));
    }
    Ok(Duration::from_secs_f64(s))
}

fn run(cli: Cli) -> Result<ExitCode, Failure> {
    match cli.command {
        Command::Serve { run_name, listen, ids, stats } => {
            let o = serve::Serve {
                run: RunName::new(&run_name).map_err(|e| Failure::Usage(e.to_string()))?,
                listen,
                ids: parse_ids("--ids", &ids, MAX_AGENTS).map_err(|e| Failure::Usage(e.0))?,
                stats,
            };
            serve::serve(&o)?;
            Ok(ExitCode::SUCCESS)
        }
        Command::Join {
            run_name,
            connect,
            ids,
            agent_exe,
            agent_bin,
            local_name,
            connect_timeout_s,
            link_timeout_s,
            floor_pings,
        } => {
            let name = |n: &str| RunName::new(n).map_err(|e| Failure::Usage(e.to_string()));
            let o = join::Join {
                run: name(&run_name)?,
                local: name(local_name.as_deref().unwrap_or(&run_name))?,
                connect,
                ids: parse_ids("--ids", &ids, MAX_AGENTS).map_err(|e| Failure::Usage(e.0))?,
                agent_exe,
                agent_bin: agent_bin
                    .map(|b| safeswarm_interfaces::scenario::program::agent_program(std::path::Path::new(""), &b))
                    .transpose()
                    .map_err(|rule| Failure::Usage(format!("--agent-bin: {rule}")))?,
                connect_timeout: seconds("--connect-timeout-s", connect_timeout_s).map_err(Failure::Usage)?,
                link_timeout: seconds("--link-timeout-s", link_timeout_s).map_err(Failure::Usage)?,
                floor_pings: floor_pings.min(100_000),
            };
            let clean = join::join(&o)?;
            Ok(if clean { ExitCode::SUCCESS } else { ExitCode::from(EXIT_DEGRADED) })
        }
        Command::Watch { run_name, connect, local_name, connect_timeout_s, link_timeout_s } => {
            let name = |n: &str| RunName::new(n).map_err(|e| Failure::Usage(e.to_string()));
            let o = watch::Watch {
                run: name(&run_name)?,
                local: name(&local_name)?,
                connect,
                connect_timeout: seconds("--connect-timeout-s", connect_timeout_s).map_err(Failure::Usage)?,
                link_timeout: seconds("--link-timeout-s", link_timeout_s).map_err(Failure::Usage)?,
            };
            watch::watch(&o)?;
            Ok(ExitCode::SUCCESS)
        }
    }
}

enum Failure {
    Usage(String),
    Bridge(BridgeError),
}

impl From<BridgeError> for Failure {
    fn from(e: BridgeError) -> Self {
        Self::Bridge(e)
    }
}

fn main() -> ExitCode {
    if let Err(e) = safeswarm_interfaces::signals::install() {
        eprintln!("safeswarm-bridge: error: installing the signal handlers: {e}");
        return ExitCode::from(EXIT_RUNTIME);
    }
    match run(Cli::parse()) {
        Ok(code) => code,
        Err(Failure::Usage(m)) => {
            eprintln!("safeswarm-bridge: error: {m}");
            ExitCode::from(EXIT_USAGE)
        }
        Err(Failure::Bridge(e)) => {
            eprintln!("safeswarm-bridge: error: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}
