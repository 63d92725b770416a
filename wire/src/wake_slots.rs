//! The samples and commands in the wake segment ([`super`], docs/runtime.md
//! §18 "The samples in the segment"): after the layout's words, one slot per
//! agent, each holding that agent's newest sensing sample (written by the
//! world) and its newest command (written by the agent), each behind a
//! sequence word.
//!
//! A writer makes the word odd, writes, and makes it even again, two more
//! than before; a reader takes a value only when the word was even, was not
//! the value it took last, and did not move while it copied. So a reader
//! never takes a half-written value from an honest writer, and never takes
//! the same value twice. None of this is trusted: any process of the user
//! can write the slots, so what a reader takes is only ever a copy in its
//! own memory whose seal it checks next (the world's key on a sample, the
//! agent's on a command), exactly as for a sample taken from iceoryx2.

use std::sync::atomic::{AtomicU32, Ordering, fence};

use super::segment::Line;
use crate::messages::{Command, Sensing};

/// One agent's slot: its sample, then its command, each on cache lines of
/// its own (the world writes one, the agent the other).
#[repr(C, align(64))]
pub(super) struct Slot {
    head: Head,
    sensing: Sensing,
    command_seq: Line,
    command: Command,
}

/// The world's line of a slot: the sample's sequence word, and whether the
/// agent stays off the segment ([`OUTSIDE`]: written once, when the
/// segment is made).
#[repr(C, align(64))]
struct Head {
    seq: AtomicU32,
    outside: AtomicU32,
}

/// The mark of an agent that wakes on its events, not on the segment (a
/// program that is not the world's own, or an agent on another host).
const OUTSIDE: u32 = 0x4F55_5453; // "OUTS"

/// A slot's size [bytes] (a multiple of 64).
pub(super) const SLOT_LEN: usize = std::mem::size_of::<Slot>();

/// Writes `value` into the half of a slot behind `seq` with `write`.
///
/// # Safety
/// `dst` points into a live shared mapping of at least its type's size.
unsafe fn publish<T>(seq: &AtomicU32, dst: *mut T, write: impl FnOnce(&mut T)) {
    let s = seq.load(Ordering::Relaxed);
    seq.store(s | 1, Ordering::Relaxed);
    fence(Ordering::Release);
    // SAFETY: the caller's contract; every bit pattern of the slot's types
    // is a valid value (integer and float fields only, no padding:
    // `messages::tests`), so a reference to whatever the memory holds is
    // sound to write through.
    write(unsafe { &mut *dst });
    seq.store((s | 1).wrapping_add(1), Ordering::Release);
}

/// Copies the value behind `seq` with `read` if it is new since `last`
/// (which it then becomes) and whole.
///
/// # Safety
/// As [`publish`].
unsafe fn take<T>(seq: &AtomicU32, src: *const T, last: &mut u32, read: impl FnOnce(&T)) -> bool {
    let before = seq.load(Ordering::Acquire);
    if before & 1 == 1 || before == *last {
        return false;
    }
    // SAFETY: as in `publish`.
    read(unsafe { &*src });
    fence(Ordering::Acquire);
    if seq.load(Ordering::Relaxed) != before {
        return false;
    }
    *last = before;
    true
}

impl Slot {
    /// The world writes agent i's sealed sample `s` (its fields and the
    /// neighbours in use, [`Sensing::copy_in_use`]).
    ///
    /// # Safety
    /// `slot` points to a slot in a live mapping.
    pub(super) unsafe fn write_sensing(slot: *mut Self, s: &Sensing) {
        // SAFETY: the caller's contract; the fields are in the mapping.
        unsafe { publish(&(*slot).head.seq, &raw mut (*slot).sensing, |dst| s.copy_in_use(dst)) }
    }

    /// The agent copies its sample into `into` if a new one is there.
    ///
    /// # Safety
    /// As [`Slot::write_sensing`].
    pub(super) unsafe fn read_sensing(slot: *const Self, last: &mut u32, into: &mut Sensing) -> bool {
        // SAFETY: as above.
        unsafe { take(&(*slot).head.seq, &raw const (*slot).sensing, last, |src| src.copy_in_use(into)) }
    }

    /// The agent writes its sealed command.
    ///
    /// # Safety
    /// As [`Slot::write_sensing`].
    pub(super) unsafe fn write_command(slot: *mut Self, c: &Command) {
        // SAFETY: as above.
        unsafe { publish(&(*slot).command_seq.0, &raw mut (*slot).command, |dst| *dst = *c) }
    }

    /// The world copies the agent's command if a new one is there.
    ///
    /// # Safety
    /// As [`Slot::write_sensing`].
    pub(super) unsafe fn read_command(slot: *const Self, last: &mut u32) -> Option<Command> {
        let mut c = None;
        // SAFETY: as above; a volatile read so the copy is made once, here.
        let got = unsafe {
            take(&(*slot).command_seq.0, &raw const (*slot).command, last, |src| {
                c = Some(std::ptr::read_volatile(src));
            })
        };
        c.filter(|_| got)
    }

