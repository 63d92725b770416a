//! The Zenoh side of a bridge: one peer session, TCP only, no scouting
//! (multicast scouting is off: it finds nothing inside a network namespace
//! and would announce the run to the whole LAN), one side listening on the
//! endpoint the user gives, the other connecting to it.
//!
//! Quality of service, chosen for a control loop:
//! - sensing batches in real time ([`crate::batch`], one per host and
//!   tick), and truth: `CongestionControl::Drop` and express (Zenoh adds no
//!   batching of its own): when the link is congested a batch is dropped
//!   rather than queued, and the receiver keeps only the newest
//!   ([`SENSING_RING`] per agent of the host: a tick may go in one batch
//!   per agent); sensing in lockstep: `Block` (the world waits for every
//!   command, so no sample may be lost), received into a FIFO
//!   (`join/inbox.rs`);
//! - command batches: `CongestionControl::Block` (TCP is reliable; a full
//!   queue holds the sender rather than losing a command), express,
//!   received into a bounded FIFO of [`COMMAND_FIFO`] per remote agent.

use std::time::Duration;

use safeswarm_wire::RunName;
use zenoh::Wait as _;

/// Sensing batches kept per agent of the host at the receiving bridge in
/// real time (default 2; newest win).
pub const SENSING_RING: usize = 2;
/// Command batches queued at host A's bridge, per remote agent.
pub const COMMAND_FIFO: usize = 16;
/// Truth samples queued at a joining bridge (newest wins).
pub const TRUTH_RING: usize = 8;
/// How long a bridge waits for its peer before it gives up (default) [s].
pub const CONNECT_TIMEOUT: Duration = Duration::from_secs(20);

/// Why a link could not be set up.
#[derive(Debug, thiserror::Error)]
pub enum LinkError {
    /// The endpoint is not `tcp/HOST:PORT`.
    #[error(transparent)]
    Endpoint(#[from] safeswarm_wire::remote::RemoteArgError),
    /// Zenoh refused the configuration or could not open the session.
    #[error("zenoh: {0}")]
    Zenoh(String),
    /// The TLS door could not open.
    #[error("the link's door: {0}")]
    Door(String),
}

/// Which end of the link this bridge is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// Listens on the endpoint (host A, the world's).
    Listen,
    /// Connects to it (host B).
    Connect,
    /// Connects to it as a Zenoh client, which a peer routes to
    /// (`probe --as-client` only: what a certificate holder could try).
    Client,
}

/// How long an accepted link may take for Zenoh's own opening handshake
/// [ms] (default 2000): on a plaintext link, idle connections are dropped
/// this soon.
pub const ACCEPT_TIMEOUT_MS: u64 = 2_000;

/// How the link is secured, checked.
#[derive(Debug, Clone)]
pub enum Security {
    /// Mutual TLS with this side's certificates, through a door
    /// ([`crate::door`]).
    Tls(crate::tls::Tls),
    /// In the clear (`--insecure-plaintext-link`): Zenoh on TCP itself.
    Plaintext,
}

/// A bridge's side of the link: its Zenoh session and, on a TLS link, its
/// door (and host A's watchers' own session).
pub struct Link {
    /// The session every message of the run goes through.
    pub session: zenoh::Session,
    /// Host A on a TLS link: the session watchers reach (the truth and
    /// `watch` only); `None` where `session` serves them too.
    pub watch: Option<zenoh::Session>,
    _door: Option<crate::door::Door>,
    sockets: Vec<std::path::PathBuf>,
}

impl Link {
    /// Closes the sessions and the door.
    pub fn close(self) {
        let _ = self.session.close().wait();
        if let Some(w) = &self.watch {
            let _ = w.close().wait();
        }
    }
}

impl Drop for Link {
    fn drop(&mut self) {
        for s in &self.sockets {
            let _ = std::fs::remove_file(s);
            let _ = std::fs::remove_file(format!("{}.lock", s.display()));
        }
    }
}

fn zerr(e: impl std::fmt::Display) -> LinkError {
    LinkError::Zenoh(e.to_string())
}

fn door_err(e: crate::door::DoorError) -> LinkError {
    LinkError::Door(e.to_string())
}

/// Where this user's private sockets of run `run` go:
/// `<root>/<tag>.<what>.<pid>.sock`; those of a bridge that died without
/// removing them (its pid gone) are removed first.
fn socket(run: &RunName, what: &str) -> Result<std::path::PathBuf, LinkError> {
    let dir = run.root_dir().map_err(|e| LinkError::Door(e.to_string()))?;
    let root = dir.parent().unwrap_or(&dir).to_path_buf();
    safeswarm_os::user_root::ensure(&root).map_err(|e| LinkError::Door(e.to_string()))?;
    remove_stale(&root, &format!("{}.{what}.", run.tag()));
    Ok(root.join(format!("{}.{what}.{}.sock", run.tag(), std::process::id())))
}

