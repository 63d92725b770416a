//! The wake segment's layout and its mapping ([`super`]): what is checked
//! when a process opens the file and every time it uses it.

use std::fs::File;
use std::os::unix::fs::MetadataExt;
use std::path::Path;
use std::sync::atomic::{AtomicU32, AtomicU64, Ordering};

use super::WakeError;
use super::slots::{SLOT_LEN, Slot};
use super::window::Window;

/// Identifies a wake segment of this layout ("SSWWAKE6": eight waves and
/// their batons, no stop word, a slot per agent after the words, each
/// marked if its agent stays on its events).
pub(super) const MAGIC: u64 = u64::from_le_bytes(*b"SSWWAKE6");

/// The magic of a segment the world has left (at the end of its tick loop,
/// or when it found the segment corrupt): its sleepers go on over the
/// events path.
pub(super) const CLOSED: u64 = u64::from_le_bytes(*b"SSWWDONE");

/// Tick words: the agents below the split in up to `WAVES − 1` chunks of
/// consecutive ids, each started as soon as its samples are out, and the
/// rest in the last ([`wave_of`]).
pub const WAVES: usize = 8;

/// The wave agent `id` sleeps in when agents `0..split` run off the
/// world's CPU: those in `WAVES − 1` chunks of ⌈split / (WAVES − 1)⌉
/// consecutive ids (so the first chunk's CPU starts after a seventh of
/// their samples, not all of them), the rest in the last wave, started when
/// every sample is out.
#[must_use]
pub fn wave_of(id: usize, split: usize) -> usize {
    if id >= split { WAVES - 1 } else { id / split.div_ceil(WAVES - 1) }
}

/// Whether some agent of `agents` split at `split` sleeps in `wave` (an
/// empty wave is not woken).
#[must_use]
pub fn populated(wave: usize, split: usize, agents: usize) -> bool {
    if wave + 1 >= WAVES { split < agents } else { wave * split.div_ceil(WAVES - 1) < split }
}

/// A word on a cache line of its own, so agents counting replies do not
/// contend with agents reading the tick word.
#[repr(C, align(64))]
pub(super) struct Line(pub(super) AtomicU32);

/// The segment's layout: [`MAGIC`], the number of agents, then the words;
/// the agents' slots follow ([`Slot`], at [`SLOTS_AT`]).
#[repr(C)]
pub(super) struct Words {
    pub(super) magic: AtomicU64,
    pub(super) agents: AtomicU32,
    /// Agents `0..split` are in the chunk waves, the rest in the last.
    pub(super) split: AtomicU32,
    pub(super) tick: [Line; WAVES],
    pub(super) replies: Line,
    pub(super) expected: Line,
    /// Per wave, the last generation one of its agents took up to wake the
    /// wave's others ([`super::WakeAgent`]): the first agent to see a tick
    /// wakes the rest, on its own CPU, so the world wakes one per wave.
    pub(super) baton: [Line; WAVES],
}

/// Where the first agent's slot starts [bytes] (the words fill whole
/// cache lines).
pub(super) const SLOTS_AT: usize = std::mem::size_of::<Words>();

/// The segment's size for `agents` agents [bytes]: what is checked, sized
/// and mapped (1 216 bytes of words, then 4 160 bytes a slot).
#[must_use]
pub(super) fn len(agents: u32) -> usize {
    SLOTS_AT + agents as usize * SLOT_LEN
}

/// What was found wrong with a segment in use: the process that finds it
/// stops using the segment and goes on over the events path.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum Corrupt {
    /// The file shrank under the mapping (the SIGBUS was caught).
    #[error("the file was truncated under its mapping (SIGBUS caught)")]
    Shrunk,
    /// The kernel could not read a word (EFAULT).
    #[error("the kernel could not read a word (the file was truncated)")]
    Unreadable,
    /// The magic is not this layout's.
    #[error("its magic was overwritten")]
    Magic,
    /// The segment is marked closed: the world left it (or an agent that
    /// found it corrupt, or another process, marked it).
    #[error("it is marked closed")]
    Closed,
    /// The number of agents or the split changed since it was made.
    #[error("its layout words (agents, split) changed")]
    Layout,
    /// An agent answered ticks its tick word never showed, each after a
    /// wait that timed out: nobody drives the segment it opened (the
    /// world left it, or the file was replaced).
    #[error("{ticks} ticks in a row came while its tick word stood still")]
    Undriven {
        /// How many ticks in a row.
        ticks: u32,
    },
    /// Every command of a tick came but the reply count stayed short, tick
    /// after tick: some agent does not count in on this segment.
    #[error("{ticks} ticks in a row every command came but its reply count stayed short")]
    Uncounted {
        /// How many ticks in a row.
        ticks: u32,
    },
    /// A word woke this process more often than the protocol can.
    #[error("its {word} word woke this process {times} times with nothing to do")]
    Storm {
        /// The word ("tick" or "reply").
        word: &'static str,
        /// How many wake-ups.
        times: u32,
    },
}

