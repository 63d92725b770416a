//! One Zenoh message per host, direction and tick (docs/runtime.md §19):
//! host A sends each joined host one batch of its agents' sensing samples,
//! and each joined host sends one batch of its agents' commands back.
//!
//! A batch is length-checked plain bytes, little-endian, then a tag:
//!
//! | part | bytes |
//! |---|---|
//! | header | `magic` u32 ‖ `kind` u32 ‖ `host` u32 ‖ `count` u32 ‖ `t1` u64 ([`HEADER_LEN`]) |
//! | sensing entry (`kind` 1) | `agent` u32 ‖ 0 u32 ‖ [`Sensing`] |
//! | command entry (`kind` 2) | `agent` u32 ‖ 0 u32 ‖ `sent` ‖ `t1` ‖ `t2` ‖ `t3` (u64) ‖ [`Command`] |
//! | tag | HMAC-SHA256 of everything before, keyed by the host's key, first [`TAG_LEN`] bytes |
//!
//! The messages inside are the run's own `#[repr(C)]` bytes, as in shared
//! memory (each still carries its agent's MAC, which the agent or the
//! world checks as for a local one). The host key is made by host A for
//! each join when it takes its agents ([`crate::claims`]) and handed to it
//! once, with the agents' keys: a batch is accepted only with the tag of
//! the host it names, and only if every entry is an agent that host holds.
//! Anything else is refused whole ([`BatchError`]); host A counts it in
//! `bridge.stage.refused.messages`.

use ring::hmac;
use safeswarm_wire::messages::{Command, Sensing};
use safeswarm_wire::plain::{bytes_of, from_bytes};

use crate::wire::Stamps;

/// `SSB1`, the first four bytes of every batch.
pub const MAGIC: u32 = u32::from_le_bytes(*b"SSB1");
/// Header length [bytes].
pub const HEADER_LEN: usize = 24;
/// Tag length [bytes]: the first 128 bits of the HMAC-SHA256.
pub const TAG_LEN: usize = 16;
/// A host key's length [bytes].
pub const HOST_KEY_LEN: usize = 32;
/// Entries a batch may carry at most (the run's agent capacity).
pub const MAX_ENTRIES: usize = safeswarm_scenario::capacity::MAX_AGENTS;
/// A sensing entry's length [bytes].
pub const SENSING_ENTRY_LEN: usize = 8 + size_of::<Sensing>();
/// A command entry's length [bytes].
pub const COMMAND_ENTRY_LEN: usize = 8 + 32 + size_of::<Command>();

/// Which way a batch goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum Kind {
    /// Sensing samples, host A to a joined host.
    Sensing = 1,
    /// Commands, a joined host to host A.
    Commands = 2,
}

impl Kind {
    fn entry_len(self) -> usize {
        match self {
            Self::Sensing => SENSING_ENTRY_LEN,
            Self::Commands => COMMAND_ENTRY_LEN,
        }
    }
}

/// One host's batch key.
#[derive(Clone)]
pub struct HostKey(hmac::Key);

impl HostKey {
    /// The key of these bytes.
    #[must_use]
    pub fn new(bytes: &[u8; HOST_KEY_LEN]) -> Self {
        Self(hmac::Key::new(hmac::HMAC_SHA256, bytes))
    }

    /// A fresh random key's bytes, or `None` if the system has no randomness.
    #[must_use]
    pub fn generate() -> Option<[u8; HOST_KEY_LEN]> {
        let mut b = [0u8; HOST_KEY_LEN];
        ring::rand::SecureRandom::fill(&ring::rand::SystemRandom::new(), &mut b).ok()?;
        Some(b)
    }

    fn tag(&self, b: &[u8]) -> [u8; TAG_LEN] {
        let t = hmac::sign(&self.0, b);
        let mut out = [0u8; TAG_LEN];
        out.copy_from_slice(&t.as_ref()[..TAG_LEN]);
        out
    }
}

impl std::fmt::Debug for HostKey {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("HostKey(..)")
    }
}

/// Why a batch was refused (whole: no entry of it is used).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum BatchError {
    /// Shorter than a header and a tag.
    #[error("a batch of {0} bytes is shorter than its header and tag")]
    Truncated(usize),
    /// Not a batch of this kind (magic or kind).
    #[error("not a {0:?} batch (magic or kind)")]
    NotBatch(Kind),
    /// No entry, or more than [`MAX_ENTRIES`].
    #[error("a batch of {0} entries (1 to {MAX_ENTRIES} allowed)")]
    Count(u32),
    /// The length is not the header's count of entries and a tag.
    #[error("a batch of {count} entries has {got} bytes, not {want}")]
    Length {
        /// Entries the header counts.
        count: u32,
        /// Bytes received.
        got: usize,
        /// Bytes it should have.
        want: usize,
    },
    /// The header names another host than the key it came on.
    #[error("a batch on host {key}'s key names host {named}")]
    WrongHost {
        /// The host of the key expression.
        key: u32,
        /// The host in the header.
        named: u32,
    },
    /// No host of that number holds agents.
    #[error("no joined host {0}")]
    UnknownHost(u32),
    /// The tag is not the host key's.
    #[error("a batch of host {0} with a tag not of its key")]
    Tag(u32),
    /// An entry names an agent the host does not hold.
    #[error("a batch of host {host} names agent {agent}, which that host does not hold")]
    ForeignAgent {
        /// The host.
        host: u32,
        /// The agent named.
        agent: u32,
    },
}

/// A batch being written.
pub struct Writer {
    buf: Vec<u8>,
    count: u32,
}

