//! Agents on other hosts (docs/runtime.md §19): for
//! the ids of `--remote` the world starts no agent process but one bridge,
//! `safeswarm-bridge serve`, beside its own executable. The bridge stands in
//! for those agents on their services and mirrors them over Zenoh; the tick
//! loop does not know the difference. The world links no Zenoh: the bridge
//! is its own program.

use std::io::Write as _;
use std::os::fd::OwnedFd;
use std::os::unix::net::UnixStream;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use safeswarm_wire::RunName;
use safeswarm_wire::auth::Key;

use safeswarm_host::flag;

/// The bridge program's file name (beside the world's executable).
pub const BRIDGE_BIN: &str = "safeswarm-bridge";

/// How long the world waits for its bridge to forward the stop and exit.
pub const BRIDGE_GRACE: Duration = Duration::from_secs(3);

/// How long the world waits for its bridge's link to be up (the bridge
/// itself waits up to 10 s for the run's static data first).
pub const BRIDGE_READY: Duration = Duration::from_secs(15);

/// The line `safeswarm-bridge serve` prints on stdout once its link is up.
pub const READY_LINE: &str = "link up";

/// The bridge ended, or said nothing, before its link was up.
#[derive(Debug, thiserror::Error)]
#[error("the bridge (safeswarm-bridge serve) {what} before its link was up (its own error is above)")]
pub struct BridgeFailed {
    /// What happened: exited with a code, or was silent for [`BRIDGE_READY`].
    pub what: String,
    /// Its exit code, if it exited with one.
    pub code: Option<i32>,
}

/// Where the remote agents are reached.
#[derive(Debug, Clone)]
pub struct Remote {
    /// The agents on other hosts.
    pub ids: Vec<usize>,
    /// `tcp/HOST:PORT` the bridge listens on.
    pub listen: String,
    /// The bridge program.
    pub bridge: PathBuf,
    /// How the link is secured.
    pub security: safeswarm_wire::remote::LinkSecurity,
}

/// The bridge program is not built.
#[derive(Debug, thiserror::Error)]
#[error(
    "{} is missing: `--listen`/`--remote` and `world join` need the bridge program beside the world's; \
     build it with `cargo build --release -p safeswarm-bridge`",
    .0.display()
)]
pub struct BridgeMissing(pub PathBuf);

/// The bridge beside `exe`.
///
/// # Errors
/// It is not there (or not a file).
pub fn bridge_beside(exe: &Path) -> Result<PathBuf, BridgeMissing> {
    let p = exe.parent().unwrap_or_else(|| Path::new(".")).join(BRIDGE_BIN);
    if p.is_file() { Ok(p) } else { Err(BridgeMissing(p)) }
}

/// The running bridge; stopped on drop.
#[derive(Debug)]
pub struct Bridge {
    child: Option<Child>,
    /// Its figures (JSON), written when it ends (`serve` only).
    pub stats: Option<PathBuf>,
}

/// Starts the bridge for `remote` with their `keys` (in the order of
/// `remote.ids`) on its stdin, a socket pair written once (as an agent's);
/// under real time (`rt_cpus`) it asks for its own priority on those CPUs
/// (`--rt --rt-cpus`), not the world's it would inherit.
///
/// # Errors
/// The bridge cannot be started, or its keys not handed over.
pub fn spawn(remote: &Remote, run: &RunName, keys: &[Key], rt_cpus: Option<&[usize]>) -> std::io::Result<Bridge> {
    let stats = run
        .root_dir()
        .map_err(std::io::Error::other)?
        .parent()
        .map_or_else(|| PathBuf::from("."), Path::to_path_buf)
        .join(format!("{}.bridge.json", run.tag()));
    let _ = std::fs::remove_file(&stats);
    let ids: Vec<String> = remote.ids.iter().map(ToString::to_string).collect();
    let (mut ours, theirs) = UnixStream::pair()?;
    let mut cmd = Command::new(&remote.bridge);
    cmd.arg("serve")
        .arg(flag("run-name", run.as_str()))
        .arg(flag("listen", &remote.listen))
        .arg(flag("ids", ids.join(",")))
        .arg(flag("stats", &stats))
        .args(remote.security.bridge_args());
    if let Some(cpus) = rt_cpus {
        cmd.args(safeswarm_host::rt_args(cpus));
    }
    let child = cmd
        .stdin(Stdio::from(OwnedFd::from(theirs)))
        .stdout(Stdio::piped())
        .spawn()
        .map_err(|e| std::io::Error::new(e.kind(), format!("starting {}: {e}", remote.bridge.display())))?;
    let bridge = Bridge { child: Some(child), stats: Some(stats) };
    for k in keys {
        // A bridge that already refused its flags closed its end: its exit says why.
        let _ = ours.write_all(k.bytes());
    }
    Ok(bridge)
}

impl Bridge {
    /// Its process id, while it runs.
    #[must_use]
    pub fn pid(&self) -> Option<u32> {
        self.child.as_ref().map(Child::id)
    }

