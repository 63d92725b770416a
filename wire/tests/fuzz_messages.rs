//! Bounded fuzzing of the readers of the run's `#[repr(C)]` messages
//! (docs/runtime.md §4) that see a sample before, or while, its MAC is
//! checked: the seals of `Command` and `Sensing` (`Key::seal`,
//! `Credential::check`, `Key::seal_sensing`, `Key::sealed_sensing`) and the
//! readers of counts and lengths in a sample (`Sensing::neighbors`,
//! `leader`, `copy_in_use`, `set_in_use`, `RunInfo::path`, the `from_wire`
//! enumerations, `run_info::overrides` and `injection`). Every field takes
//! arbitrary values (the counts biased to huge and to the capacity's edge).
//! A sealed message is accepted, any bit flipped in what its MAC covers gets
//! it rejected, nothing panics or reads past a capacity, and the files of
//! `fixtures/fuzz/crashes/` are replayed.
//!
//! Deterministic (a fixed seed) so that CI sees the same inputs every run;
//! `PROPTEST_CASES=N` changes how many inputs each test tries.

use proptest::prelude::*;
use proptest::sample::select;
use proptest::test_runner::TestCaseError;
use safeswarm_control::{AgentState, Neighbor};
use safeswarm_fuzzing::fuzz;
use safeswarm_scenario::capacity::MAX_NEIGHBORS;
use safeswarm_wire::auth::{Credential, Forgery, Key, REMOTE_PID};
use safeswarm_wire::messages::{
    Body, Command, CommandStatus, JitterKind, Mode, PATH_CAPACITY, RunInfo, Sensed, Sensing, SensingKind, TruthKind,
};
use safeswarm_wire::run_info;

/// Inputs per test unless `PROPTEST_CASES` says otherwise.
const CASES: u32 = 20_000;

/// 64-bit words of a `Command` in declaration order: 5 `u64`, 4 `u32`, 16
/// `f64`, then the 2 of the MAC.
const COMMAND_WORDS: usize = 27;
/// Of them, the ones before the MAC (what it covers).
const COMMAND_COVERED: usize = 25;

/// Words of a `Sensing` before `neighbors`: 3 `u64`, 4 `u32`, 12 `f64`.
const SENSING_HEAD_WORDS: usize = 19;
/// Words of one sensed entry: 2 `u32`, 6 `f64`.
const SENSED_WORDS: usize = 8;

/// Counts a sample may carry: the capacity's edge and huge.
const COUNTS: &[u32] = &[
    0,
    1,
    MAX_NEIGHBORS as u32 - 1,
    MAX_NEIGHBORS as u32,
    MAX_NEIGHBORS as u32 + 1,
    PATH_CAPACITY as u32,
    PATH_CAPACITY as u32 + 1,
    1 << 31,
    u32::MAX,
];

fn count() -> impl Strategy<Value = u32> {
    prop_oneof![select(COUNTS), any::<u32>()]
}

fn body(w: &mut impl Iterator<Item = u64>) -> Body {
    let mut f = || f64::from_bits(w.next().unwrap_or(0));
    Body { p: [f(), f(), f()], q: [f(), f(), f()] }
}

/// A `Command` of the words `w` (arbitrary bits; zero when `w` runs out).
fn command_of(w: &mut impl Iterator<Item = u64>) -> Command {
    let mut n = || w.next().unwrap_or(0);
    let mut c = Command::from_pid(n(), n(), CommandStatus::Ok, 0);
    (c.received_ns, c.sent_ns, c.compute_ns) = (n(), n(), n());
    (c.status, c.active, c.pid, c.lost_links) = (n() as u32, n() as u32, n() as u32, n() as u32);
    let mut f = || f64::from_bits(n());
    c.u = [f(), f(), f()];
    c.u_nominal = [f(), f(), f()];
    c.delta = [f(), f(), f()];
    (c.barrier, c.a) = (f(), f());
    c.b = [f(), f(), f()];
    (c.c, c.h0) = (f(), f());
    c.mac = [n(), n()];
    c
}

