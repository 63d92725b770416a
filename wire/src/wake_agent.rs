//! An agent's side of the wake segment ([`super`]): opens the world's
//! segment, sleeps on its wave's tick word, and counts its replies in.

use std::fs::OpenOptions;
use std::os::unix::fs::OpenOptionsExt;
use std::sync::atomic::Ordering;

use super::segment::{CLOSED, MAGIC, Mapping, check_file};
use super::slots::Slot;
use super::{AGENT_STORM, Corrupt, TickWake, WakeError, path};
use crate::futex::{Woken, behind, class_bit, wait_while_in, wake_all, wake_in, wake_one};
use crate::messages::{Command, Sensing};
use crate::naming::RunName;

/// An agent's side: opens the world's segment.
pub struct WakeAgent {
    map: Mapping,
    /// The agent's id: its slot.
    id: usize,
    /// The sequence word of the sample it took last.
    taken: u32,
    /// The wave this agent sleeps in.
    wave: usize,
    /// The agents and the split read when it was opened.
    agents: u32,
    split: u32,
    /// New ticks woken for since the last reply.
    woken: u32,
}

impl WakeAgent {
    /// Opens the run's segment for agent `id` of a run of `agents`
    /// agents, checking it is the world's before mapping it: a regular file
    /// owned by this user with no access for others, of this layout's size
    /// (fstat); then its magic, its agents and split.
    ///
    /// # Errors
    /// The file is missing (the world has not made it yet: retry), is not
    /// a segment this process can trust, or marks this agent as one that
    /// stays on its events ([`WakeError::Outside`]).
    pub fn open(run: &RunName, id: usize, agents: usize) -> Result<Self, WakeError> {
        let path = path(run);
        let file = OpenOptions::new()
            .read(true)
            .write(true)
            .custom_flags(libc::O_NOFOLLOW)
            .open(&path)
            .map_err(|source| WakeError::File { path: path.clone(), what: "opening it", source })?;
        let want = u32::try_from(agents).map_err(|_| WakeError::TooMany { agents })?;
        check_file(&file, &path, want)?;
        let map = Mapping::for_agent(&file, &path, want, id)?;
        let invalid = |rule: String| Err(WakeError::Invalid { path: path.clone(), rule });
        let w = map.words();
        let (magic, count, split) =
            (w.magic.load(Ordering::Acquire), w.agents.load(Ordering::Relaxed), w.split.load(Ordering::Relaxed));
        if map.faulted() {
            return invalid("truncated while it was opened".into());
        }
        match magic {
            MAGIC => {}
            CLOSED => return invalid("closed by the world".into()),
            _ => return invalid("not a wake segment of this version".into()),
        }
        if count as usize != agents || id >= agents || split > count {
            return invalid(format!("made for {count} agents split at {split}, not agent {id} of {agents}"));
        }
        let outside = map.slot(id).is_some_and(|slot| {
            // SAFETY: a slot of this live mapping (`id` is below its agents).
            unsafe { Slot::is_outside(slot) }
        });
        if outside {
            return Err(WakeError::Outside { path, id });
        }
        let wave = super::wave_of(id, split as usize);
        Ok(Self { map, id, taken: 0, wave, agents: count, split, woken: 0 })
    }

    /// The generation now: the first `seen` to pass to
    /// [`WakeAgent::wait_tick`].
    #[must_use]
    pub fn generation(&self) -> u32 {
        self.map.words().tick[self.wave].0.load(Ordering::Acquire)
    }

