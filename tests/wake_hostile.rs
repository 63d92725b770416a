//! End-to-end tests of a hostile wake segment (`--wake futex`,
//! docs/runtime.md §18 "What is checked in the segment"): while a real-time
//! run goes on, this test process (a process of the same user, as an
//! attacker would be) truncates the segment, writes random bytes over all
//! of it again and again (waking every word too), or sets the word where
//! the first layout kept its unsealed stop. In every case the world ends
//! by itself, writes its summary, the run stays safe and every agent runs
//! to the end: exit 0, no fault, no safety violation, every tick.

mod common;

use std::fs::{File, OpenOptions};
use std::os::unix::fs::FileExt;
use std::path::{Path, PathBuf};
use std::process::Stdio;
use std::time::{Duration, Instant};

use common::{Killed, Scratch, leftovers, processes_of, run_name, scenario, wait_for, world};
use serde_json::Value;

/// Wall time of each attacked run [s] (real time at the scenario's 1 kHz).
const DURATION: &str = "3";
/// Ticks such a run makes: 3 s at 1 kHz, and tick 0.
const TICKS: u64 = 3001;
/// Longest wait for the world to make the segment (it starts the agents
/// and waits for every hello first) [s].
const SEGMENT_TIMEOUT: Duration = Duration::from_secs(30);
/// Longest wait for the attacked run to end [s].
const END_TIMEOUT: Duration = Duration::from_secs(60);
/// Where the first layout kept its unsealed stop word [bytes from the start].
const OLD_STOP_OFFSET: u64 = 320;

/// The segment's size in this layout for the swap's agents (1 216 bytes of
/// words, then a 4 160-byte slot per agent), and where its layout words are
/// [bytes].
const LEN: usize = 1216 + AGENTS as usize * 4160;
const AGENTS_AT: usize = 8;
const SPLIT_AT: usize = 12;
/// Where wave 0's tick word is (its own 64-byte line after the header).
const TICK_AT: usize = 64;
/// The tick the attack waits for, so it hits a run whose agents sleep on
/// the segment (0.7 s into the 1 kHz run).
const ATTACK_TICK: u64 = 700;
/// The layout's magic.
const MAGIC: &[u8; 8] = b"SSWWAKE6";
/// The swap scenario's agents.
const AGENTS: u32 = 8;

/// How an attacked run ended.
struct Ended {
    /// The world's exit code (None: a signal ended it).
    code: Option<i32>,
    /// The signal that ended it, if one did.
    signal: Option<i32>,
    /// The summary (Null: none written).
    summary: Value,
    /// The world's stderr.
    stderr: String,
}

/// A real-time `--wake futex` swap run under `name` whose segment, once it
/// exists and its tick word has reached [`ATTACK_TICK`], `attack` is given,
/// then again every few milliseconds while `again` says so, until the world
/// ends.
fn attacked(name: &str, dir: &Scratch, again: bool, attack: fn(&Path)) -> Ended {
    attacked_after(name, dir, again, attack, |_| {})
}

/// [`attacked`], with `before` called with the segment's path once the
/// world has started its first agent (its namespace is set up, stale files
/// removed) and so before it makes the segment, at its first tick.
fn attacked_after(name: &str, dir: &Scratch, again: bool, attack: fn(&Path), before: fn(&Path)) -> Ended {
    let (sum, err) = (dir.path("summary.json"), dir.path("stderr.txt"));
    let stderr = File::create(&err).expect("stderr file");
    let mut w = Killed(
        world()
            .arg("run")
            .arg(scenario("swap.toml"))
            .args(["--run-name", name, "--mode", "realtime", "--duration", DURATION, "--wake", "futex"])
            .arg("--summary")
            .arg(&sum)
            .stdout(Stdio::null())
            .stderr(stderr)
            .spawn()
            .expect("world starts"),
    );
    let segment = segment(name);
    assert!(wait_for(SEGMENT_TIMEOUT, || processes_of(name).iter().any(|&p| p != w.0.id())), "no agent started");
    before(&segment);
    assert!(wait_for(SEGMENT_TIMEOUT, || segment.exists()), "the world never made {}", segment.display());
    let at_tick = || tick_word(&segment).is_some_and(|g| g >= safeswarm_wire::wake::generation_of(ATTACK_TICK));
    let ready = wait_for(END_TIMEOUT, || at_tick() || matches!(w.0.try_wait(), Ok(Some(_))));
    assert!(ready, "the run neither reached tick {ATTACK_TICK} nor ended");
    attack(&segment);
    let start = Instant::now();
    let status = loop {
        if let Some(s) = w.0.try_wait().expect("the world's status") {
            break s;
        }
        assert!(start.elapsed() < END_TIMEOUT, "the attacked run never ended");
        if again {
            attack(&segment);
        }
        // The attack's cadence (not a wait for a condition): every 3 ms.
        std::thread::sleep(Duration::from_millis(3));
    };
    use std::os::unix::process::ExitStatusExt;
    let summary = std::fs::read_to_string(&sum).ok().and_then(|t| serde_json::from_str(&t).ok()).unwrap_or(Value::Null);
    Ended {
        code: status.code(),
        signal: status.signal(),
        summary,
        stderr: std::fs::read_to_string(&err).unwrap_or_default(),
    }
}

