//! The one-wake-up tick path (docs/runtime.md, "One wake-up each way"): a
//! small shared-memory segment per run holding three futex words, so that a
//! tick costs the world one system call to wake every agent and one wake-up
//! when the last reply is in, instead of one event notification per agent
//! each way.
//!
//! The samples themselves still travel over the run's iceoryx2 services,
//! unchanged: the segment only says *when* to look.
//!
//! - `tick`: two words, one per wave, each the tick's generation
//!   ([`generation_of`] its tick number). Agents `0..split` sleep on wave
//!   0's, the rest on wave 1's (`split` is written once, at creation). The
//!   world opens the tick's reply count ([`WakeWorld::prepare`]), publishes
//!   a wave's sensing samples, then stores the generation in its word and
//!   wakes all its sleepers with one `FUTEX_WAKE` ([`WakeWorld::start`]): at
//!   most two system calls a tick, whatever the number of agents. An agent
//!   sleeps while its word still holds the generation it last handled
//!   ([`WakeAgent::wait_tick`]). With `--rt-place shared` wave 1 is the
//!   agents on the world's CPU, so the other CPU's agents start while the
//!   world still publishes the rest (docs/runtime.md §18).
//! - `replies`: the generation's low 16 bits in its high half and the count
//!   of replies in its low half. After publishing its command, an agent counts itself in
//!   ([`WakeAgent::replied`]); the reply that brings the count to the number
//!   the world expects (or past it) wakes the world, and only that one.
//! - `expected`: how many replies the world waits for this tick.
//!
//! Nothing in the segment is trusted for safety. A reply count only wakes
//! the world early; the world then reads and validates every command as
//! before and, if one is missing, sleeps again until its deadline. A dead,
//! hung or paused agent that never counts itself in leaves the count short,
//! and the world's wait ends at the tick's deadline, as it does today. A
//! same-user process that scribbles on the words can delay or hurry a wake,
//! never forge or change a command (the commands' MACs are checked).
//!
//! No wake-up is lost: every sleeper passes the value it last saw, and the
//! kernel sleeps only while the word still holds it ([`crate::futex`]).

use std::fs::{File, OpenOptions};
use std::os::fd::AsRawFd;
use std::os::unix::fs::{MetadataExt, OpenOptionsExt};
use std::path::PathBuf;
use std::sync::atomic::{AtomicU32, AtomicU64, Ordering};

use crate::clock::now_ns;
use crate::futex::{Woken, wait_while, wake_all, wake_one};
use crate::naming::RunName;

/// How a tick wakes the agents and the world (`--wake`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum WakePath {
    /// One iceoryx2 event per agent each way (the default; the raw floor
    /// always measures this path).
    #[default]
    Events,
    /// One futex wake for every agent, and one for the world when the last
    /// reply is in (this module).
    Futex,
}

impl std::str::FromStr for WakePath {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "events" => Ok(Self::Events),
            "futex" => Ok(Self::Futex),
            _ => Err(format!("{s:?} is not a wake path (events or futex)")),
        }
    }
}

/// Identifies a wake segment of this layout ("SSWWAKE2": two waves).
const MAGIC: u64 = u64::from_le_bytes(*b"SSWWAKE2");

/// Tick words: wave 0 (agents below the split) and wave 1 (the rest).
pub const WAVES: usize = 2;

/// Most agents a segment counts (the count has 16 bits).
pub const MAX_AGENTS: usize = u16::MAX as usize;

/// A word on a cache line of its own, so agents counting replies do not
/// contend with agents reading the tick word.
#[repr(C, align(64))]
struct Line(AtomicU32);

/// The segment's layout: [`MAGIC`], the number of agents, then the words.
#[repr(C)]
struct Words {
    magic: AtomicU64,
    agents: AtomicU32,
    /// Agents `0..split` are wave 0, the rest wave 1.
    split: AtomicU32,
    tick: [Line; WAVES],
    replies: Line,
    expected: Line,
    stop: Line,
}

/// The segment cannot be made or used.
#[derive(Debug, thiserror::Error)]
pub enum WakeError {
    /// Creating, opening or sizing the file failed.
    #[error("wake segment {path}: {what}: {source}")]
    File {
        /// The file.
        path: PathBuf,
        /// The step that failed.
        what: &'static str,
        /// The OS error.
        source: std::io::Error,
    },
    /// The file is not a wake segment this process can trust.
    #[error("wake segment {path}: {rule}")]
    Invalid {
        /// The file.
        path: PathBuf,
        /// The rule it broke.
        rule: String,
    },
    /// More agents than a segment counts.
    #[error("{agents} agents: a wake segment counts at most {MAX_AGENTS}")]
    TooMany {
        /// The run's agents.
        agents: usize,
    },
}

