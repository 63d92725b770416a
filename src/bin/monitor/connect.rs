//! `monitor --connect tcp/HOST:PORT` (docs/runtime.md §21): a run on another
//! host, watched through a bridge of this monitor's own (`safeswarm-bridge
//! watch`, beside this executable) that mirrors the run's static data and
//! truth into a namespace of this host; the monitor then attaches to that
//! namespace as to a local run. The monitor links no Zenoh.

use safeswarm_wire::remote::LinkSecurity;
use std::io::BufRead as _;
use std::time::Duration;

use safeswarm_wire::RunName;
use safeswarm_wire::exit::{self, HasExitCode};
use safeswarm_wire::naming::MAX_RUN_NAME;
use safeswarm_world::runtime::{self, Bridge};

/// The monitor's bridge, running; stopped by [`Connected::end`] or on drop.
pub struct Connected {
    bridge: Bridge,
    /// This host's name of the mirrored run (the monitor attaches to it).
    pub local: RunName,
    _out: std::io::BufReader<std::process::ChildStdout>,
}

/// Why `--connect` could not start watching.
#[derive(Debug, thiserror::Error)]
pub enum ConnectError {
    /// A bad `--connect` or `--local-name`, or no bridge program (exit 2).
    #[error("{0}")]
    Usage(String),
    /// The bridge could not be started (exit 1).
    #[error("{0}")]
    Spawn(std::io::Error),
    /// The bridge ended before the run's data came (its message is above).
    #[error("the bridge to {endpoint} ended ({}) before run {run}'s data came", exit_text(*.code))]
    Ended {
        /// Host A's bridge.
        endpoint: String,
        /// The run.
        run: String,
        /// The bridge's exit code.
        code: Option<i32>,
    },
}

/// `exit N`, or how else the bridge ended.
fn exit_text(code: Option<i32>) -> String {
    code.map_or_else(|| "killed by a signal".to_owned(), |c| format!("exit {c}"))
}

impl HasExitCode for ConnectError {
    /// 2 for bad input (the bridge's 2 too: a bad name or a name in use), else 1.
    fn exit_code(&self) -> u8 {
        match self {
            Self::Usage(_) | Self::Ended { code: Some(2), .. } => exit::USAGE,
            _ => exit::RUNTIME,
        }
    }
}

/// How `--connect`'s link is secured: `--tls DIR` (the `watch` folder of
/// `world certs`) or `--insecure-plaintext-link`.
#[derive(Debug, Clone, Copy)]
pub struct Link<'a> {
    /// `--tls`.
    pub tls: Option<&'a std::path::Path>,
    /// `--insecure-plaintext-link`.
    pub plaintext: bool,
}

/// This host's default name of a mirrored run: `RUN-mPID` (within the
/// longest run name), so that several monitors of one run never collide.
#[must_use]
pub fn default_local(run: &RunName) -> String {
    let tail = format!("-m{}", std::process::id());
    let head: String = run.as_str().chars().take(MAX_RUN_NAME - tail.len()).collect();
    format!("{head}{tail}")
}

/// Starts this monitor's bridge to `endpoint` for `run` and waits (up to
/// `wait`, the bridge's own limit) until it mirrors the run's data.
///
/// # Errors
/// A bad endpoint or name, no bridge program, or the bridge ended first.
pub fn connect(
    run: &RunName,
    endpoint: &str,
    link: &Link<'_>,
    local: Option<&str>,
    wait: Duration,
) -> Result<Connected, ConnectError> {
    let security = LinkSecurity::of("--connect", endpoint, link.tls, link.plaintext);
    let security = security.map_err(|e| ConnectError::Usage(e.0))?;
    let local = local.map_or_else(|| default_local(run), str::to_owned);
    let local = RunName::new(&local).map_err(|e| ConnectError::Usage(format!("--local-name: {e}")))?;
    let exe = std::env::current_exe().map_err(ConnectError::Spawn)?;
    let program = runtime::bridge_beside(&exe).map_err(|e| ConnectError::Usage(e.to_string()))?;
    let (bridge, out) =
        runtime::spawn_watch(&program, run, &local, endpoint, &security, wait).map_err(ConnectError::Spawn)?;
    let mut out = std::io::BufReader::new(out);
    let mut line = String::new();
    if matches!(out.read_line(&mut line), Ok(0) | Err(_)) {
        let code = bridge.end();
        return Err(ConnectError::Ended { endpoint: endpoint.to_owned(), run: run.to_string(), code });
    }
    Ok(Connected { bridge, local, _out: out })
}

/// `--connect`, when given: [`connect`].
///
/// # Errors
/// Those of [`connect`].
pub fn start(
    run: &RunName,
    endpoint: Option<&str>,
    link: &Link<'_>,
    local: Option<&str>,
    wait: Duration,
) -> Result<Option<Connected>, ConnectError> {
    endpoint.map(|e| connect(run, e, link, local, wait)).transpose()
}

impl Connected {
    /// Stops the bridge (the run's mirrored files go with it).
    pub fn end(self) {
        let _ = self.bridge.end();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_local_name_is_a_valid_run_name_even_for_the_longest_run() {
        let long = RunName::new(&"r".repeat(MAX_RUN_NAME)).expect("a name");
        let local = default_local(&long);
        assert!(RunName::new(&local).is_ok(), "{local}");
        assert!(local.ends_with(&format!("-m{}", std::process::id())), "{local}");
    }
}