/// Wave 0's tick word (the generation of the tick it started: tick + 1).
fn tick_word(segment: &Path) -> Option<u32> {
    let bytes = std::fs::read(segment).ok()?;
    Some(u32::from_le_bytes(bytes.get(TICK_AT..TICK_AT + 4)?.try_into().ok()?))
}

/// The run's wake segment.
fn segment(name: &str) -> PathBuf {
    safeswarm_wire::wake::path(&safeswarm_wire::RunName::new(name).expect("a run name"))
}

/// The attacked run ended by itself, with its summary, safe, every agent
/// to the end; nothing of it is left.
fn assert_survived(name: &str, e: &Ended) {
    assert_eq!((e.signal, e.code), (None, Some(0)), "the world must end by itself, exit 0: {}", e.stderr);
    let v = &e.summary;
    assert_eq!(v["ticks"], TICKS, "the summary: {v}");
    assert_eq!(v["safety_violations"], 0, "the run stayed safe");
    assert_eq!(v["faults"].as_array().map(Vec::len), Some(0), "no agent ended or hung: {}", v["faults"]);
    assert_clean(name);
}

/// Ends the run's own processes and removes its files when a test fails
/// (a world killed by a signal leaves both), on drop: the processes whose
/// command line names this test's unique run, by their pids, and the
/// files of that run's namespace.
struct Reaper<'a>(&'a str);

impl Drop for Reaper<'_> {
    fn drop(&mut self) {
        for pid in processes_of(self.0) {
            let _ = std::process::Command::new("kill").arg("-KILL").arg(pid.to_string()).status();
        }
        let _ = wait_for(Duration::from_secs(3), || processes_of(self.0).is_empty());
        for f in leftovers(self.0).iter().map(PathBuf::from).chain([segment(self.0)]) {
            let _ = if f.is_dir() { std::fs::remove_dir_all(&f) } else { std::fs::remove_file(&f) };
        }
    }
}

/// No file and no process of the run remains.
fn assert_clean(name: &str) {
    assert!(wait_for(Duration::from_secs(5), || processes_of(name).is_empty()), "processes of the run were left");
    assert!(wait_for(Duration::from_secs(3), || leftovers(name).is_empty()), "left: {:?}", leftovers(name));
    assert!(!segment(name).exists(), "the wake segment was left");
}

/// Opens the segment for writing, if it is still there.
fn open(segment: &Path) -> Option<File> {
    OpenOptions::new().read(true).write(true).open(segment).ok()
}

fn truncate(segment: &Path) {
    if let Some(f) = open(segment) {
        f.set_len(0).expect("the segment truncated");
    }
}

/// Random bytes over the whole segment, then a wake on every word, so a
/// sleeper on any of them sees them at once.
fn scribble(segment: &Path) {
    let Some(f) = open(segment) else { return };
    let len = f.metadata().map_or(0, |m| m.len()) as usize;
    let mut bytes = vec![0u8; len];
    fill_random(&mut bytes);
    let _ = f.write_all_at(&bytes, 0);
    wake_every_word(&f, len);
}