/// A `Sensing` of the words `w`, with its count `n_neighbors`.
fn sensing_of(w: &mut impl Iterator<Item = u64>, n_neighbors: u32) -> Sensing {
    let mut s = Sensing::new(0, 0, AgentState::default(), &[], None);
    (s.tick, s.hash, s.sent_ns) = (w.next().unwrap_or(0), w.next().unwrap_or(0), w.next().unwrap_or(0));
    let mut n = || w.next().unwrap_or(0) as u32;
    (s.kind, s.n_neighbors, s.has_leader, s.reserved) = (n(), n_neighbors, n() & 1, n() & 3);
    (s.own, s.leader) = (body(w), body(w));
    for e in &mut s.neighbors {
        let word = w.next().unwrap_or(0);
        *e = Sensed { index: word as u32, reserved: (word >> 32) as u32, body: body(w) };
    }
    s.mac = [w.next().unwrap_or(0), w.next().unwrap_or(0)];
    s
}

/// Flips bit `bit` of 64-bit word `word` of `c` (a `u32` word: bit mod 32).
fn flip_command(c: &mut Command, word: usize, bit: u32) {
    let (m64, m32) = (1u64 << (bit % 64), 1u32 << (bit % 32));
    let f = |x: &mut f64| *x = f64::from_bits(x.to_bits() ^ m64);
    match word {
        0 => c.tick ^= m64,
        1 => c.hash ^= m64,
        2 => c.received_ns ^= m64,
        3 => c.sent_ns ^= m64,
        4 => c.compute_ns ^= m64,
        5 => c.status ^= m32,
        6 => c.active ^= m32,
        7 => c.pid ^= m32,
        8 => c.lost_links ^= m32,
        9..=11 => f(&mut c.u[word - 9]),
        12..=14 => f(&mut c.u_nominal[word - 12]),
        15..=17 => f(&mut c.delta[word - 15]),
        18 => f(&mut c.barrier),
        19 => f(&mut c.a),
        20..=22 => f(&mut c.b[word - 20]),
        23 => f(&mut c.c),
        24 => f(&mut c.h0),
        _ => c.mac[word - 25] ^= m64,
    }
}

fn flip_body(b: &mut Body, k: usize, m: u64) {
    let x = if k < 3 { &mut b.p[k] } else { &mut b.q[k - 3] };
    *x = f64::from_bits(x.to_bits() ^ m);
}

/// Flips bit `bit` of word `word` of `s`: the head, then each sensed entry,
/// then the MAC (`SENSING_HEAD_WORDS + MAX_NEIGHBORS * SENSED_WORDS` and on).
fn flip_sensing(s: &mut Sensing, word: usize, bit: u32) {
    let (m64, m32) = (1u64 << (bit % 64), 1u32 << (bit % 32));
    let entries = SENSING_HEAD_WORDS + MAX_NEIGHBORS * SENSED_WORDS;
    match word {
        0 => s.tick ^= m64,
        1 => s.hash ^= m64,
        2 => s.sent_ns ^= m64,
        3 => s.kind ^= m32,
        4 => s.n_neighbors ^= m32,
        5 => s.has_leader ^= m32,
        6 => s.reserved ^= m32,
        7..=12 => flip_body(&mut s.own, word - 7, m64),
        13..=18 => flip_body(&mut s.leader, word - 13, m64),
        w if w < entries => {
            let (e, k) = ((w - SENSING_HEAD_WORDS) / SENSED_WORDS, (w - SENSING_HEAD_WORDS) % SENSED_WORDS);
            let n = &mut s.neighbors[e];
            match k {
                0 => n.index ^= m32,
                1 => n.reserved ^= m32,
                _ => flip_body(&mut n.body, k - 2, m64),
            }
        }
        w => s.mac[(w - entries) % 2] ^= m64,
    }
}

/// A command of arbitrary fields sealed with `key` passes its credential
/// (by pid and remote); with bit `bit` of word `word` flipped it is refused.
fn check_command_seal(words: &[u64], key: [u8; 16], word: usize, bit: u32) -> Result<&'static str, TestCaseError> {
    let k = Key::from_bytes(key);
    let mut c = command_of(&mut words.iter().copied());
    k.seal(&mut c);
    let (local, remote) = (Credential { pid: c.pid, key: k }, Credential { pid: REMOTE_PID, key: k });
    prop_assert_eq!(local.check(&c), Ok(()));
    prop_assert_eq!(remote.check(&c), Ok(()));
    let mut other = key;
    other[bit as usize % 16] ^= 1;
    prop_assert_eq!(Credential { pid: REMOTE_PID, key: Key::from_bytes(other) }.check(&c), Err(Forgery::Mac));
    let mut bad = c;
    flip_command(&mut bad, word, bit);
    prop_assert_eq!(remote.check(&bad), Err(Forgery::Mac), "word {} bit {}", word, bit);
    let pid_flipped = word == 7 && local.pid != REMOTE_PID;
    prop_assert!(local.check(&bad).is_err());
    Ok(if pid_flipped {
        "pid flipped"
    } else if word < COMMAND_COVERED {
        "field flipped"
    } else {
        "mac flipped"
    })
}