/// The segment's file: `/dev/shm/<run's shared-memory prefix>wake`, so the
/// run's cleanup removes it with the rest of its namespace.
#[must_use]
pub fn path(run: &RunName) -> PathBuf {
    PathBuf::from(format!("/dev/shm/{}wake", run.shm_prefix()))
}

/// A mapping of the segment.
struct Mapping {
    words: *mut Words,
}

// SAFETY: the mapping is only reached through atomics.
unsafe impl Send for Mapping {}
// SAFETY: as above.
unsafe impl Sync for Mapping {}

impl Mapping {
    fn new(file: &File, path: &std::path::Path) -> Result<Self, WakeError> {
        let len = std::mem::size_of::<Words>();
        // SAFETY: a fresh shared mapping of a file at least `len` bytes long
        // (the caller sized or checked it); the pointer is checked below.
        let ptr = unsafe {
            libc::mmap(
                std::ptr::null_mut(),
                len,
                libc::PROT_READ | libc::PROT_WRITE,
                libc::MAP_SHARED,
                file.as_raw_fd(),
                0,
            )
        };
        if ptr == libc::MAP_FAILED {
            let source = std::io::Error::last_os_error();
            return Err(WakeError::File { path: path.to_owned(), what: "mapping it", source });
        }
        Ok(Self { words: ptr.cast() })
    }

    fn words(&self) -> &Words {
        // SAFETY: the mapping lives as long as `self` and holds a `Words`
        // (page-aligned, zero-filled or written by a world).
        unsafe { &*self.words }
    }
}

impl Drop for Mapping {
    fn drop(&mut self) {
        // SAFETY: the mapping made in `new`, unmapped once.
        unsafe { libc::munmap(self.words.cast(), std::mem::size_of::<Words>()) };
    }
}

/// Why an agent's [`WakeAgent::wait_tick`] returned.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TickWake {
    /// A new tick: its generation.
    Tick(u32),
    /// The world asked every agent to stop.
    Stop,
    /// The deadline passed with no new tick.
    TimedOut,
    /// A signal arrived.
    Interrupted,
}

/// Why the world's [`WakeWorld::wait_replies`] returned.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ReplyWake {
    /// The reply count may have changed: read the commands.
    Replies,
    /// The deadline passed.
    TimedOut,
    /// A signal arrived.
    Interrupted,
}

/// The world's side: creates the segment and removes it on drop.
pub struct WakeWorld {
    map: Mapping,
    path: PathBuf,
    generation: u32,
}

impl WakeWorld {
    /// Creates the run's segment for `agents` agents, agents `0..split` in
    /// wave 0 and the rest in wave 1 (mode 0600, refusing a file that
    /// already exists or a symbolic link). The segment is made and filled
    /// under a temporary name and linked into place whole, so an agent
    /// never opens it half made.
    ///
    /// # Errors
    /// Too many agents, or the file cannot be created, sized, mapped or
    /// linked into place.
    pub fn create(run: &RunName, agents: usize, split: usize) -> Result<Self, WakeError> {
        let count = u32::try_from(agents).ok().filter(|_| agents <= MAX_AGENTS).ok_or(WakeError::TooMany { agents })?;
        let path = path(run);
        let tmp = PathBuf::from(format!("{}.new", path.display()));
        let file = OpenOptions::new()
            .read(true)
            .write(true)
            .create_new(true)
            .mode(0o600)
            .custom_flags(libc::O_NOFOLLOW)
            .open(&tmp)
            .map_err(|source| WakeError::File { path: tmp.clone(), what: "creating it", source })?;
        let map = sized(file, &tmp).and_then(|f| Mapping::new(&f, &tmp));
        let linked = map.and_then(|map| {
            let w = map.words();
            w.agents.store(count, Ordering::Relaxed);
            w.split.store(u32::try_from(split.min(agents)).unwrap_or(count), Ordering::Relaxed);
            w.magic.store(MAGIC, Ordering::Release);
            std::fs::hard_link(&tmp, &path).map(|()| map).map_err(|source| WakeError::File {
                path: path.clone(),
                what: "creating it",
                source,
            })
        });
        let _ = std::fs::remove_file(&tmp);
        Ok(Self { map: linked?, path, generation: 0 })
    }

