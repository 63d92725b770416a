//! The Zenoh side of a bridge: one peer session, TCP only, no scouting
//! (multicast scouting is off: it finds nothing inside a network namespace
//! and would announce the run to the whole LAN), one side listening on the
//! endpoint the user gives, the other connecting to it.
//!
//! Quality of service, chosen for a control loop:
//! - sensing in real time, and truth: `CongestionControl::Drop` and express
//!   (not batched): when the link is congested a sample is dropped rather
//!   than queued, and the receiver keeps only the newest ([`SENSING_RING`]
//!   per agent); sensing in lockstep: `Block` (the world waits for every
//!   command, so no sample may be lost; one per agent is in flight);
//! - commands: `CongestionControl::Block` (TCP is reliable; a full queue
//!   holds the sender rather than losing a command), express, received
//!   into a bounded FIFO of [`COMMAND_FIFO`] per agent.

use std::time::Duration;

use safeswarm_interfaces::RunName;
use zenoh::Wait as _;

/// Samples kept per remote agent at the receiving bridge (newest wins).
pub const SENSING_RING: usize = 2;
/// Commands queued per remote agent at the receiving bridge.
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
    Endpoint(#[from] safeswarm_interfaces::remote::RemoteArgError),
    /// Zenoh refused the configuration or could not open the session.
    #[error("zenoh: {0}")]
    Zenoh(String),
}

/// Which end of the link this bridge is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// Listens on the endpoint (host A, the world's).
    Listen,
    /// Connects to it (host B).
    Connect,
}

fn zerr(e: impl std::fmt::Display) -> LinkError {
    LinkError::Zenoh(e.to_string())
}

/// Opens the peer session.
///
/// # Errors
/// A bad endpoint, or Zenoh cannot listen or connect.
pub fn open(role: Role, endpoint: &str) -> Result<zenoh::Session, LinkError> {
    let flag = if role == Role::Listen { "--listen" } else { "--connect" };
    safeswarm_interfaces::remote::check_endpoint(flag, endpoint)?;
    let mut c = zenoh::Config::default();
    let list = format!("[\"{endpoint}\"]");
    let set = |c: &mut zenoh::Config, k: &str, v: &str| c.insert_json5(k, v).map_err(zerr);
    set(&mut c, "mode", "\"peer\"")?;
    set(&mut c, "scouting/multicast/enabled", "false")?;
    set(&mut c, "scouting/gossip/enabled", "false")?;
    match role {
        Role::Listen => set(&mut c, "listen/endpoints", &list)?,
        Role::Connect => {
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
    }
}