/// The old layout's stop word set to 1, then every word woken.
fn set_stop(segment: &Path) {
    let Some(f) = open(segment) else { return };
    let _ = f.write_all_at(&1u32.to_le_bytes(), OLD_STOP_OFFSET);
    wake_every_word(&f, f.metadata().map_or(0, |m| m.len()) as usize);
}

/// FUTEX_WAKE on every 32-bit word of the file's first `len` bytes.
fn wake_every_word(f: &File, len: usize) {
    use std::os::fd::AsRawFd;
    if len == 0 {
        return;
    }
    // SAFETY: a fresh shared mapping of `len` bytes of an open file, only
    // used as futex keys (FUTEX_WAKE reads no memory) and unmapped here.
    unsafe {
        let p = libc::mmap(std::ptr::null_mut(), len, libc::PROT_READ, libc::MAP_SHARED, f.as_raw_fd(), 0);
        if p == libc::MAP_FAILED {
            return;
        }
        for off in (0..len / 4 * 4).step_by(4) {
            libc::syscall(libc::SYS_futex, p.cast::<u8>().add(off), libc::FUTEX_WAKE, i32::MAX, 0usize, 0usize, 0u32);
        }
        libc::munmap(p, len);
    }
}

/// Fills `bytes` from a xorshift generator seeded by the clock.
fn fill_random(bytes: &mut [u8]) {
    let mut x =
        std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(1, |d| d.as_nanos() as u64) | 1;
    for b in bytes {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        *b = (x >> 24) as u8;
    }
}

#[test]
fn a_truncated_segment_does_not_kill_the_world() {
    let dir = Scratch::new("wh-trunc");
    let name = run_name("wh-trunc");
    let _reaper = Reaper(&name);
    let e = attacked(&name, &dir, false, truncate);
    assert_survived(&name, &e);
    assert!(e.stderr.contains("wake segment") && e.stderr.contains("events"), "the fallback is said: {}", e.stderr);
}

#[test]
fn random_bytes_over_the_segment_end_no_agent() {
    let dir = Scratch::new("wh-rand");
    let name = run_name("wh-rand");
    let _reaper = Reaper(&name);
    let e = attacked(&name, &dir, true, scribble);
    assert_survived(&name, &e);
    assert!(e.stderr.contains("wake segment") && e.stderr.contains("events"), "the fallback is said: {}", e.stderr);
}

#[test]
fn the_old_stop_word_stops_no_agent() {
    let dir = Scratch::new("wh-stop");
    let name = run_name("wh-stop");
    let _reaper = Reaper(&name);
    let e = attacked(&name, &dir, true, set_stop);
    assert_survived(&name, &e);
}

/// A segment of the right size, magic and layout words, mode 0600, made by
/// another process before the world makes its own: the world cannot make
/// its segment and goes on over the events; the agents open the planted
/// one, see its tick word stand still while ticks come, and follow.
#[test]
fn a_planted_segment_is_left_by_world_and_agents() {
    let dir = Scratch::new("wh-plant");
    let name = run_name("wh-plant");
    let _reaper = Reaper(&name);
    let e = attacked_after(&name, &dir, false, |_| {}, plant);
    let _ = std::fs::remove_file(segment(&name));
    assert_survived(&name, &e);
    assert!(e.stderr.contains("creating it"), "the world says it could not make it: {}", e.stderr);
    assert!(e.stderr.contains("stood still"), "the agents say why they left it: {}", e.stderr);
}

/// Writes a plausible segment at `segment`.
fn plant(segment: &Path) {
    use std::os::unix::fs::OpenOptionsExt;
    let mut bytes = vec![0u8; LEN];
    bytes[..8].copy_from_slice(MAGIC);
    bytes[AGENTS_AT..AGENTS_AT + 4].copy_from_slice(&AGENTS.to_le_bytes());
    bytes[SPLIT_AT..SPLIT_AT + 4].copy_from_slice(&AGENTS.to_le_bytes());
    let f = OpenOptions::new().write(true).create_new(true).mode(0o600).open(segment).expect("planted first");
    f.write_all_at(&bytes, 0).expect("written");
}