    /// Marks the slot's agent as one that stays on its events (the world,
    /// when it makes the segment).
    ///
    /// # Safety
    /// As [`Slot::write_sensing`].
    pub(super) unsafe fn mark_outside(slot: *mut Self) {
        // SAFETY: as above.
        unsafe { (*slot).head.outside.store(OUTSIDE, Ordering::Release) }
    }

    /// Whether the slot's agent stays on its events ([`Slot::mark_outside`]).
    ///
    /// # Safety
    /// As [`Slot::write_sensing`].
    pub(super) unsafe fn is_outside(slot: *const Self) -> bool {
        // SAFETY: as above.
        unsafe { (*slot).head.outside.load(Ordering::Acquire) == OUTSIDE }
    }

    /// Empties the slot for a new process of its agent: neither side finds
    /// a value in it until the next is written (a restarted agent starts
    /// with nothing taken, `last` 0).
    ///
    /// # Safety
    /// As [`Slot::write_sensing`].
    pub(super) unsafe fn clear(slot: *mut Self) {
        // SAFETY: as above.
        unsafe {
            (*slot).head.seq.store(0, Ordering::Release);
            (*slot).command_seq.0.store(0, Ordering::Release);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::messages::CommandStatus;

    fn slot() -> Box<Slot> {
        // SAFETY: every field is integers, floats and atomics: all zeros is valid.
        Box::new(unsafe { std::mem::zeroed() })
    }

    #[test]
    fn a_value_is_taken_once_and_only_when_new() {
        let mut s = slot();
        let p: *mut Slot = &raw mut *s;
        let (mut last, mut into) = (0, Box::new(Sensing::stop(7)));
        // SAFETY: `p` is a live slot.
        unsafe {
            assert!(!Slot::read_sensing(p, &mut last, &mut into), "nothing written yet");
            let mut sample = Sensing::stop(9);
            sample.tick = 41;
            Slot::write_sensing(p, &sample);
            assert!(Slot::read_sensing(p, &mut last, &mut into));
            assert_eq!((into.tick, into.hash), (41, 9));
            assert!(!Slot::read_sensing(p, &mut last, &mut into), "the same sample is not taken twice");
            sample.tick = 42;
            Slot::write_sensing(p, &sample);
            assert!(Slot::read_sensing(p, &mut last, &mut into));
            assert_eq!(into.tick, 42);
        }
    }

    #[test]
    fn the_outside_mark_survives_a_clear_and_leaves_the_values_alone() {
        let mut s = slot();
        let p: *mut Slot = &raw mut *s;
        let (mut last, mut into) = (0, Box::new(Sensing::stop(7)));
        // SAFETY: `p` is a live slot.
        unsafe {
            assert!(!Slot::is_outside(p), "a new slot's agent is on the segment");
            Slot::mark_outside(p);
            assert!(Slot::is_outside(p));
            Slot::write_sensing(p, &Sensing::stop(9));
            assert!(Slot::read_sensing(p, &mut last, &mut into), "the mark is not a sequence word");
            Slot::clear(p);
            assert!(Slot::is_outside(p), "a restarted agent is still outside");
        }
    }

    #[test]
    fn a_value_being_written_is_not_taken() {
        let mut s = slot();
        let p: *mut Slot = &raw mut *s;
        let mut last = 0;
        let c = Command::from_pid(5, 3, CommandStatus::Ok, 77);
        // SAFETY: `p` is a live slot.
        unsafe {
            Slot::write_command(p, &c);
            // A writer stopped half-way leaves the word odd.
            (*p).command_seq.0.fetch_or(1, Ordering::Relaxed);
            assert!(Slot::read_command(p, &mut last).is_none(), "an odd word: being written");
            (*p).command_seq.0.fetch_add(1, Ordering::Relaxed);
            let got = Slot::read_command(p, &mut last).expect("whole again");
            assert_eq!((got.tick, got.pid), (5, 77));
        }
    }

    #[test]
    fn a_cleared_slot_holds_nothing_for_a_new_reader() {
        let mut s = slot();
        let p: *mut Slot = &raw mut *s;
        // SAFETY: `p` is a live slot.
        unsafe {
            Slot::write_command(p, &Command::from_pid(1, 1, CommandStatus::Ok, 1));
            Slot::clear(p);
            assert!(Slot::read_command(p, &mut 0).is_none(), "a restarted agent's slot starts empty");
            Slot::write_command(p, &Command::from_pid(2, 1, CommandStatus::Ok, 2));
            assert_eq!(Slot::read_command(p, &mut 0).map(|c| c.tick), Some(2));
        }
    }

    #[test]
    fn slots_fill_whole_cache_lines() {
        assert_eq!(SLOT_LEN % 64, 0);
        assert!(SLOT_LEN >= std::mem::size_of::<Sensing>() + std::mem::size_of::<Command>() + 128);
    }
}