/// A mapping of the segment, guarded against SIGBUS: the whole file (the
/// world), or the words and one agent's slot (an agent maps O(1) pages, not
/// every agent's slot: at N = 256 each of 256 agents would otherwise map
/// and lock 1 MB, 260 pages, as it joins the ticks).
pub(super) struct Mapping {
    /// From the start of the file: the words, and every slot for the world.
    head: Window,
    /// An agent's own slot (`None`: the head holds every slot).
    own: Option<(usize, Window)>,
    /// Its agents (slots).
    agents: u32,
}

// SAFETY: the mapping belongs to no thread: the windows are shared
// mappings valid until drop (each unmapped once), and their guards slot
// indices; moving them to another thread changes nothing they point to.
unsafe impl Send for Mapping {}
// SAFETY: through `&Mapping` the words are reached only as `&Words`, whose
// fields are all atomics, and the guards only read (`faulted`); a slot is
// reached only through `Slot`'s sequence words, whose values a reader
// copies and then checks (the module's doc): nothing is trusted unchecked.
unsafe impl Sync for Mapping {}

/// Where agent i's slot starts in the file [bytes].
fn slot_at(i: usize) -> usize {
    SLOTS_AT + i * SLOT_LEN
}

impl Mapping {
    /// Maps all [`len`]`(agents)` bytes of `file` (checked or sized to that
    /// length by the caller) and guards them: the world's mapping.
    pub(super) fn new(file: &File, path: &Path, agents: u32) -> Result<Self, WakeError> {
        Ok(Self { head: Window::new(file, path, 0, len(agents))?, own: None, agents })
    }

    /// Maps the words and agent `id`'s slot of a file of `agents` agents
    /// (checked to that length by the caller): an agent's mapping.
    pub(super) fn for_agent(file: &File, path: &Path, agents: u32, id: usize) -> Result<Self, WakeError> {
        let head = Window::new(file, path, 0, SLOTS_AT)?;
        let own = (id < agents as usize).then(|| Window::new(file, path, slot_at(id), slot_at(id) + SLOT_LEN));
        Ok(Self { head, own: own.transpose()?.map(|w| (id, w)), agents })
    }

    pub(super) fn words(&self) -> &Words {
        // SAFETY: the head maps at least the words from the file's start
        // (both constructors map it from byte 0, at least SLOTS_AT bytes),
        // page-aligned; a page the file no longer backs is replaced by a
        // zero page on first touch (Guard), so every read is defined.
        unsafe { &*self.head.base().cast() }
    }

    /// Agent i's slot, if this mapping holds it (`None` past the agents,
    /// or another agent's slot in an agent's mapping).
    pub(super) fn slot(&self, i: usize) -> Option<*mut Slot> {
        if i >= self.agents as usize {
            return None;
        }
        let window = match &self.own {
            Some((id, w)) => (*id == i).then_some(w)?,
            None => &self.head,
        };
        // Aligned for `Slot`: slots are 64-byte multiples after 1 216 bytes
        // of words, and every window starts on a page of the file.
        window.at(slot_at(i), SLOT_LEN).map(<*mut u8>::cast)
    }

    /// Whether a SIGBUS replaced a window by zero pages.
    pub(super) fn faulted(&self) -> bool {
        self.head.faulted() || self.own.as_ref().is_some_and(|(_, w)| w.faulted())
    }

    /// The segment is still the one made for `agents` agents split at
    /// `split`, and still backed by its file.
    pub(super) fn check(&self, agents: u32, split: u32) -> Result<(), Corrupt> {
        let w = self.words();
        let magic = w.magic.load(Ordering::Acquire);
        if self.faulted() {
            return Err(Corrupt::Shrunk);
        }
        match magic {
            MAGIC => {}
            CLOSED => return Err(Corrupt::Closed),
            _ => return Err(Corrupt::Magic),
        }
        if w.agents.load(Ordering::Relaxed) != agents || w.split.load(Ordering::Relaxed) != split {
            return Err(Corrupt::Layout);
        }
        Ok(())
    }
}

/// Sizes a fresh segment file for `agents` agents.
pub(super) fn sized(file: File, path: &Path, agents: u32) -> Result<File, WakeError> {
    file.set_len(len(agents) as u64).map_err(|source| WakeError::File {
        path: path.to_owned(),
        what: "sizing it",
        source,
    })?;
    Ok(file)
}

/// Checks an opened segment before it is mapped: a regular file of this
/// user, mode 0600 at most, of the layout's size for `agents` (fstat).
pub(super) fn check_file(file: &File, path: &Path, agents: u32) -> Result<(), WakeError> {
    let invalid = |rule: String| Err(WakeError::Invalid { path: path.to_owned(), rule });
    let meta = file.metadata().map_err(|source| WakeError::File {
        path: path.to_owned(),
        what: "reading its status",
        source,
    })?;
    if !meta.file_type().is_file() {
        return invalid("not a regular file".into());
    }
    if meta.uid() != safeswarm_os::user_root::uid() {
        return invalid(format!("owned by uid {}, not this user", meta.uid()));
    }
    if meta.mode() & 0o077 != 0 {
        return invalid(format!("mode {:o} lets others in (expected 0600)", meta.mode() & 0o777));
    }
    let want = len(agents);
    if meta.len() != want as u64 {
        return invalid(format!("{} bytes, expected {want} for {agents} agents", meta.len()));
    }
    Ok(())
}
