//! What host A's bridge refused, for the summary (`bridge.stage.refused`,
//! docs/runtime.md §19): connections its door refused (no mutual TLS
//! handshake in time, a certificate of no side or of another authority,
//! plain TCP on a TLS port, too many from one address), joins of agents
//! another join already took, and messages on the link that are not a
//! command of a remote agent.

use std::sync::atomic::{AtomicU64, Ordering};

/// The counts of one bridge.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct Counts {
    /// Connections refused at the door: no TLS handshake in time, none of
    /// the link's authority, no side's role, or too many from one address.
    pub tls_connections: u64,
    /// `hello` queries refused (agents already joined, or not remote).
    pub joins: u64,
    /// Messages on the link that are not a command of a remote agent.
    pub messages: u64,
}

static TLS: AtomicU64 = AtomicU64::new(0);
static JOINS: AtomicU64 = AtomicU64::new(0);
static MESSAGES: AtomicU64 = AtomicU64::new(0);

/// The counts so far.
#[must_use]
pub fn counts() -> Counts {
    Counts {
        tls_connections: TLS.load(Ordering::Relaxed),
        joins: JOINS.load(Ordering::Relaxed),
        messages: MESSAGES.load(Ordering::Relaxed),
    }
}

/// One refused join.
pub fn join() {
    JOINS.fetch_add(1, Ordering::Relaxed);
}

/// One refused message; returns whether it is the first.
pub fn message() -> bool {
    MESSAGES.fetch_add(1, Ordering::Relaxed) == 0
}

/// One connection refused at the door; returns the count before it.
pub fn connection() -> u64 {
    TLS.fetch_add(1, Ordering::Relaxed)
}

static DIAL: AtomicU64 = AtomicU64::new(0);

/// One failed attempt to reach host A; returns the count before it.
pub fn dial_failure() -> u64 {
    DIAL.fetch_add(1, Ordering::Relaxed)
}
