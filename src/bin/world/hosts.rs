//! Agents on other hosts (docs/runtime.md §19): `world run --listen
//! --remote`, `world join`, and the summary's `bridge` object. The world
//! links no Zenoh: both start the `safeswarm-bridge` program beside it.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use safeswarm_interfaces::RunName;
use safeswarm_interfaces::remote::{check_endpoint, parse_ids};
use safeswarm_world::runtime;

use super::{UsageError, WorldError};

/// The arguments of `world join`.
#[derive(clap::Args)]
pub struct JoinArgs {
    /// tcp/HOST:PORT the world's bridge listens on (its --listen).
    #[arg(long)]
    connect: String,
    /// The run's name (as on the world's host).
    #[arg(long)]
    run_name: String,
    /// The agents to run here: some of the world's --remote ids, e.g. 4,5,6,7.
    #[arg(long)]
    ids: String,
    /// How long host A's bridge may be gone before the agents here stop [s].
    #[arg(long, default_value_t = 10.0)]
    link_timeout_s: f64,
    /// This host's name for the run (default: --run-name); monitors here use it.
    #[arg(long)]
    local_name: Option<String>,
    /// Start PATH as every agent here instead of the world's own agent
    /// (same arguments and key; relative to the current folder).
    #[arg(long, value_name = "PATH")]
    agent_bin: Option<PathBuf>,
}

/// `world join` could not become the bridge.
#[derive(Debug, thiserror::Error)]
pub enum JoinError {
    /// This executable's path is unknown.
    #[error("finding this executable: {0}")]
    OwnPath(std::io::Error),
    /// The bridge program did not start.
    #[error("starting {}: {source}", path.display())]
    Exec {
        /// The bridge program.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
}

/// The summary's own fields, in their order, then `bridge` when there is one.
#[derive(serde::Serialize)]
pub struct WithBridge<'a> {
    /// The world's summary.
    #[serde(flatten)]
    pub summary: &'a safeswarm_verify::Summary,
    /// With remote agents: [`runtime::bridge_figures`].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bridge: Option<serde_json::Value>,
}

/// `--listen` and `--remote`: the agents to reach through a bridge.
///
/// # Errors
/// A bad endpoint or id list, or no bridge program beside `exe`.
pub fn remote_of(
    listen: Option<String>,
    remote: Option<&str>,
    exe: &Path,
    n: usize,
) -> Result<Option<runtime::Remote>, UsageError> {
    let (Some(listen), Some(ids)) = (listen, remote) else { return Ok(None) };
    check_endpoint("--listen", &listen).map_err(|e| UsageError(e.0))?;
    let ids = parse_ids("--remote", ids, n).map_err(|e| UsageError(e.0))?;
    let bridge = runtime::bridge_beside(exe).map_err(|e| UsageError(e.to_string()))?;
    Ok(Some(runtime::Remote { ids, listen, bridge }))
}

/// `world join`: becomes the bridge of this host (its exit code is the
/// command's); the agents it starts are this executable, as `agent`.
///
/// # Errors
/// A bad flag (exit 2), or the bridge cannot be started.
pub fn join_cmd(a: &JoinArgs) -> Result<ExitCode, WorldError> {
    RunName::new(&a.run_name).map_err(|e| UsageError(e.to_string()))?;
    let local = a.local_name.as_deref().unwrap_or(&a.run_name);
    RunName::new(local).map_err(|e| UsageError(format!("--local-name: {e}")))?;
    check_endpoint("--connect", &a.connect).map_err(|e| UsageError(e.0))?;
    parse_ids("--ids", &a.ids, safeswarm_interfaces::capacity::MAX_AGENTS).map_err(|e| UsageError(e.0))?;
    let agent_bin = a
        .agent_bin
        .as_ref()
        .map(|b| safeswarm_interfaces::scenario::program::agent_program(Path::new(""), b))
        .transpose()
        .map_err(|rule| UsageError(format!("--agent-bin: {rule}")))?;
    let exe = std::env::current_exe().map_err(JoinError::OwnPath)?;
    let bridge = runtime::bridge_beside(&exe).map_err(|e| UsageError(e.to_string()))?;
    let mut cmd = std::process::Command::new(&bridge);
    cmd.args(["join", "--run-name", &a.run_name, "--connect", &a.connect, "--ids", &a.ids])
        .arg("--link-timeout-s")
        .arg(a.link_timeout_s.to_string())
        .args(["--local-name", local])
        .arg("--agent-exe")
        .arg(&exe);
    if let Some(b) = &agent_bin {
        cmd.arg("--agent-bin").arg(b);
    }
    let source = std::os::unix::process::CommandExt::exec(&mut cmd);
    Err(JoinError::Exec { path: bridge, source }.into())
}

/// `world stress --listen tcp/HOST:PORT --remote IDS`: some agents on
/// other hosts (`world join` there), as `world run`'s flags.
#[derive(clap::Args)]
pub struct StressRemoteArgs {
    /// Reach the --remote agents through a bridge listening on tcp/HOST:PORT.
    #[arg(long, requires = "remote")]
    pub listen: Option<String>,
    /// Agents that run on other hosts (`world join` there), e.g. 4,5,6,7; one setting only.
    #[arg(long, requires = "listen")]
    pub remote: Option<String>,
}

/// The bridge's stage of a stress row, for people: this host's agents'
/// round trip beside all agents', what the bridge adds per remote
/// agent-tick, the Zenoh round trip alone and the raw Zenoh floor [µs].
#[must_use]
pub fn bridge_lines(bridge: &serde_json::Value) -> Vec<String> {
    let f = |v: &serde_json::Value| {
        let q = |k: &str| v[k].as_f64().map_or_else(|| "-".to_owned(), |x| format!("{x:.1}"));
        format!("p50 {} p99 {} max {} µs", q("p50"), q("p99"), q("max"))
    };
    let stage = &bridge["stage"];
    let mut v = vec![
        format!("  {:>20}: {}", "host A's agents", f(&bridge["local_round_trip"])),
        format!("  {:>20}: {} ({} commands)", "bridge stage", f(&stage["added_round_trip"]), stage["commands"]),
        format!("  {:>20}: {}", "Zenoh link alone", f(&stage["link_round_trip"])),
    ];
    if stage["floor"].is_object() {
        v.push(format!(
            "  {:>20}: {} ({} pings)",
            "raw Zenoh floor",
            f(&stage["floor"]["round_trip"]),
            stage["floor"]["pings"]
        ));
    }
    v
}