    /// Waits (at most [`BRIDGE_READY`]) until the bridge says its link is
    /// up, calling `between` every 10 ms (the world hands its static data to
    /// late subscribers, the bridge among them, on a connection update).
    ///
    /// # Errors
    /// It exited first (a bad `--tls` folder: its code 2) or said nothing.
    pub fn wait_ready(&mut self, mut between: impl FnMut()) -> Result<(), BridgeFailed> {
        let Some(c) = self.child.as_mut() else { return Ok(()) };
        let out = c.stdout.take();
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            let mut line = String::new();
            if let Some(o) = out {
                let _ = std::io::BufRead::read_line(&mut std::io::BufReader::new(o), &mut line);
            }
            let _ = tx.send(line);
        });
        let start = Instant::now();
        let line = loop {
            between();
            match rx.recv_timeout(Duration::from_millis(10)) {
                Ok(line) => break line,
                Err(_) if start.elapsed() < BRIDGE_READY => {}
                Err(_) => break String::new(),
            }
        };
        if line.trim() == READY_LINE {
            return Ok(());
        }
        let start = Instant::now();
        while matches!(c.try_wait(), Ok(None)) && start.elapsed() < Duration::from_millis(500) {
            std::thread::sleep(Duration::from_millis(10));
        }
        Err(match c.try_wait() {
            Ok(Some(status)) => BridgeFailed { what: format!("exited with {status}"), code: status.code() },
            _ => BridgeFailed { what: format!("said nothing for {BRIDGE_READY:?}"), code: None },
        })
    }
}

impl Bridge {
    /// Waits up to [`BRIDGE_GRACE`] for the bridge to forward the stop and
    /// exit, then stops it; returns its figures (JSON) if it wrote them.
    pub fn finish(mut self) -> Option<serde_json::Value> {
        if let Some(mut c) = self.child.take() {
            let start = Instant::now();
            while matches!(c.try_wait(), Ok(None)) && start.elapsed() < BRIDGE_GRACE {
                std::thread::sleep(Duration::from_millis(10));
            }
            stop(&mut c);
        }
        let stats = self.stats.take()?;
        let text = std::fs::read_to_string(&stats).ok();
        let _ = std::fs::remove_file(&stats);
        text.and_then(|t| serde_json::from_str(&t).ok())
    }
}

fn stop(c: &mut Child) {
    if matches!(c.try_wait(), Ok(None)) {
        if let Ok(pid) = i32::try_from(c.id()) {
            // SAFETY: signalling a child we spawned and have not reaped.
            unsafe { libc::kill(pid, libc::SIGTERM) };
        }
        let start = Instant::now();
        while matches!(c.try_wait(), Ok(None)) && start.elapsed() < safeswarm_host::children::GRACE {
            std::thread::sleep(Duration::from_millis(10));
        }
        let _ = c.kill();
    }
    let _ = c.wait();
}

impl Drop for Bridge {
    fn drop(&mut self) {
        if let Some(mut c) = self.child.take() {
            stop(&mut c);
        }
        if let Some(s) = &self.stats {
            let _ = std::fs::remove_file(s);
        }
    }
}

/// A monitor's own bridge (`safeswarm-bridge watch`, docs/runtime.md §21):
/// it mirrors run `run`'s static data and truth from host A's bridge at
/// `connect` into this host's namespace `local`, waiting up to `wait` for
/// host A. Its stdout (returned) prints one line once the run's data is
/// there, and ends when the bridge does; the bridge stops on drop.
///
/// # Errors
/// The bridge cannot be started.
pub fn spawn_watch(
    bridge: &Path,
    run: &RunName,
    local: &RunName,
    connect: &str,
    security: &safeswarm_wire::remote::LinkSecurity,
    wait: Duration,
) -> std::io::Result<(Bridge, std::process::ChildStdout)> {
    let mut child = Command::new(bridge)
        .arg("watch")
        .args([flag("run-name", run.as_str()), flag("local-name", local.as_str()), flag("connect", connect)])
        .args(security.bridge_args())
        .arg(flag("connect-timeout-s", wait.as_secs_f64().max(0.1).to_string()))
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .spawn()
        .map_err(|e| std::io::Error::new(e.kind(), format!("starting {}: {e}", bridge.display())))?;
    let out = child.stdout.take().ok_or_else(|| std::io::Error::other("the bridge's stdout"))?;
    Ok((Bridge { child: Some(child), stats: None }, out))
}

impl Bridge {
    /// Stops the bridge (SIGTERM, then SIGKILL after a grace) and returns
    /// its exit code, if it exited with one.
    pub fn end(mut self) -> Option<i32> {
        let mut c = self.child.take()?;
        stop(&mut c);
        c.wait().ok().and_then(|s| s.code())
    }
}

/// With remote agents, the summary's `bridge` object (docs/runtime.md §19):
/// the round trip of all agents and of this host's alone [µs], and the
/// bridge's own figures (`stage`) as it reported them.
#[must_use]
pub fn bridge_figures(t: &super::Timing) -> Option<serde_json::Value> {
    let local = t.local_round_trip.as_ref()?;
    let p = |l: &safeswarm_host::Latency| serde_json::to_value(l.percentiles()).unwrap_or_default();
    Some(serde_json::json!({
        "round_trip": p(&t.run.round_trip),
        "local_round_trip": p(local),
        "stage": t.bridge,
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_missing_bridge_names_the_path_and_the_build_command() {
        let dir = std::env::temp_dir().join(format!("safeswarm-nobridge-{}", std::process::id()));
        let e = bridge_beside(&dir.join("world")).expect_err("no bridge there").to_string();
        assert!(e.contains(&dir.join(BRIDGE_BIN).display().to_string()), "{e}");
        assert!(e.contains("cargo build --release -p safeswarm-bridge"), "{e}");
    }
}
