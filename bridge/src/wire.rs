//! What crosses the Zenoh link (docs/runtime.md §19):
//! the run's own `#[repr(C)]` messages, byte for byte as they sit in shared
//! memory, behind a small header of CLOCK_MONOTONIC stamps of the sending
//! bridge. Nothing is re-encoded, so a command's MAC (which covers its
//! bytes) is checked by the world exactly as for a local agent.
//!
//! | key (under `safeswarm/<run>/`) | direction | bytes |
//! |---|---|---|
//! | `s/host/<h>` | A → host h | a sensing batch ([`crate::batch`]): `t1`, then each agent's [`Sensing`] |
//! | `c/host/<h>` | host h → A | a command batch: each agent's `sent` ‖ `t1` ‖ `t2` ‖ `t3` ‖ [`Command`] |
//! | `t` | A → B | [`TruthHeader`] ‖ N × [`TruthEntry`] |
//! | `hello` | B asks A ([`Ask`]) | [`Hello`] (JSON), or a refusal (text) |
//! | `watch` | a monitor asks A | [`Hello`] without keys |
//! | `ping` / `pong` | B → A → B | `t` (the raw link floor) |
//! | `floor` | B → A | [`Floor`] (JSON) |
//!
//! `sent` is the world's publication stamp of the sensing sample (A's clock,
//! from inside it), `t1` when bridge A forwarded it (A's clock), `t2`
//! when bridge B received it and `t3` when bridge B forwarded the command
//! (B's clock): the four stamps of an NTP exchange (see [`crate::clock`]).

use safeswarm_wire::messages::{Command, Sensing, TruthEntry, TruthHeader};
use safeswarm_wire::plain::{bytes_of, bytes_of_slice, from_bytes};
use serde::{Deserialize, Serialize};

/// `n` stamps, then the rest.
fn split_stamps<const N: usize>(b: &[u8]) -> Option<([u64; N], &[u8])> {
    let (head, rest) = b.split_at_checked(8 * N)?;
    let mut out = [0u64; N];
    for (o, c) in out.iter_mut().zip(head.chunks_exact(8)) {
        *o = u64::from_le_bytes(c.try_into().ok()?);
    }
    Some((out, rest))
}

/// A sensing sample with bridge A's send stamp `t1` [ns].
#[must_use]
pub fn encode_sensing(t1: u64, s: &Sensing) -> Vec<u8> {
    let mut v = Vec::with_capacity(8 + size_of::<Sensing>());
    v.extend_from_slice(&t1.to_le_bytes());
    v.extend_from_slice(bytes_of(s));
    v
}

/// `(t1, sample)`, or `None` if the bytes are not one.
#[must_use]
pub fn decode_sensing(b: &[u8]) -> Option<(u64, Sensing)> {
    let ([t1], rest) = split_stamps::<1>(b)?;
    Some((t1, from_bytes(rest)?))
}

/// The NTP stamps of one command: `sent` and `t1` (A's clock) echoed, `t2`
/// and `t3` (B's clock) [ns]; all zero for a command that answers no
/// forwarded sample (a hello).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Stamps {
    /// The world published the sensing sample.
    pub sent: u64,
    /// Bridge A forwarded the sensing sample.
    pub t1: u64,
    /// Bridge B received it.
    pub t2: u64,
    /// Bridge B forwarded the command.
    pub t3: u64,
}

/// A command with its stamps.
#[must_use]
pub fn encode_command(st: Stamps, c: &Command) -> Vec<u8> {
    let mut v = Vec::with_capacity(32 + size_of::<Command>());
    for t in [st.sent, st.t1, st.t2, st.t3] {
        v.extend_from_slice(&t.to_le_bytes());
    }
    v.extend_from_slice(bytes_of(c));
    v
}

/// `(stamps, command)`, or `None` if the bytes are not one.
#[must_use]
pub fn decode_command(b: &[u8]) -> Option<(Stamps, Command)> {
    let ([sent, t1, t2, t3], rest) = split_stamps::<4>(b)?;
    Some((Stamps { sent, t1, t2, t3 }, from_bytes(rest)?))
}

/// A truth sample: its header, then its entries.
#[must_use]
pub fn encode_truth(h: &TruthHeader, entries: &[TruthEntry]) -> Vec<u8> {
    let mut v = Vec::with_capacity(size_of::<TruthHeader>() + std::mem::size_of_val(entries));
    v.extend_from_slice(bytes_of(h));
    v.extend_from_slice(bytes_of_slice(entries));
    v
}

/// `(header, entries)`, or `None` if the bytes are not a truth sample of
/// at most `capacity` entries.
#[must_use]
pub fn decode_truth(b: &[u8], capacity: usize) -> Option<(TruthHeader, Vec<TruthEntry>)> {
    let (head, rest) = b.split_at_checked(size_of::<TruthHeader>())?;
    let e = size_of::<TruthEntry>();
    if rest.len() % e != 0 || rest.len() / e > capacity {
        return None;
    }
    let entries = rest.chunks_exact(e).map(from_bytes).collect::<Option<Vec<_>>>()?;
    Some((from_bytes(head)?, entries))
}