    /// Readies tick `tick` before any of its samples is published: expects
    /// `expected` replies and opens the tick's reply count (so an agent that
    /// reads its sample before [`WakeWorld::start`] still counts in). A
    /// reply to an earlier tick counts nothing from now on. Returns the
    /// tick's generation ([`generation_of`]).
    pub fn prepare(&mut self, tick: u64, expected: usize) -> u32 {
        let w = self.map.words();
        self.generation = generation_of(tick);
        let expected = u32::try_from(expected.min(MAX_AGENTS)).unwrap_or(u32::from(u16::MAX));
        w.expected.0.store(expected, Ordering::Relaxed);
        w.replies.0.store(stamp(self.generation, 0), Ordering::Release);
        self.generation
    }

    /// Starts the prepared tick for every wave: [`WakeWorld::start_wave`]
    /// 0 and 1.
    pub fn start(&self) {
        (0..WAVES).for_each(|wave| self.start_wave(wave));
    }

    /// Starts the prepared tick for `wave` once its agents' samples are
    /// published: sets the generation in its word and wakes its agents with
    /// one system call.
    pub fn start_wave(&self, wave: usize) {
        let word = &self.map.words().tick[wave % WAVES].0;
        word.store(self.generation, Ordering::Release);
        wake_all(word);
    }

    /// Agents `0..split()` are wave 0.
    #[must_use]
    pub fn split(&self) -> usize {
        self.map.words().split.load(Ordering::Relaxed) as usize
    }

    /// One agent counted in `expected` will not reply this tick (it died
    /// mid-tick): the count is in one reply sooner.
    pub fn expect_fewer(&self) {
        let e = &self.map.words().expected.0;
        let _ = e.fetch_update(Ordering::AcqRel, Ordering::Acquire, |v| v.checked_sub(1));
    }

    /// The reply word as it is now: pass it to [`WakeWorld::wait_replies`]
    /// after reading the commands, so a reply between the two is not missed.
    #[must_use]
    pub fn replies_seen(&self) -> u32 {
        self.map.words().replies.0.load(Ordering::Acquire)
    }

    /// How many replies of this tick are counted in.
    #[must_use]
    pub fn replied(&self) -> usize {
        let r = self.replies_seen();
        if r >> 16 == self.generation & 0xFFFF { (r & 0xFFFF) as usize } else { 0 }
    }

    /// Sleeps until the count is in (the expected number of replies or
    /// more, the word moved on from `seen`, the value it held when the
    /// world last read the commands), at most until `deadline_ns`
    /// (CLOCK_MONOTONIC). A reply short of the count does not end the
    /// sleep: the world reads every command once, when the last is in,
    /// not once for every few (at N = 64 that re-read every pending
    /// agent's subscriber many times a tick). Each pass through the loop
    /// follows a reply (the word moved), so it never spins.
    pub fn wait_replies(&self, seen: u32, deadline_ns: u64) -> ReplyWake {
        let w = self.map.words();
        loop {
            // Also bounds the loop if the futex call keeps failing at once
            // (an unexpected errno reads as "changed").
            if now_ns() >= deadline_ns {
                return ReplyWake::TimedOut;
            }
            let now = w.replies.0.load(Ordering::Acquire);
            let count = if now >> 16 == self.generation & 0xFFFF { now & 0xFFFF } else { 0 };
            if now != seen && count >= w.expected.0.load(Ordering::Acquire) {
                return ReplyWake::Replies;
            }
            match wait_while(&w.replies.0, now, deadline_ns) {
                Woken::Changed => {}
                Woken::TimedOut => return ReplyWake::TimedOut,
                Woken::Interrupted => return ReplyWake::Interrupted,
            }
        }
    }

    /// Tells every agent to stop and wakes them.
    pub fn stop(&self) {
        let w = self.map.words();
        w.stop.0.store(1, Ordering::Release);
        for t in &w.tick {
            t.0.fetch_add(1, Ordering::Release);
            wake_all(&t.0);
        }
    }
}

impl Drop for WakeWorld {
    fn drop(&mut self) {
        self.stop();
        let _ = std::fs::remove_file(&self.path);
    }
}

/// An agent's side: opens the world's segment.
pub struct WakeAgent {
    map: Mapping,
    /// The wave this agent sleeps in.
    wave: usize,
}

