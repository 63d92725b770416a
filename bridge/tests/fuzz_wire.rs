//! Bounded fuzzing of what the bridge reads off the Zenoh link
//! (docs/runtime.md §4, §19): the binary decoders of `bridge/src/wire.rs`
//! (`decode_sensing`, `decode_command`, `decode_truth`, `unhex`), the
//! shared `safeswarm_wire::plain::from_bytes`, the JSON `Hello`, `Ask` and `Floor`, and host A's
//! `Claims::claim` of a join's payload, and the batches of `bridge/src/batch.rs`. Inputs are random bytes of random
//! lengths (some of exactly a message's length, so the readers behind the
//! decoders see arbitrary field values) and mutations of valid encodings:
//! truncate, extend, flip a bit, set a length-like word huge, splice in a
//! JSON token. No input may panic; a decoder accepts exactly the lengths it
//! documents; the files of `fixtures/fuzz/crashes/` are replayed.
//!
//! Deterministic (a fixed seed) so that CI sees the same inputs every run;
//! `PROPTEST_CASES=N` changes how many inputs each test tries.

use proptest::prelude::*;
use proptest::sample::{Index, select};
use proptest::test_runner::TestCaseError;
use safeswarm_bridge::batch::{self, HOST_KEY_LEN};
use safeswarm_bridge::claims::Claims;
use safeswarm_bridge::wire::{self, Ask, Figures, Floor, Hello, Stamps};
use safeswarm_control::{AgentState, Neighbor};
use safeswarm_fuzzing::fuzz;
use safeswarm_scenario::capacity::{MAX_AGENTS, MAX_NEIGHBORS};
use safeswarm_wire::auth::{Credential, Key, REMOTE_PID};
use safeswarm_wire::messages::{Command, CommandStatus, PATH_CAPACITY, RunInfo, Sensing, TruthEntry, TruthHeader};
use safeswarm_wire::plain;
use safeswarm_wire::run_info;

/// Inputs per test unless `PROPTEST_CASES` says otherwise.
const CASES: u32 = 20_000;

/// The truth capacities each truth sample is decoded with [entries].
const TRUTH_CAPACITIES: [usize; 4] = [0, 1, 3, MAX_AGENTS];

/// The remote agents of the claims under test.
const REMOTE: [usize; 3] = [1, 2, 5];

/// What a length-like word is set to.
const HUGE: &[u64] = &[
    u32::MAX as u64,
    u64::MAX,
    1 << 31,
    1 << 32,
    MAX_NEIGHBORS as u64 + 1,
    MAX_AGENTS as u64 + 1,
    PATH_CAPACITY as u64 + 1,
];

/// What is spliced into an encoding (aimed at its JSON).
const TOKENS: &[&str] = &[
    "-1",
    "18446744073709551616",
    "18446744073709551615",
    "1e999",
    "nan",
    "null",
    "\"",
    "\\u0000",
    "\\ud800",
    "[",
    "]",
    "{",
    "}",
    ",",
    ":",
    "\"ids\"",
    "\"nonce\"",
    "[[0,\"zz\"]]",
    "\u{00e9}",
];

/// One edit of a valid encoding; each `Index` is scaled to the bytes at hand.
#[derive(Debug, Clone)]
enum Edit {
    Truncate(Index),
    Extend(Vec<u8>),
    Flip(Index, u8),
    /// Set the aligned 4- or 8-byte word at an index to a huge value.
    Huge(Index, u64, bool),
    Splice(Index, &'static str),
}

fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        1 => any::<Index>().prop_map(Edit::Truncate),
        1 => proptest::collection::vec(any::<u8>(), 1..64).prop_map(Edit::Extend),
        3 => (any::<Index>(), 0u8..8).prop_map(|(i, b)| Edit::Flip(i, b)),
        2 => (any::<Index>(), select(HUGE), any::<bool>()).prop_map(|(i, v, w)| Edit::Huge(i, v, w)),
        2 => (any::<Index>(), select(TOKENS)).prop_map(|(i, t)| Edit::Splice(i, t)),
    ]
}

fn apply(mut b: Vec<u8>, e: &Edit) -> Vec<u8> {
    let at = |i: &Index, n: usize| i.index(n.max(1)).min(n);
    match e {
        Edit::Truncate(i) => b.truncate(at(i, b.len())),
        Edit::Extend(more) => b.extend_from_slice(more),
        Edit::Flip(i, bit) if !b.is_empty() => {
            let k = at(i, b.len() - 1);
            b[k] ^= 1 << bit;
        }
        Edit::Huge(i, v, wide) => {
            let w = if *wide { 8 } else { 4 };
            let k = at(i, b.len() / w) * w;
            if k + w <= b.len() {
                b[k..k + w].copy_from_slice(&v.to_le_bytes()[..w]);
            }
        }
        Edit::Splice(i, t) => {
            let k = at(i, b.len());
            b.splice(k..k, t.bytes());
        }
        Edit::Flip(..) => {}
    }
    b
}