impl Writer {
    /// An empty batch of `kind` from or to `host`, with bridge A's send
    /// stamp `t1` [ns] (0 for commands).
    #[must_use]
    pub fn new(kind: Kind, host: u32, t1: u64, entries: usize) -> Self {
        let mut buf = Vec::with_capacity(HEADER_LEN + entries * kind.entry_len() + TAG_LEN);
        for w in [MAGIC, kind as u32, host, 0] {
            buf.extend_from_slice(&w.to_le_bytes());
        }
        buf.extend_from_slice(&t1.to_le_bytes());
        Self { buf, count: 0 }
    }

    fn agent(&mut self, agent: usize) {
        self.count += 1;
        self.buf.extend_from_slice(&(agent as u32).to_le_bytes());
        self.buf.extend_from_slice(&0u32.to_le_bytes());
    }

    /// Adds agent `agent`'s sensing sample.
    pub fn sensing(&mut self, agent: usize, s: &Sensing) {
        self.agent(agent);
        self.buf.extend_from_slice(bytes_of(s));
    }

    /// Adds agent `agent`'s command with its stamps.
    pub fn command(&mut self, agent: usize, st: Stamps, c: &Command) {
        self.agent(agent);
        for t in [st.sent, st.t1, st.t2, st.t3] {
            self.buf.extend_from_slice(&t.to_le_bytes());
        }
        self.buf.extend_from_slice(bytes_of(c));
    }

    /// The entries so far.
    #[must_use]
    pub fn len(&self) -> usize {
        self.count as usize
    }

    /// Whether no entry was added.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.count == 0
    }

    /// The batch's bytes, tagged with `key`.
    #[must_use]
    pub fn finish(mut self, key: &HostKey) -> Vec<u8> {
        self.buf[12..16].copy_from_slice(&self.count.to_le_bytes());
        let tag = key.tag(&self.buf);
        self.buf.extend_from_slice(&tag);
        self.buf
    }
}

/// What a receiver knows of the host a batch came on: its number, its
/// key and the agents it holds.
pub struct Origin<'a> {
    /// The host's number (from the key expression).
    pub host: u32,
    /// Its key.
    pub key: &'a HostKey,
    /// The agents it holds.
    pub agents: &'a [usize],
}

fn u32_at(b: &[u8], at: usize) -> u32 {
    let mut w = [0u8; 4];
    w.copy_from_slice(&b[at..at + 4]);
    u32::from_le_bytes(w)
}

fn u64_at(b: &[u8], at: usize) -> u64 {
    let mut w = [0u8; 8];
    w.copy_from_slice(&b[at..at + 8]);
    u64::from_le_bytes(w)
}

/// Equal in time independent of where they differ.
fn same(a: &[u8], b: &[u8]) -> bool {
    a.len() == b.len() && a.iter().zip(b).fold(0u8, |acc, (x, y)| acc | (x ^ y)) == 0
}

/// A checked batch: bridge A's stamp `t1` and each entry's agent id and bytes.
type Opened<'b> = (u64, Vec<(usize, &'b [u8])>);

/// Checks a batch's framing, host, tag and agents.
fn open<'b>(b: &'b [u8], kind: Kind, from: &Origin<'_>) -> Result<Opened<'b>, BatchError> {
    if b.len() < HEADER_LEN + TAG_LEN {
        return Err(BatchError::Truncated(b.len()));
    }
    if u32_at(b, 0) != MAGIC || u32_at(b, 4) != kind as u32 {
        return Err(BatchError::NotBatch(kind));
    }
    let (named, count) = (u32_at(b, 8), u32_at(b, 12));
    if count == 0 || count as usize > MAX_ENTRIES {
        return Err(BatchError::Count(count));
    }
    let want = HEADER_LEN + count as usize * kind.entry_len() + TAG_LEN;
    if b.len() != want {
        return Err(BatchError::Length { count, got: b.len(), want });
    }
    if named != from.host {
        return Err(BatchError::WrongHost { key: from.host, named });
    }
    let (body, tag) = b.split_at(b.len() - TAG_LEN);
    if !same(&from.key.tag(body), tag) {
        return Err(BatchError::Tag(from.host));
    }
    let mut entries = Vec::with_capacity(count as usize);
    for e in body[HEADER_LEN..].chunks_exact(kind.entry_len()) {
        let agent = u32_at(e, 0);
        if !from.agents.contains(&(agent as usize)) {
            return Err(BatchError::ForeignAgent { host: from.host, agent });
        }
        entries.push((agent as usize, &e[8..]));
    }
    Ok((u64_at(b, 16), entries))
}

/// A sensing batch: bridge A's send stamp `t1` [ns] and each agent's sample.
///
/// # Errors
/// The [`BatchError`] it breaks.
pub fn decode_sensing(b: &[u8], from: &Origin<'_>) -> Result<(u64, Vec<(usize, Sensing)>), BatchError> {
    let (t1, entries) = open(b, Kind::Sensing, from)?;
    // Each entry has exactly the message's size (checked by the length).
    let samples = entries.into_iter().filter_map(|(i, e)| Some((i, from_bytes::<Sensing>(e)?))).collect();
    Ok((t1, samples))
}

/// A command batch: each agent's command with its stamps.
///
/// # Errors
/// The [`BatchError`] it breaks.
pub fn decode_commands(b: &[u8], from: &Origin<'_>) -> Result<Vec<(usize, Stamps, Command)>, BatchError> {
    let (_, entries) = open(b, Kind::Commands, from)?;
    let one = |(i, e): (usize, &[u8])| {
        let st = Stamps { sent: u64_at(e, 0), t1: u64_at(e, 8), t2: u64_at(e, 16), t3: u64_at(e, 24) };
        Some((i, st, from_bytes::<Command>(&e[32..])?))
    };
    Ok(entries.into_iter().filter_map(one).collect())
}

#[cfg(test)]
#[path = "batch_tests.rs"]
mod tests;