/// Whether word `word` of a sensing sample with `n` entries in use is
/// covered by its MAC.
fn sensing_covered(word: usize, n: u32) -> bool {
    let used = (n as usize).min(MAX_NEIGHBORS);
    word < SENSING_HEAD_WORDS + used * SENSED_WORDS || word >= SENSING_HEAD_WORDS + MAX_NEIGHBORS * SENSED_WORDS
}

/// A sample of arbitrary fields and count sealed with `key` verifies, and
/// so does its `copy_in_use`; a flipped bit is refused exactly when the
/// MAC covers it.
fn check_sensing_seal(
    words: &[u64],
    n: u32,
    key: [u8; 16],
    word: usize,
    bit: u32,
) -> Result<&'static str, TestCaseError> {
    let k = Key::from_bytes(key);
    let mut s = sensing_of(&mut words.iter().copied(), n);
    k.seal_sensing(&mut s);
    prop_assert!(k.sealed_sensing(&s));
    let mut copy = sensing_of(&mut std::iter::repeat(7), 0);
    s.copy_in_use(&mut copy);
    prop_assert!(k.sealed_sensing(&copy), "a copy of what is in use keeps the seal");
    let mut bad = s;
    flip_sensing(&mut bad, word, bit);
    let covered = sensing_covered(word, n);
    prop_assert_eq!(k.sealed_sensing(&bad), !covered, "word {} bit {} of a sample of {} entries", word, bit, n);
    Ok(if covered { "covered, refused" } else { "unused slot, accepted" })
}

/// The entries are equal bit for bit (a NaN equals itself).
fn same(a: &[Sensed], b: &[Sensed]) -> bool {
    let bits = |e: &Sensed| (e.index, e.reserved, e.body.p.map(f64::to_bits), e.body.q.map(f64::to_bits));
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| bits(x) == bits(y))
}

/// The readers of a count clamp it to the capacity; `copy_in_use` copies
/// the clamped slots and the count as sent, and leaves the rest of `dst`.
fn check_counts(words: &[u64], n: u32, has_leader: u32) -> Result<&'static str, TestCaseError> {
    let mut s = sensing_of(&mut words.iter().copied(), n);
    s.has_leader = has_leader;
    let used = (n as usize).min(MAX_NEIGHBORS);
    prop_assert_eq!(s.neighbors().count(), used);
    prop_assert_eq!(s.leader().is_some(), has_leader != 0);
    let _ = (SensingKind::from_wire(s.kind), s.own.is_finite());
    let before = sensing_of(&mut words.iter().rev().copied(), 0);
    let mut dst = before;
    s.copy_in_use(&mut dst);
    prop_assert_eq!(dst.n_neighbors, n);
    prop_assert!(same(&dst.neighbors[..used], &s.neighbors[..used]), "the slots in use are copied");
    prop_assert!(same(&dst.neighbors[used..], &before.neighbors[used..]), "the other slots are left");
    let _ = Key::from_bytes([0; 16]).sealed_sensing(&s);
    Ok(if used < n as usize { "count past the capacity" } else { "count within" })
}

/// `set_in_use` of any number of neighbours keeps at most the capacity.
fn check_set_in_use(len: usize, seed: u64) -> Result<&'static str, TestCaseError> {
    let st = AgentState { p: [f64::from_bits(seed), 0.0, 1.0].into(), q: [0.0; 3].into() };
    let nb: Vec<Neighbor> = (0..len).map(|j| Neighbor { index: j as u32, state: st }).collect();
    let mut s = sensing_of(&mut std::iter::repeat(seed), u32::MAX);
    s.set_in_use(seed, seed, st, &nb, (seed & 1 == 1).then_some(st));
    prop_assert_eq!(s.n_neighbors as usize, len.min(MAX_NEIGHBORS));
    prop_assert_eq!(s.neighbors().count(), len.min(MAX_NEIGHBORS));
    Ok(if len > MAX_NEIGHBORS { "more than the capacity" } else { "within" })
}