fn key(n: u8) -> Key {
    Key::from_bytes(std::array::from_fn(|i| n.wrapping_mul(31).wrapping_add(i as u8)))
}

fn state(x: f64) -> AgentState {
    AgentState { p: [x, -x, 0.5].into(), q: [0.25, 0.0, -x].into() }
}

fn run_info() -> RunInfo {
    let path = b"/srv/safeswarm/scenarios/swap.toml";
    let mut bytes = [0u8; PATH_CAPACITY];
    bytes[..path.len()].copy_from_slice(path);
    RunInfo {
        hash: 0xfeed,
        world_pid: 4242,
        n_agents: 3,
        n_obstacles: 1,
        mode: 0,
        safety: 1,
        agents_override: 0,
        duration: f64::NAN,
        dt: 0.01,
        rate_hz: 100.0,
        delay_us: 0.0,
        jitter_us: 0.0,
        jitter: 0,
        path_len: path.len() as u32,
        seed: 7,
        path: bytes,
    }
}

fn ask_json(ids: &[usize], nonce: &str) -> Vec<u8> {
    serde_json::to_vec(&Ask { ids: ids.to_vec(), nonce: nonce.into() }).expect("json")
}

/// One valid encoding of every kind the link carries.
fn encodings() -> Vec<Vec<u8>> {
    let nb: Vec<Neighbor> = (0..3).map(|j| Neighbor { index: j + 1, state: state(f64::from(j)) }).collect();
    let mut s = Sensing::new(9, 0xfeed, state(1.0), &nb, Some(state(2.0)));
    key(1).seal_sensing(&mut s);
    let mut c = Command::from_pid(9, 0xfeed, CommandStatus::Ok, 4242);
    c.u = [0.5, -1.0, 0.0];
    key(1).seal(&mut c);
    let h = TruthHeader { tick: 9, n_agents: 3, ..TruthHeader::default() };
    let entries = [TruthEntry { misses: 2, ..TruthEntry::default() }; 3];
    let hello = Hello {
        info: plain::bytes_of(&run_info()).to_vec(),
        scenario: "[system]\nagents = 3\n".into(),
        remote: REMOTE.to_vec(),
        keys: vec![(1, wire::hex(key(1).bytes())), (5, wire::hex(key(5).bytes()))],
        host: Some((0, wire::hex(&[7; HOST_KEY_LEN]))),
    };
    let mut sb = batch::Writer::new(batch::Kind::Sensing, 0, 77, 1);
    sb.sensing(5, &s);
    let mut cb = batch::Writer::new(batch::Kind::Commands, 0, 0, 2);
    cb.command(1, Stamps { sent: 1, t1: 2, t2: 3, t3: 4 }, &c);
    cb.command(5, Stamps::default(), &c);
    let floor = Floor { pings: 100, round_trip: Figures { p50: 40.0, p90: 55.0, p99: 80.0, p999: 95.0, max: 120.0 } };
    vec![
        wire::encode_sensing(77, &s),
        wire::encode_command(Stamps { sent: 1, t1: 2, t2: 3, t3: 4 }, &c),
        wire::encode_truth(&h, &entries),
        plain::bytes_of(&run_info()).to_vec(),
        serde_json::to_vec(&hello).expect("json"),
        ask_json(&[1, 5], &"a".repeat(32)),
        serde_json::to_vec(&floor).expect("json"),
        wire::hex(key(2).bytes()).into_bytes(),
        sb.finish(&host_key()),
        cb.finish(&host_key()),
    ]
}

/// Host 0's batch key in these tests.
fn host_key() -> batch::HostKey {
    batch::HostKey::new(&[7; HOST_KEY_LEN])
}

/// The batch decoders as host 0 holding `REMOTE`: an accepted batch has
/// exactly the length its header counts.
fn check_batch(b: &[u8]) -> Result<bool, TestCaseError> {
    let key = host_key();
    let from = batch::Origin { host: 0, key: &key, agents: &REMOTE };
    let len = |n: usize, e: usize| batch::HEADER_LEN + n * e + batch::TAG_LEN;
    if let Ok((_, v)) = batch::decode_sensing(b, &from) {
        prop_assert_eq!(b.len(), len(v.len(), batch::SENSING_ENTRY_LEN));
        return Ok(true);
    }
    if let Ok(v) = batch::decode_commands(b, &from) {
        prop_assert_eq!(b.len(), len(v.len(), batch::COMMAND_ENTRY_LEN));
        return Ok(true);
    }
    Ok(false)
}

