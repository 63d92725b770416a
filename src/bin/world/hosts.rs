//! Agents on other hosts (docs/runtime.md §19): `world run --listen
//! --remote`, `world join`, and the summary's `bridge` object. The world
//! links no Zenoh: both start the `safeswarm-bridge` program beside it.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use safeswarm_host::flag;
use safeswarm_wire::RunName;
use safeswarm_wire::remote::{LinkSecurity, parse_ids};
use safeswarm_world::runtime;

use super::{UsageError, WorldError};

/// How a link between hosts is secured (docs/runtime.md §19).
#[derive(clap::Args, Debug, Clone)]
pub struct LinkArgs {
    /// This side's TLS folder from `world certs DIR --host HOST` (DIR/world
    /// for `world run`, DIR/join for `world join`): ca.pem, cert.pem, key.pem.
    #[arg(long, value_name = "DIR")]
    pub tls: Option<PathBuf>,
    /// Accept a tcp/ link in the clear: anyone who reaches the port reads
    /// the run and, for a join, the agents' keys.
    #[arg(long)]
    pub insecure_plaintext_link: bool,
}

impl LinkArgs {
    fn security(&self, flag: &str, endpoint: &str) -> Result<LinkSecurity, UsageError> {
        let s = LinkSecurity::of(flag, endpoint, self.tls.as_deref(), self.insecure_plaintext_link);
        s.map_err(|e| UsageError(e.0))
    }
}

/// The arguments of `world certs`.
#[derive(clap::Args)]
pub struct CertsArgs {
    /// A new (or empty) folder for the authority and the sides' folders.
    dir: PathBuf,
    /// Host A's address or name as the joining sides dial it (repeat for several).
    #[arg(long = "host", required = true)]
    hosts: Vec<String>,
    /// Validity [days].
    #[arg(long, default_value_t = 365)]
    days: u32,
}

/// The arguments of `world join`.
#[derive(clap::Args)]
pub struct JoinArgs {
    /// tls/HOST:PORT the world's bridge listens on (its --listen).
    #[arg(long)]
    connect: String,
    #[command(flatten)]
    link: LinkArgs,
    /// The run's name (as on the world's host).
    #[arg(long, allow_hyphen_values = true)]
    run_name: String,
    /// The agents to run here: some of the world's --remote ids, e.g. 4,5,6,7.
    #[arg(long)]
    ids: String,
    /// How long host A's bridge may be gone before the agents here stop [s].
    #[arg(long, default_value_t = 10.0)]
    link_timeout_s: f64,
    /// This host's name for the run (default: --run-name); monitors here use it.
    #[arg(long, allow_hyphen_values = true)]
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
    link: &LinkArgs,
    exe: &Path,
    n: usize,
) -> Result<Option<runtime::Remote>, UsageError> {
    let (Some(listen), Some(ids)) = (listen, remote) else {
        if link.tls.is_some() || link.insecure_plaintext_link {
            return Err(UsageError("--tls and --insecure-plaintext-link apply to --listen with --remote".into()));
        }
        return Ok(None);
    };
    let security = link.security("--listen", &listen)?;
    let ids = parse_ids("--remote", ids, n).map_err(|e| UsageError(e.0))?;
    let bridge = runtime::bridge_beside(exe).map_err(|e| UsageError(e.to_string()))?;
    Ok(Some(runtime::Remote { ids, listen, bridge, security }))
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
    let security = a.link.security("--connect", &a.connect)?;
    parse_ids("--ids", &a.ids, safeswarm_scenario::capacity::MAX_AGENTS).map_err(|e| UsageError(e.0))?;
    let agent_bin = a
        .agent_bin
        .as_ref()
        .map(|b| safeswarm_scenario::program::agent_program(Path::new(""), b))
        .transpose()
        .map_err(|rule| UsageError(format!("--agent-bin: {rule}")))?;
    let exe = std::env::current_exe().map_err(JoinError::OwnPath)?;
    let bridge = runtime::bridge_beside(&exe).map_err(|e| UsageError(e.to_string()))?;
    let mut cmd = std::process::Command::new(&bridge);
    cmd.arg("join")
        .args([flag("run-name", &a.run_name), flag("connect", &a.connect), flag("ids", &a.ids)])
        .arg(flag("link-timeout-s", a.link_timeout_s.to_string()))
        .arg(flag("local-name", local))
        .arg(flag("agent-exe", &exe))
        .args(security.bridge_args());
    if let Some(b) = &agent_bin {
        cmd.arg(flag("agent-bin", b));
    }
    let source = std::os::unix::process::CommandExt::exec(&mut cmd);
    Err(JoinError::Exec { path: bridge, source }.into())
}

/// `world certs`: becomes `safeswarm-bridge certs` (its exit code is the
/// command's: 0 made, 2 a bad flag or a folder that is not empty, 1 a file
/// that could not be written).
///
/// # Errors
/// No bridge program beside this one, or it cannot be started.
pub fn certs_cmd(a: &CertsArgs) -> Result<ExitCode, WorldError> {
    let exe = std::env::current_exe().map_err(JoinError::OwnPath)?;
    let bridge = runtime::bridge_beside(&exe).map_err(|e| UsageError(e.to_string()))?;
    let mut cmd = std::process::Command::new(&bridge);
    cmd.arg("certs").arg(flag("days", a.days.to_string()));
    for h in &a.hosts {
        cmd.arg(flag("host", h));
    }
    // After `--` the folder is the positional argument whatever it begins with.
    cmd.arg("--").arg(&a.dir);
    let source = std::os::unix::process::CommandExt::exec(&mut cmd);
    Err(JoinError::Exec { path: bridge, source }.into())
}

/// `world stress --listen tcp/HOST:PORT --remote IDS`: some agents on
/// other hosts (`world join` there), as `world run`'s flags.
#[derive(clap::Args)]
pub struct StressRemoteArgs {
    /// Reach the --remote agents through a bridge listening on tls/HOST:PORT
    /// (or tcp/ with --insecure-plaintext-link).
    #[arg(long, requires = "remote")]
    pub listen: Option<String>,
    /// Agents that run on other hosts (`world join` there), e.g. 4,5,6,7; one setting only.
    #[arg(long, requires = "listen")]
    pub remote: Option<String>,
    #[command(flatten)]
    pub link: LinkArgs,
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