/// Removes `<prefix><pid>.sock` (and its `.lock`) of every pid that is gone.
fn remove_stale(root: &std::path::Path, prefix: &str) {
    let Ok(d) = std::fs::read_dir(root) else { return };
    for e in d.filter_map(Result::ok) {
        let name = e.file_name();
        let Some(rest) = name.to_str().and_then(|n| n.strip_prefix(prefix)) else { continue };
        let Some(pid) = rest.strip_suffix(".sock").or_else(|| rest.strip_suffix(".sock.lock")) else { continue };
        let Ok(pid) = pid.parse::<i32>() else { continue };
        // SAFETY: kill with signal 0 only checks that the process exists.
        let gone =
            unsafe { libc::kill(pid, 0) } != 0 && std::io::Error::last_os_error().raw_os_error() == Some(libc::ESRCH);
        if gone {
            let _ = std::fs::remove_file(e.path());
        }
    }
}

/// Opens this side of the link of run `run` (`local`: this host's name of
/// it, for the private sockets).
///
/// # Errors
/// A bad endpoint, a door that cannot open, or Zenoh cannot listen or connect.
pub fn open(role: Role, endpoint: &str, security: &Security, run: &RunName) -> Result<Link, LinkError> {
    let flag = if role == Role::Listen { "--listen" } else { "--connect" };
    safeswarm_wire::remote::check_endpoint(flag, endpoint)?;
    let Security::Tls(t) = security else {
        let session = session(role, endpoint, None)?;
        return Ok(Link { session, watch: None, _door: None, sockets: Vec::new() });
    };
    let (addr, _) = crate::door::host_port(endpoint);
    match role {
        Role::Listen => {
            let (join, watch) = (socket(run, "join")?, socket(run, "watch")?);
            let at = |p: &std::path::Path| format!("unixsock-stream/{}", p.display());
            let session = session(role, &at(&join), Some(&JOIN_DENIED))?;
            let w = session_or_close(role, &at(&watch), &session)?;
            let targets = crate::door::accept::Targets { join: join.clone(), watch: watch.clone() };
            let door = crate::door::accept::open(&addr, t, targets).map_err(door_err);
            let door = door.inspect_err(|_| {
                let _ = session.close().wait();
                let _ = w.close().wait();
            })?;
            Ok(Link { session, watch: Some(w), _door: Some(door), sockets: vec![join, watch] })
        }
        Role::Connect | Role::Client => {
            let path = socket(run, "link")?;
            let door = crate::door::dial::open(endpoint, t, &path).map_err(door_err)?;
            let session = session(role, &format!("unixsock-stream/{}", path.display()), None)?;
            Ok(Link { session, watch: None, _door: Some(door), sockets: vec![path] })
        }
    }
}

fn session_or_close(role: Role, at: &str, other: &zenoh::Session) -> Result<zenoh::Session, LinkError> {
    session(role, at, Some(&WATCH_DENIED)).inspect_err(|_| {
        let _ = other.close().wait();
    })
}

/// What a proven peer may not send host A's join session: it may not
/// declare a queryable (it would answer another join's `hello` in host A's
/// place and learn its nonce), a liveliness token, or send replies or deletes.
const JOIN_DENIED: [&str; 4] = ["declare_queryable", "liveliness_token", "reply", "delete"];
/// What a watcher may not send host A's watchers' session: anything but
/// its query, its subscriptions and its liveliness subscription.
const WATCH_DENIED: [&str; 5] = ["put", "delete", "declare_queryable", "liveliness_token", "reply"];

/// Zenoh's access control of a session behind host A's door: every peer
/// comes over the door's unix socket, and `denied` from it is dropped.
fn access_control(denied: &[&str]) -> serde_json::Value {
    serde_json::json!({
        "enabled": true,
        "default_permission": "allow",
        "rules": [{ "id": "denied", "messages": denied, "flows": ["ingress"], "permission": "deny", "key_exprs": ["**"] }],
        "subjects": [{ "id": "door", "link_protocols": ["unixsock-stream"] }],
        "policies": [{ "rules": ["denied"], "subjects": ["door"] }],
    })
}