/// Bridge A's answer to a joining bridge: the run's static data, the
/// scenario text (host B may not have the file) and the keys of the remote
/// agents (docs/runtime.md §19: what protects them).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq, Eq)]
pub struct Hello {
    /// The [`safeswarm_wire::messages::RunInfo`] bytes the world published.
    pub info: Vec<u8>,
    /// The scenario file's text.
    pub scenario: String,
    /// The agents that run on other hosts.
    pub remote: Vec<usize>,
    /// The keys of the agents the join asked for, as `(id, hex)` (none for
    /// a watcher).
    pub keys: Vec<(usize, String)>,
    /// The join's host number and batch key, hex ([`crate::batch`]; none
    /// for a watcher).
    #[serde(default)]
    pub host: Option<(u32, String)>,
}

/// What a joining bridge asks host A for (`hello`'s payload, JSON): its
/// agents, and a random nonce that names this join (the same join asking
/// again is answered again; another one is refused).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Ask {
    /// The agents to run on the joining host.
    pub ids: Vec<usize>,
    /// 128 random bits, hex.
    pub nonce: String,
}

/// The raw link floor bridge B measured before its agents started: `pings`
/// round trips of a stamp, no iceoryx2, no agent [µs].
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Floor {
    /// Round trips measured.
    pub pings: u64,
    /// Their round trip.
    pub round_trip: Figures,
}

/// Percentiles of a latency [µs], as they cross the link.
#[derive(Debug, Clone, Copy, Default, Serialize, Deserialize, PartialEq)]
pub struct Figures {
    /// Median.
    pub p50: f64,
    /// 90th percentile.
    pub p90: f64,
    /// 99th percentile.
    pub p99: f64,
    /// 99.9th percentile.
    pub p999: f64,
    /// Maximum.
    pub max: f64,
}

impl From<safeswarm_verify::Percentiles> for Figures {
    fn from(p: safeswarm_verify::Percentiles) -> Self {
        Self { p50: p.p50, p90: p.p90, p99: p.p99, p999: p.p999, max: p.max }
    }
}

/// 16 bytes as 32 hex digits.
#[must_use]
pub fn hex(b: &[u8]) -> String {
    b.iter().map(|x| format!("{x:02x}")).collect()
}

/// 32 hex digits as 16 bytes.
#[must_use]
pub fn unhex<const N: usize>(s: &str) -> Option<[u8; N]> {
    // Exactly 2N hex digits (from_str_radix alone would take a leading `+`).
    if s.len() != 2 * N || !s.bytes().all(|b| b.is_ascii_hexdigit()) {
        return None;
    }
    let mut out = [0u8; N];
    for (o, i) in out.iter_mut().zip((0..s.len()).step_by(2)) {
        *o = u8::from_str_radix(s.get(i..i + 2)?, 16).ok()?;
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::unhex;

    #[test]
    fn unhex_takes_exactly_hex_digits() {
        assert_eq!(unhex::<2>("0aFf"), Some([0x0a, 0xff]));
        for bad in ["+f+f", "0a f", "0aF", "0aFf0", "0x0a"] {
            assert_eq!(unhex::<2>(bad), None, "{bad}");
        }
    }

    use safeswarm_control::AgentState;

    use super::*;

    #[test]
    fn sensing_and_commands_round_trip_byte_for_byte() {
        let mut s = Sensing::new(7, 42, AgentState::default(), &[], None);
        s.mac = [3, 4];
        let (t1, back) = decode_sensing(&encode_sensing(99, &s)).expect("decodes");
        assert_eq!((t1, bytes_of(&back)), (99, bytes_of(&s)));
        let c = Command::empty(7, 42, safeswarm_wire::messages::CommandStatus::Ok);
        let st = Stamps { sent: 1, t1: 2, t2: 3, t3: 4 };
        let (st2, c2) = decode_command(&encode_command(st, &c)).expect("decodes");
        assert_eq!((st2, bytes_of(&c2)), (st, bytes_of(&c)));
        assert!(decode_command(&encode_sensing(1, &s)).is_none(), "a sensing sample is not a command");
        assert!(decode_sensing(&[0; 9]).is_none());
    }

    #[test]
    fn truth_round_trips_and_refuses_too_many_entries() {
        let h = TruthHeader { tick: 5, n_agents: 2, ..TruthHeader::default() };
        let e = vec![TruthEntry { misses: 3, ..TruthEntry::default() }; 2];
        let b = encode_truth(&h, &e);
        let (h2, e2) = decode_truth(&b, 2).expect("decodes");
        assert_eq!((h2.tick, e2), (5, e));
        assert!(decode_truth(&b, 1).is_none());
        assert!(decode_truth(&b[..b.len() - 1], 2).is_none());
    }

    #[test]
    fn keys_round_trip_through_hex() {
        let k: [u8; 16] = std::array::from_fn(|i| (i * 17) as u8);
        assert_eq!(unhex::<16>(&hex(&k)), Some(k));
        assert_eq!(unhex::<16>("zz"), None);
        assert_eq!(unhex::<2>("0g00"), None);
    }
}
