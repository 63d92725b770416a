//! Agents on other hosts (docs/runtime.md §19): `world run --listen
//! --remote`, `world join`, and the summary's `bridge` object. The world
//! links no Zenoh: both start the `safeswarm-bridge` program beside it.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use safeswarm_host::flag;
use safeswarm_wire::RunName;
use safeswarm_wire::remote::{LinkSecurity, parse_ids};
use safeswarm_world::runtime;

use super::args_hosts::{CertsArgs, JoinArgs, LinkArgs};
use super::bounds;
use super::error::{UsageError, WorldError};

/// The checked security of a link given with `flag` to `endpoint`.
fn security(link: &LinkArgs, flag: &str, endpoint: &str) -> Result<LinkSecurity, UsageError> {
    let s = LinkSecurity::of(flag, endpoint, link.tls.as_deref(), link.insecure_plaintext_link);
    s.map_err(|e| UsageError(e.0))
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
    let security = security(link, "--listen", &listen)?;
    let ids = remote_ids(ids, n)?;
    let bridge = runtime::bridge_beside(exe).map_err(|e| UsageError(e.to_string()))?;
    Ok(Some(runtime::Remote { ids, listen, bridge, security }))
}

/// The agents of `--remote IDS` of a run of `n` agents.
///
/// # Errors
/// An id that is not a number below `n`, or one given twice.
pub fn remote_ids(ids: &str, n: usize) -> Result<Vec<usize>, UsageError> {
    parse_ids("--remote", ids, n).map_err(|e| UsageError(e.0))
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
    let security = security(&a.link, "--connect", &a.connect)?;
    parse_ids("--ids", &a.ids, safeswarm_scenario::capacity::MAX_AGENTS).map_err(|e| UsageError(e.0))?;
    let agent_bin = bounds::agent_bin(a.agent_bin.as_deref())?;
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
    if a.rt {
        cmd.arg("--rt");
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