/// A peer session listening on or connecting to `at`, no scouting; behind
/// host A's door, with `denied` refused from its peers.
fn session(role: Role, at: &str, denied: Option<&[&str]>) -> Result<zenoh::Session, LinkError> {
    let mut c = zenoh::Config::default();
    let set = |c: &mut zenoh::Config, k: &str, v: &str| c.insert_json5(k, v).map_err(zerr);
    if let Some(d) = denied {
        set(&mut c, "access_control", &access_control(d).to_string())?;
    }
    set(&mut c, "mode", if role == Role::Client { "\"client\"" } else { "\"peer\"" })?;
    set(&mut c, "scouting/multicast/enabled", "false")?;
    set(&mut c, "scouting/gossip/enabled", "false")?;
    set(&mut c, "transport/unicast/accept_timeout", &ACCEPT_TIMEOUT_MS.to_string())?;
    let list = serde_json::json!([at]).to_string();
    match role {
        Role::Listen => set(&mut c, "listen/endpoints", &list)?,
        Role::Connect | Role::Client => {
            // A connecting side listens nowhere (a peer listens on a
            // random TCP port by default).
            set(&mut c, "listen/endpoints", "[]")?;
            set(&mut c, "connect/endpoints", &list)?;
            // Keep retrying while host A's bridge is not up yet or restarts.
            set(&mut c, "connect/timeout_ms", "-1")?;
            set(&mut c, "connect/exit_on_failure", "false")?;
        }
    }
    set(&mut c, "transport/shared_memory/enabled", "false").ok();
    zenoh::open(c).wait().map_err(zerr)
}

/// The key expressions of one run.
#[derive(Debug, Clone)]
pub struct Keys {
    root: String,
}

impl Keys {
    /// Under `safeswarm/<run>/` (run names are `[A-Za-z0-9_-]`, always a
    /// valid key expression).
    #[must_use]
    pub fn new(run: &RunName) -> Self {
        Self { root: format!("safeswarm/{}", run.as_str()) }
    }

    /// `name` under the run.
    #[must_use]
    pub fn key(&self, name: &str) -> String {
        format!("{}/{name}", self.root)
    }

    /// Agent i's sensing.
    #[must_use]
    pub fn sensing(&self, i: usize) -> String {
        self.key(&format!("s/{i}"))
    }

    /// Agent i's commands.
    #[must_use]
    pub fn command(&self, i: usize) -> String {
        self.key(&format!("c/{i}"))
    }

    /// Host h's sensing batches (A → h).
    #[must_use]
    pub fn sensing_batch(&self, h: u32) -> String {
        self.key(&format!("s/host/{h}"))
    }

    /// Host h's command batches (h → A).
    #[must_use]
    pub fn command_batch(&self, h: u32) -> String {
        self.key(&format!("c/host/{h}"))
    }

    /// The host number of a command batch's key, if it is one of this run.
    #[must_use]
    pub fn host_of(&self, key: &str) -> Option<u32> {
        key.strip_prefix(&self.root)?.strip_prefix("/c/host/")?.parse().ok()
    }

    /// The agent id of a sensing or command key, if it is one of this run.
    #[must_use]
    pub fn agent_of(&self, key: &str) -> Option<usize> {
        key.strip_prefix(&self.root)?.rsplit('/').next()?.parse().ok()
    }
}

/// Host A's bridge coming and going: a liveliness subscriber on its
/// `serve` token, with its current state first (history), 16 changes
/// buffered.
///
/// # Errors
/// Zenoh refuses the subscriber.
pub fn serve_presence(
    session: &zenoh::Session,
    k: &Keys,
) -> Result<zenoh::pubsub::Subscriber<zenoh::handlers::FifoChannelHandler<zenoh::sample::Sample>>, crate::BridgeError> {
    session
        .liveliness()
        .declare_subscriber(k.key("serve"))
        .history(true)
        .with(zenoh::handlers::FifoChannel::new(16))
        .wait()
        .map_err(|e| crate::BridgeError::Link(LinkError::Zenoh(e.to_string())))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_name_the_agent() {
        let k = Keys::new(&RunName::new("demo").expect("name"));
        assert_eq!(k.sensing(3), "safeswarm/demo/s/3");
        assert_eq!(k.agent_of(&k.command(12)), Some(12));
        assert_eq!(k.agent_of("safeswarm/other/c/1"), None);
        assert_eq!(k.host_of(&k.command_batch(2)), Some(2));
        assert_eq!(k.host_of(&k.command(2)), None, "a single command is no batch");
        assert_eq!(k.host_of("safeswarm/other/c/host/1"), None);
    }
}
