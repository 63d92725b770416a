//! The door of a TLS link (docs/runtime.md §19 "Who may use the link"):
//! the bridges' Zenoh sessions never face the network on a TLS link. Host
//! A's sessions listen on unix sockets in this user's private directory;
//! the door ([`accept`]) listens on the user's `tls/HOST:PORT`, proves every
//! connection with mutual TLS 1.3 against the link's authority within
//! [`HANDSHAKE`], and only then joins it, by its certificate's role, to
//! the join session's socket or the watchers' one. Host B's bridge has a
//! door of its own ([`dial`]) on a private unix socket, which its Zenoh
//! session connects to and which carries each connection to host A over
//! TLS.
//!
//! Zenoh's own TLS link is not used: zenoh-link-tls 1.10 reads and writes
//! one rustls connection from two tasks at once through an `UnsafeCell`
//! (zenoh issue 2557), which corrupted memory in the first run here.
//! The door keeps each connection in one task (`copy_bidirectional`).

pub mod accept;
pub mod carry;
pub mod config;
pub mod crowd;
pub mod dial;

use std::time::Duration;

/// A connection must finish the TLS handshake within this [s: 2]; an idle
/// or slow one is dropped and counted.
pub const HANDSHAKE: Duration = Duration::from_secs(2);
/// Connections at once from one IP address (an IPv6 /64) that have not
/// yet proved themselves (default 8): one address cannot take the door.
pub const PER_ADDRESS: usize = 8;
/// Proven connections at once from one address (default 16), counted
/// apart, so that strangers cannot crowd out a proven side.
pub const PROVEN_PER_ADDRESS: usize = 16;
/// Connections at once in all (default 256; each proven one holds three
/// descriptors, within the 1024 of a default soft limit, which the bridge
/// raises to the hard one).
pub const MAX_CONNECTIONS: usize = 256;
/// Once one direction of a carried connection has ended, the other gets
/// this long to end too [s: 2] (a half-closed peer cannot hold a place).
pub const LINGER: Duration = Duration::from_secs(2);
/// TCP keepalive of carried connections: probes after this much silence
/// [s: 10], every 5 s, 3 of them; a peer that vanished without a word is
/// dropped within about 25 s.
pub const KEEPALIVE_IDLE_S: i32 = 10;
/// Refused connections printed on stderr; the rest are only counted.
pub const LOGGED: u64 = 8;

/// Why a door could not open.
#[derive(Debug, thiserror::Error)]
pub enum DoorError {
    /// The address does not resolve or cannot be bound.
    #[error("{what} {addr}: {source}")]
    Net {
        /// `--listen` or `--connect`.
        what: &'static str,
        /// HOST:PORT or the socket path.
        addr: String,
        /// The OS error.
        source: std::io::Error,
    },
    /// The certificates do not make a TLS configuration.
    #[error("TLS: {0}")]
    Tls(String),
}

/// A running door; closed (its tasks and sockets gone) on drop.
pub struct Door {
    runtime: Option<tokio::runtime::Runtime>,
    socket: Option<std::path::PathBuf>,
}

impl Door {
    fn new(what: &'static str) -> Result<Self, DoorError> {
        let rt = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(1)
            .thread_name("safeswarm-door")
            .enable_io()
            .enable_time()
            .build()
            .map_err(|source| DoorError::Net { what, addr: "a runtime".into(), source })?;
        Ok(Self { runtime: Some(rt), socket: None })
    }

    fn handle(&self) -> tokio::runtime::Handle {
        self.runtime.as_ref().map(|r| r.handle().clone()).expect("a door's runtime lives as long as the door")
    }
}

impl Drop for Door {
    fn drop(&mut self) {
        if let Some(rt) = self.runtime.take() {
            rt.shutdown_timeout(Duration::from_millis(200));
        }
        if let Some(s) = &self.socket {
            let _ = std::fs::remove_file(s);
        }
    }
}

/// `HOST:PORT` of a `tls/HOST:PORT` endpoint, and HOST without brackets.
#[must_use]
pub fn host_port(endpoint: &str) -> (String, String) {
    let rest = endpoint.split_once('/').map_or(endpoint, |(_, r)| r);
    let host = rest.rsplit_once(':').map_or(rest, |(h, _)| h);
    (rest.to_owned(), host.trim_start_matches('[').trim_end_matches(']').to_owned())
}

#[cfg(test)]
mod tests {
    #[test]
    fn an_endpoint_gives_its_address_and_host() {
        assert_eq!(super::host_port("tls/10.0.0.1:7447"), ("10.0.0.1:7447".into(), "10.0.0.1".into()));
        assert_eq!(super::host_port("tls/[::1]:7447"), ("[::1]:7447".into(), "::1".into()));
        assert_eq!(super::host_port("tls/a.example:1"), ("a.example:1".into(), "a.example".into()));
    }
}