    /// Sleeps until the generation differs from `seen`, a signal arrives,
    /// `deadline_ns` (CLOCK_MONOTONIC) passes, or the segment is found
    /// corrupt: closed, truncated, overwritten, or a storm (more than
    /// [`AGENT_STORM`] new ticks with no reply between, or as many wake-ups
    /// in one wait with no new tick), so a word that changes again and again
    /// cannot make the agent spin.
    pub fn wait_tick(&mut self, seen: u32, deadline_ns: u64) -> TickWake {
        let mut passes = 0;
        loop {
            if let Err(c) = self.map.check(self.agents, self.split) {
                return TickWake::Corrupt(c);
            }
            // No clock read here: the futex wait below returns at once
            // when `deadline_ns` has passed.
            let word = &self.map.words().tick[self.wave].0;
            let now = word.load(Ordering::Acquire);
            if now != seen {
                self.woken += 1;
                if self.woken > AGENT_STORM {
                    return TickWake::Corrupt(Corrupt::Storm { word: "tick", times: self.woken });
                }
                self.pass_on(now);
                return TickWake::Tick(now);
            }
            if passes > AGENT_STORM {
                return TickWake::Corrupt(Corrupt::Storm { word: "tick", times: passes });
            }
            // The class of the value slept on: a tick's wake-ups (the
            // world's, [`WakeAgent::pass_on`], the nudge) go to every class
            // but the new generation's, so they reach an agent on any older
            // value and leave those already asleep on the new one.
            match wait_while_in(word, seen, deadline_ns, class_bit(seen)) {
                Woken::Changed => passes += 1,
                Woken::TimedOut => return TickWake::TimedOut,
                Woken::Interrupted => return TickWake::Interrupted,
                Woken::Unreadable => return TickWake::Corrupt(Corrupt::Unreadable),
            }
        }
    }

    /// The first agent of its wave to see generation `now` wakes the
    /// wave's others still asleep behind it, on its own CPU: the world wakes
    /// one agent per wave, not every agent from its CPU (docs/runtime.md
    /// §18, "One wake-up per wave"). The first is whoever moves the wave's
    /// baton forward to `now`; the others find it there (or past it) and
    /// make no system call. An agent stopped between the two leaves its
    /// wave asleep: the world wakes it half a period after the samples
    /// went out ([`super::WakeWorld::nudge`]). Nothing here is trusted: a
    /// baton another process moves can make a wave wait for that nudge
    /// (or, with the tick word rewritten too, for its agents' 100 ms
    /// wait): it delays a wake-up, as any writer of the words can, and
    /// never forges or loses a command.
    fn pass_on(&self, now: u32) {
        let w = self.map.words();
        let baton = &w.baton[self.wave].0;
        let held = baton.load(Ordering::Relaxed);
        // Forward only: an agent slow to come back from an older tick does
        // not take the baton back.
        let ahead = (now.wrapping_sub(held) as i32) > 0;
        if ahead && baton.compare_exchange(held, now, Ordering::AcqRel, Ordering::Relaxed).is_ok() {
            wake_in(&w.tick[self.wave].0, usize::MAX, behind(now));
        }
    }

    /// The agent leaves the tick it woke for unanswered on purpose (a test
    /// fault that models a reply late by many ticks): the wake-ups since
    /// its last reply are not counted towards a storm, as after a reply,
    /// and nothing is counted in.
    pub fn left_unanswered(&mut self) {
        self.woken = 0;
    }

    /// Counts this agent's reply to `generation` in, after its command is
    /// published; wakes the world when the count reaches what it expects.
    /// A reply to an older generation counts nothing.
    pub fn replied(&mut self, generation: u32) {
        self.woken = 0;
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

    /// Copies the world's newest sample in this agent's slot into `into`,
    /// if one came since the last taken; whether it did. A copy, not yet
    /// authenticated: the caller checks its seal.
    pub fn read_sensing(&mut self, into: &mut Sensing) -> bool {
        let Some(slot) = self.map.slot(self.id).filter(|_| !self.map.faulted()) else { return false };
        // SAFETY: a slot of this live mapping.
        unsafe { Slot::read_sensing(slot, &mut self.taken, into) }
    }

    /// Writes this agent's sealed command into its slot (before
    /// [`WakeAgent::replied`] counts it in).
    pub fn write_command(&self, c: &Command) {
        if let Some(slot) = self.map.slot(self.id).filter(|_| !self.map.faulted()) {
            // SAFETY: a slot of this live mapping.
            unsafe { Slot::write_command(slot, c) };
        }
    }

    /// Leaves a segment found corrupt: marks it closed (unless the file is
    /// gone from under the mapping) and wakes the world, so it finds the
    /// mark at once and goes on over the events path too.
    pub fn abandon(&self) {
        if self.map.faulted() {
            return;
        }
        let w = self.map.words();
        w.magic.store(CLOSED, Ordering::Release);
        wake_all(&w.replies.0);
    }
}