/// The lengths a decoder accepts exactly, ± a few bytes.
fn exact_lengths() -> Vec<usize> {
    let (h, e) = (size_of::<TruthHeader>(), size_of::<TruthEntry>());
    let exact = [
        8 + size_of::<Sensing>(),
        32 + size_of::<Command>(),
        h,
        h + e,
        h + 3 * e,
        h + 4 * e,
        size_of::<RunInfo>(),
        size_of::<Sensing>(),
        size_of::<Command>(),
        32,
    ];
    exact.iter().flat_map(|&n| [n.saturating_sub(1), n, n + 1]).collect()
}

/// Random bytes: of a random length up to past the largest message, or of
/// (about) a message's exact length.
fn random_bytes() -> impl Strategy<Value = Vec<u8>> {
    let longest = 8 + size_of::<Sensing>() + 64;
    prop_oneof![
        1 => proptest::collection::vec(any::<u8>(), 0..longest),
        1 => select(exact_lengths()).prop_flat_map(|n| proptest::collection::vec(any::<u8>(), n)),
    ]
}

/// One to three edits of one of the valid encodings.
fn mutated() -> impl Strategy<Value = Vec<u8>> {
    let bases = encodings();
    (0..bases.len(), proptest::collection::vec(edit(), 1..4))
        .prop_map(move |(k, es)| es.iter().fold(bases[k].clone(), apply))
}

/// A decoded sensing sample goes through what the agent does with it
/// before and while checking its seal.
fn use_sensing(s: &Sensing) -> Result<(), TestCaseError> {
    prop_assert!(s.neighbors().count() <= MAX_NEIGHBORS);
    let _ = s.leader();
    let mut copy = Sensing::new(0, 0, AgentState::default(), &[], None);
    s.copy_in_use(&mut copy);
    prop_assert_eq!(key(1).sealed_sensing(&copy), key(1).sealed_sensing(s));
    Ok(())
}

fn check_sensing(b: &[u8]) -> Result<bool, TestCaseError> {
    let got = wire::decode_sensing(b);
    prop_assert_eq!(got.is_some(), b.len() == 8 + size_of::<Sensing>());
    if let Some((_, s)) = got {
        use_sensing(&s)?;
    }
    Ok(got.is_some())
}

fn check_command(b: &[u8]) -> Result<bool, TestCaseError> {
    let got = wire::decode_command(b);
    prop_assert_eq!(got.is_some(), b.len() == 32 + size_of::<Command>());
    if let Some((_, c)) = got {
        let _ = (c.u(), c.is_finite(), CommandStatus::from_wire(c.status));
        let _ = Credential { pid: REMOTE_PID, key: key(1) }.check(&c);
    }
    Ok(got.is_some())
}

fn check_truth(b: &[u8]) -> Result<bool, TestCaseError> {
    let (h, e) = (size_of::<TruthHeader>(), size_of::<TruthEntry>());
    let mut any = false;
    for cap in TRUTH_CAPACITIES {
        let got = wire::decode_truth(b, cap);
        let fits = b.len() >= h && (b.len() - h).is_multiple_of(e) && (b.len() - h) / e <= cap;
        prop_assert_eq!(got.is_some(), fits, "capacity {}", cap);
        if let Some((_, entries)) = got {
            prop_assert!(entries.len() <= cap);
            any = true;
        }
    }
    Ok(any)
}

/// What a joining bridge or a watcher does with host A's static data.
fn use_run_info(info: &RunInfo) -> Result<(), TestCaseError> {
    if let Some(p) = info.path() {
        prop_assert!(p.len() == info.path_len as usize && p.len() <= PATH_CAPACITY);
    }
    let _ = (run_info::overrides(info), run_info::injection(info), run_info::safety_on(info));
    Ok(())
}

fn check_plain(b: &[u8]) -> Result<bool, TestCaseError> {
    let info = plain::from_bytes::<RunInfo>(b);
    prop_assert_eq!(info.is_some(), b.len() == size_of::<RunInfo>());
    if let Some(info) = &info {
        use_run_info(info)?;
    }
    if let Some(s) = plain::from_bytes::<Sensing>(b) {
        use_sensing(&s)?;
    }
    let others = [
        plain::from_bytes::<Command>(b).is_some(),
        plain::from_bytes::<TruthHeader>(b).is_some(),
        plain::from_bytes::<TruthEntry>(b).is_some(),
    ];
    Ok(info.is_some() || others.contains(&true))
}