/// A run's static data of arbitrary fields: its path is read within its
/// capacity, and the readers of its other words never panic.
fn check_run_info(words: &[u64], path: &[u8], path_len: u32) -> Result<&'static str, TestCaseError> {
    let mut w = words.iter().copied().chain(std::iter::repeat(0));
    let mut n = || w.next().unwrap_or(0);
    let mut bytes = [0u8; PATH_CAPACITY];
    for (b, p) in bytes.iter_mut().zip(path) {
        *b = *p;
    }
    let info = RunInfo {
        hash: n(),
        world_pid: n() as u32,
        n_agents: n() as u32,
        n_obstacles: n() as u32,
        mode: n() as u32,
        safety: n() as u32,
        agents_override: n() as u32,
        duration: f64::from_bits(n()),
        dt: f64::from_bits(n()),
        rate_hz: f64::from_bits(n()),
        delay_us: f64::from_bits(n()),
        jitter_us: f64::from_bits(n()),
        jitter: n() as u32,
        path_len,
        seed: n(),
        path: bytes,
    };
    let p = info.path();
    if let Some(p) = p {
        prop_assert!(p.len() == path_len as usize && p.len() <= PATH_CAPACITY);
    }
    prop_assert!(p.is_none() || (path_len as usize) <= PATH_CAPACITY);
    let _ = (run_info::overrides(&info), run_info::injection(&info), run_info::safety_on(&info));
    let _ = (Mode::from_wire(info.mode), JitterKind::from_wire(info.jitter), TruthKind::from_wire(info.mode));
    Ok(if p.is_some() { "path read" } else { "path refused" })
}

fn words(n: usize) -> impl Strategy<Value = Vec<u64>> {
    proptest::collection::vec(any::<u64>(), n)
}

/// Words of a whole sample.
const SENSING_WORDS: usize = SENSING_HEAD_WORDS + MAX_NEIGHBORS * SENSED_WORDS + 2;

#[test]
fn fuzz_command_seal() {
    let s = (words(COMMAND_WORDS), any::<[u8; 16]>(), 0..COMMAND_WORDS, 0u32..64);
    fuzz("command seal", CASES, s, |(w, k, word, bit)| check_command_seal(&w, k, word, bit));
}

#[test]
fn fuzz_sensing_seal() {
    let s = (words(SENSING_WORDS), count(), any::<[u8; 16]>(), 0..SENSING_WORDS, 0u32..64);
    fuzz("sensing seal", CASES, s, |(w, n, k, word, bit)| check_sensing_seal(&w, n, k, word, bit));
}

#[test]
fn fuzz_sensing_counts() {
    let s = (words(SENSING_WORDS), count(), prop_oneof![Just(0u32), Just(1), any::<u32>()]);
    fuzz("sensing counts", CASES, s, |(w, n, l)| check_counts(&w, n, l));
}

#[test]
fn fuzz_set_in_use() {
    fuzz("set_in_use", CASES, (0..3 * MAX_NEIGHBORS, any::<u64>()), |(len, seed)| check_set_in_use(len, seed));
}

#[test]
fn fuzz_run_info() {
    let path = proptest::collection::vec(any::<u8>(), 0..PATH_CAPACITY + 8);
    let len = prop_oneof![select(COUNTS), 0..PATH_CAPACITY as u32 + 2];
    fuzz("run info", CASES, (words(16), path, len), |(w, p, n)| check_run_info(&w, &p, n));
}

/// A fixture's bytes as little-endian words (the last one zero-padded).
fn words_of(b: &[u8]) -> Vec<u64> {
    b.chunks(8)
        .map(|c| {
            let mut w = [0u8; 8];
            w[..c.len()].copy_from_slice(c);
            u64::from_le_bytes(w)
        })
        .collect()
}

/// Each fixture is a stream of words: the first picks the count, the word
/// and the bit; the rest fill the message's fields.
fn replay(b: &[u8]) -> Result<(), TestCaseError> {
    let w = words_of(b);
    let head = w.first().copied().unwrap_or(0);
    let (n, word, bit) = (head as u32, (head >> 32) as usize, (head >> 56) as u32 % 64);
    let rest = w.get(1..).unwrap_or(&[]);
    check_command_seal(rest, [head as u8; 16], word % COMMAND_WORDS, bit)?;
    check_sensing_seal(rest, n, [head as u8; 16], word % SENSING_WORDS, bit)?;
    check_counts(rest, n, (head >> 40) as u32)?;
    check_set_in_use(n as usize % (4 * MAX_NEIGHBORS), head)?;
    check_run_info(rest, b, n)?;
    Ok(())
}

#[test]
fn crash_fixtures_are_replayed() {
    for (path, b) in safeswarm_fuzzing::crash_fixtures(env!("CARGO_MANIFEST_DIR")) {
        replay(&b).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    }
}