impl WakeAgent {
    /// Opens the run's segment for agent `id`, checking it is the world's:
    /// a regular file owned by this user with no access for others, of this
    /// layout.
    ///
    /// # Errors
    /// The file is missing (the world has not made it yet: retry) or is not
    /// a segment this process can trust.
    pub fn open(run: &RunName, id: usize) -> Result<Self, WakeError> {
        let path = path(run);
        let file = OpenOptions::new()
            .read(true)
            .write(true)
            .custom_flags(libc::O_NOFOLLOW)
            .open(&path)
            .map_err(|source| WakeError::File { path: path.clone(), what: "opening it", source })?;
        check(&file, &path)?;
        let mut agent = Self { map: Mapping::new(&file, &path)?, wave: 0 };
        if agent.map.words().magic.load(Ordering::Acquire) != MAGIC {
            return Err(WakeError::Invalid { path, rule: "not a wake segment of this version".into() });
        }
        agent.wave = usize::from(id >= agent.map.words().split.load(Ordering::Relaxed) as usize);
        Ok(agent)
    }

    /// The generation now: the first `seen` to pass to
    /// [`WakeAgent::wait_tick`].
    #[must_use]
    pub fn generation(&self) -> u32 {
        self.map.words().tick[self.wave].0.load(Ordering::Acquire)
    }

    /// Sleeps until the generation differs from `seen`, the world says stop,
    /// a signal arrives or `deadline_ns` (CLOCK_MONOTONIC) passes.
    pub fn wait_tick(&self, seen: u32, deadline_ns: u64) -> TickWake {
        let w = self.map.words();
        loop {
            if w.stop.0.load(Ordering::Acquire) != 0 {
                return TickWake::Stop;
            }
            if now_ns() >= deadline_ns {
                return TickWake::TimedOut;
            }
            let word = &w.tick[self.wave].0;
            let now = word.load(Ordering::Acquire);
            if now != seen {
                return TickWake::Tick(now);
            }
            match wait_while(word, seen, deadline_ns) {
                Woken::Changed => {}
                Woken::TimedOut => return TickWake::TimedOut,
                Woken::Interrupted => return TickWake::Interrupted,
            }
        }
    }

    /// Counts this agent's reply to `generation` in, after its command is
    /// published; wakes the world when the count reaches what it expects.
    /// A reply to an older generation counts nothing.
    pub fn replied(&self, generation: u32) {
        let w = self.map.words();
        let mut cur = w.replies.0.load(Ordering::Acquire);
        loop {
            if cur >> 16 != generation & 0xFFFF || cur & 0xFFFF == 0xFFFF {
                return;
            }
            match w.replies.0.compare_exchange_weak(cur, cur + 1, Ordering::AcqRel, Ordering::Acquire) {
                Ok(_) => break,
                Err(now) => cur = now,
            }
        }
        if (cur & 0xFFFF) + 1 >= w.expected.0.load(Ordering::Acquire) {
            wake_one(&w.replies.0);
        }
    }
}

/// The generation of tick `tick`: never 0 (0 says no tick has started), so
/// an agent knows from a sample's tick which count to join.
#[must_use]
pub const fn generation_of(tick: u64) -> u32 {
    (tick % u32::MAX as u64) as u32 + 1
}

/// The reply word of `generation` with `count` replies.
const fn stamp(generation: u32, count: u32) -> u32 {
    (generation & 0xFFFF) << 16 | count
}

/// Sizes a fresh segment file.
fn sized(file: File, path: &std::path::Path) -> Result<File, WakeError> {
    let len = std::mem::size_of::<Words>() as u64;
    file.set_len(len).map_err(|source| WakeError::File { path: path.to_owned(), what: "sizing it", source })?;
    Ok(file)
}

/// Checks an opened segment: a regular file of this user, mode 0600 at
/// most, of the layout's size.
fn check(file: &File, path: &std::path::Path) -> Result<(), WakeError> {
    let invalid = |rule: String| Err(WakeError::Invalid { path: path.to_owned(), rule });
    let meta = file.metadata().map_err(|source| WakeError::File {
        path: path.to_owned(),
        what: "reading its status",
        source,
    })?;
    if !meta.file_type().is_file() {
        return invalid("not a regular file".into());
    }
    if meta.uid() != crate::user_root::uid() {
        return invalid(format!("owned by uid {}, not this user", meta.uid()));
    }
    if meta.mode() & 0o077 != 0 {
        return invalid(format!("mode {:o} lets others in (expected 0600)", meta.mode() & 0o777));
    }
    if meta.len() != std::mem::size_of::<Words>() as u64 {
        return invalid(format!("{} bytes, expected {}", meta.len(), std::mem::size_of::<Words>()));
    }
    Ok(())
}

#[cfg(test)]
#[path = "wake_tests.rs"]
mod tests;