/// `unhex` accepts exactly the strings of that many hex digits, back to
/// the same digits.
fn check_unhex(b: &[u8]) -> Result<bool, TestCaseError> {
    let s = String::from_utf8_lossy(b);
    let got = wire::unhex::<16>(&s);
    if got.is_some() {
        prop_assert_eq!(s.len(), 32);
        prop_assert!(s.bytes().all(|c| c.is_ascii_hexdigit()), "{s:?} is not all hex digits");
    }
    if s.len() == 32 && s.bytes().all(|c| c.is_ascii_hexdigit()) {
        prop_assert_eq!(got.map(|k| wire::hex(&k)), Some(s.to_ascii_lowercase()));
    }
    let _ = wire::unhex::<2>(&s);
    Ok(got.is_some())
}

fn check_json(b: &[u8]) -> Result<bool, TestCaseError> {
    let hello = serde_json::from_slice::<Hello>(b).ok();
    if let Some(h) = &hello {
        if let Some(info) = plain::from_bytes::<RunInfo>(&h.info) {
            use_run_info(&info)?;
        }
        for (_, k) in &h.keys {
            let _ = wire::unhex::<16>(k);
        }
    }
    let ask = serde_json::from_slice::<Ask>(b).is_ok();
    let floor = serde_json::from_slice::<Floor>(b).is_ok();
    Ok(hello.is_some() || ask || floor)
}

/// Host A's claims of a fresh run: a claim is granted exactly the ids it
/// asked for, all remote, and asking again with the same bytes is answered
/// the same way.
fn check_claim(b: &[u8]) -> Result<&'static str, TestCaseError> {
    let keys: Vec<Key> = REMOTE.iter().map(|&i| key(i as u8)).collect();
    let mut claims = Claims::new(&REMOTE, &keys);
    let first = claims.claim(b);
    let again = claims.claim(b);
    let seen = |c: &safeswarm_bridge::claims::Claimed| (c.keys.len(), c.host, c.host_key);
    prop_assert_eq!(&first.as_ref().map(seen), &again.as_ref().map(seen));
    let Ok(got) = first else { return Ok("refused") };
    let ask: Ask = serde_json::from_slice(b).map_err(|e| TestCaseError::fail(format!("granted a non-ask: {e}")))?;
    prop_assert_eq!(got.keys.iter().map(|(i, _)| *i).collect::<Vec<_>>(), ask.ids);
    for (i, k) in &got.keys {
        prop_assert!(REMOTE.contains(i));
        prop_assert_eq!(*k, key(*i as u8));
    }
    Ok("granted")
}

/// Every decoder on `b`; the class is the first that accepted it.
fn check_all(b: &[u8]) -> Result<&'static str, TestCaseError> {
    let results = [
        ("sensing", check_sensing(b)?),
        ("command", check_command(b)?),
        ("truth", check_truth(b)?),
        ("plain", check_plain(b)?),
        ("json", check_json(b)?),
        ("hex", check_unhex(b)?),
        ("batch", check_batch(b)?),
    ];
    check_claim(b)?;
    Ok(results.iter().find(|(_, ok)| *ok).map_or("refused by all", |(n, _)| n))
}

#[test]
fn valid_encodings_are_accepted() {
    let accepted: Vec<&str> = encodings().iter().map(|b| check_all(b).expect("a valid encoding")).collect();
    assert_eq!(accepted, ["sensing", "command", "truth", "plain", "json", "json", "json", "hex", "batch", "batch"]);
    let mut claims = Claims::new(&REMOTE, &REMOTE.map(|i| key(i as u8)));
    assert!(claims.claim(&encodings()[5]).is_ok(), "the valid ask is granted");
}

#[test]
fn fuzz_wire_random_bytes() {
    fuzz("wire, random bytes", CASES, random_bytes(), |b| check_all(&b));
}

#[test]
fn fuzz_wire_mutations() {
    fuzz("wire, mutations of valid encodings", CASES, mutated(), |b| check_all(&b));
}

#[test]
fn fuzz_claims_mutations_of_asks() {
    let asks = [
        ask_json(&[1], &"f".repeat(32)),
        ask_json(&[2, 5], "0123456789abcdefABCDEF0123456789"),
        ask_json(&[usize::MAX], &"a".repeat(32)),
    ];
    let strategy = (0..asks.len(), proptest::collection::vec(edit(), 1..4))
        .prop_map(move |(k, es)| es.iter().fold(asks[k].clone(), apply));
    fuzz("claims, mutations of asks", CASES, strategy, |b| check_claim(&b));
}

#[test]
fn crash_fixtures_are_replayed_through_every_decoder() {
    for (path, b) in safeswarm_fuzzing::crash_fixtures(env!("CARGO_MANIFEST_DIR")) {
        check_all(&b).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    }
}
