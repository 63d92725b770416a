//! The world's side of the wake segment ([`super`]): makes it, starts each
//! tick on it, sleeps on its reply word, and closes it.

use std::fs::OpenOptions;
use std::os::unix::fs::OpenOptionsExt;
use std::path::PathBuf;
use std::sync::atomic::Ordering;

use super::segment::{CLOSED, MAGIC, Mapping, WAVES, populated, sized};
use super::slots::Slot;
use super::{Corrupt, MAX_AGENTS, PRIME, ReplyWake, WORLD_STORM_SLACK, WakeError, generation_of, path, stamp};
use crate::futex::{Woken, behind, wait_while, wake_all, wake_in};
use crate::messages::{Command, Sensing};
use crate::naming::RunName;
use safeswarm_os::clock::now_ns;

/// The world's side: creates the segment, and closes and removes it on
/// drop. What it wrote (the agents, the split, the expected count) it keeps
/// itself: it never reads those back from the segment, only checks them.
pub struct WakeWorld {
    map: Mapping,
    path: PathBuf,
    generation: u32,
    agents: u32,
    split: u32,
    expected: u32,
    /// Wake-ups of the reply word this tick.
    woken: u32,
    /// Per wave, the generation the world stored last in its word.
    stored: [u32; WAVES],
}

impl WakeWorld {
    /// Creates the run's segment for `agents` agents, agents `0..split` in
    /// the chunk waves and the rest in the last (mode 0600, refusing a file
    /// that already exists or a symbolic link). The agents in `outside`
    /// stay on their events: their slots are marked, so such an agent that
    /// opens the segment anyway ([`super::WakeAgent::open`]) is told to.
    /// The segment is made and filled under a temporary name and linked
    /// into place whole, so an agent never opens it half made.
    ///
    /// # Errors
    /// Too many agents, or the file cannot be created, sized, mapped or
    /// linked into place.
    pub fn create(run: &RunName, agents: usize, split: usize, outside: &[usize]) -> Result<Self, WakeError> {
        let count = u32::try_from(agents).ok().filter(|_| agents <= MAX_AGENTS).ok_or(WakeError::TooMany { agents })?;
        let split = u32::try_from(split.min(agents)).unwrap_or(count);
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
        let map = sized(file, &tmp, count).and_then(|f| Mapping::new(&f, &tmp, count));
        let linked = map.and_then(|map| {
            let w = map.words();
            w.agents.store(count, Ordering::Relaxed);
            w.split.store(split, Ordering::Relaxed);
            for slot in outside.iter().filter_map(|&i| map.slot(i)) {
                // SAFETY: a slot of this live mapping.
                unsafe { Slot::mark_outside(slot) };
            }
            w.magic.store(MAGIC, Ordering::Release);
            std::fs::hard_link(&tmp, &path).map(|()| map).map_err(|source| WakeError::File {
                path: path.clone(),
                what: "creating it",
                source,
            })
        });
        let _ = std::fs::remove_file(&tmp);
        let stored = [0; WAVES];
        Ok(Self { map: linked?, path, generation: 0, agents: count, split, expected: 0, woken: 0, stored })
    }

    /// The segment's file.
    #[must_use]
    pub fn path(&self) -> &std::path::Path {
        &self.path
    }

    /// Whether the segment is still the one this world made.
    ///
    /// # Errors
    /// What is wrong with it.
    pub fn check(&self) -> Result<(), Corrupt> {
        self.map.check(self.agents, self.split)
    }

    /// Readies tick `tick` before any of its samples is published: expects
    /// `expected` replies and opens the tick's reply count (so an agent that
    /// reads its sample before [`WakeWorld::start`] still counts in). A
    /// reply to an earlier tick counts nothing from now on. Returns the
    /// tick's generation ([`generation_of`]).
    ///
    /// # Errors
    /// The segment is corrupt ([`WakeWorld::check`]): stop using it.
    pub fn prepare(&mut self, tick: u64, expected: usize) -> Result<u32, Corrupt> {
        self.check()?;
        let w = self.map.words();
        self.generation = generation_of(tick);
        self.expected = u32::try_from(expected.min(MAX_AGENTS)).unwrap_or(u32::from(u16::MAX));
        self.woken = 0;
        w.expected.0.store(self.expected, Ordering::Relaxed);
        w.replies.0.store(stamp(self.generation, 0), Ordering::Release);
        Ok(self.generation)
    }

    /// Before the first tick: stores [`PRIME`] in every populated wave's
    /// word and opens a reply count of `expected` agents for it. The caller
    /// then wakes the agents on their events and waits for the count
    /// ([`WakeWorld::wait_replies`] from the returned word): each agent
    /// that finds the word moved adopts the segment, counts itself in
    /// ([`super::WakeAgent::replied`] with [`PRIME`]) and sleeps on its
    /// tick word, where the first tick's one wake-up per wave reaches it.
    /// The count is not trusted: a writer of the words that completes it
    /// early leaves an agent still on its events without the first tick's
    /// event, to its own 100 ms wait: a delay, as any write of the words.
    ///
    /// # Errors
    /// The segment is corrupt ([`WakeWorld::check`]): stop using it.
    pub fn prime(&mut self, expected: usize) -> Result<u32, Corrupt> {
        self.check()?;
        let w = self.map.words();
        self.generation = PRIME;
        self.expected = u32::try_from(expected.min(MAX_AGENTS)).unwrap_or(u32::from(u16::MAX));
        self.woken = 0;
        w.expected.0.store(self.expected, Ordering::Relaxed);
        w.replies.0.store(stamp(PRIME, 0), Ordering::Release);
        let (split, agents) = (self.split as usize, self.agents as usize);
        for wave in (0..WAVES).filter(|&wave| populated(wave, split, agents)) {
            self.stored[wave] = PRIME;
            w.tick[wave].0.store(PRIME, Ordering::Release);
        }
        // The word as stored, not read back: an agent may already have
        // counted in, and its count must be seen as a change.
        Ok(stamp(PRIME, 0))
    }

    /// The last count opened is the prime's ([`WakeWorld::prime`]): no
    /// tick has been prepared since.
    #[must_use]
    pub fn primed_last(&self) -> bool {
        self.generation == PRIME
    }

    /// Starts the prepared tick for every wave ([`WakeWorld::start_wave`]).
    pub fn start(&mut self) {
        (0..WAVES).for_each(|wave| self.start_wave(wave));
    }

    /// Starts the prepared tick for `wave` once its agents' samples are
    /// published: sets the generation in its word and wakes one of its
    /// agents, which wakes the others on its own CPU (the first of the wave
    /// to see the tick does, [`super::WakeAgent`]): one wake-up from the
    /// world's CPU per wave, not one per agent. Only an agent asleep behind
    /// the new generation is woken ([`behind`]).
    pub fn start_wave(&mut self, wave: usize) {
        let wave = wave % WAVES;
        let word = &self.map.words().tick[wave].0;
        self.stored[wave] = self.generation;
        word.store(self.generation, Ordering::Release);
        wake_in(word, 1, behind(self.generation));
    }

    /// Wakes every agent of the waves started this tick that still sleeps
    /// behind this tick's generation: the agent that was to wake its wave
    /// was stopped (or killed) after it took the wave's baton and before
    /// its wake-up call, or the agent fell behind by more ticks. The agents
    /// already asleep on this tick's generation are left asleep (their
    /// class differs). Returns how many were woken (0 on the normal path:
    /// the waves woke each other).
    pub fn nudge(&self) -> usize {
        let words = self.map.words();
        (0..WAVES)
            .filter(|&w| self.stored[w] == self.generation && self.generation != 0)
            .map(|w| wake_in(&words.tick[w].0, usize::MAX, behind(self.generation)))
            .sum()
    }

    /// Agents `0..split()` are wave 0.
    #[must_use]
    pub fn split(&self) -> usize {
        self.split as usize
    }

    /// How many replies this tick expects now.
    #[must_use]
    pub fn expected(&self) -> usize {
        self.expected as usize
    }

    /// One agent counted in `expected` will not reply this tick (it died
    /// mid-tick): the count is in one reply sooner.
    pub fn expect_fewer(&mut self) {
        self.expected = self.expected.saturating_sub(1);
        self.map.words().expected.0.store(self.expected, Ordering::Release);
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
        self.count(self.replies_seen()) as usize
    }

    /// The count of this tick's replies in reply word `r` (0: another
    /// generation's word).
    fn count(&self, r: u32) -> u32 {
        if r >> 16 == self.generation & 0xFFFF { r & 0xFFFF } else { 0 }
    }

    /// Sleeps until the count is in (the expected number of replies or
    /// more, the word moved on from `seen`, the value it held when the
    /// world last read the commands), at most until `deadline_ns`
    /// (CLOCK_MONOTONIC). A reply short of the count does not end the
    /// sleep: the world reads every command once, when the last is in,
    /// not once for every few (at N = 64 that re-read every pending
    /// agent's subscriber many times a tick). Each pass through the loop
    /// follows a wake-up; more of them in one tick than the agents can
    /// cause ([`WORLD_STORM_SLACK`]) is a storm, so a word that changes
    /// again and again cannot make the world spin.
    pub fn wait_replies(&mut self, seen: u32, deadline_ns: u64) -> ReplyWake {
        loop {
            if let Err(c) = self.check() {
                return ReplyWake::Corrupt(c);
            }
            // Also bounds the loop if the futex call keeps failing at once.
            if now_ns() >= deadline_ns {
                return ReplyWake::TimedOut;
            }
            let word = &self.map.words().replies.0;
            let now = word.load(Ordering::Acquire);
            if now != seen && self.count(now) >= self.expected {
                return ReplyWake::Replies;
            }
            if self.woken > 2 * self.agents + WORLD_STORM_SLACK {
                return ReplyWake::Corrupt(Corrupt::Storm { word: "reply", times: self.woken });
            }
            match wait_while(word, now, deadline_ns) {
                Woken::Changed => self.woken += 1,
                Woken::TimedOut => return ReplyWake::TimedOut,
                Woken::Interrupted => return ReplyWake::Interrupted,
                Woken::Unreadable => return ReplyWake::Corrupt(Corrupt::Unreadable),
            }
        }
    }

    /// Writes agent i's sealed sample into its slot (no-op for an i past
    /// the segment's agents, or on a mapping a SIGBUS replaced).
    pub fn write_sensing(&self, i: usize, s: &Sensing) {
        if let Some(slot) = self.map.slot(i).filter(|_| !self.map.faulted()) {
            // SAFETY: a slot of this live mapping.
            unsafe { Slot::write_sensing(slot, s) };
        }
    }

    /// Agent i's command in its slot, if one came since `last` (the
    /// sequence word of the one taken before, updated). A copy, not yet
    /// authenticated: the caller checks its seal.
    pub fn read_command(&self, i: usize, last: &mut u32) -> Option<Command> {
        let slot = self.map.slot(i)?;
        // SAFETY: a slot of this live mapping.
        unsafe { Slot::read_command(slot, last) }
    }

    /// Empties agent i's slot for the process that replaces it (a
    /// restart): its predecessor's sample and command are not taken.
    pub fn clear_slot(&self, i: usize) {
        if let Some(slot) = self.map.slot(i).filter(|_| !self.map.faulted()) {
            // SAFETY: a slot of this live mapping.
            unsafe { Slot::clear(slot) };
        }
    }

    /// Leaves the segment: marks it closed and wakes every agent asleep on
    /// it, so each goes on over the events path at once (an agent stops
    /// only on the world's sealed `Stop` sample, never on the segment).
    pub fn close(&self) {
        if self.map.faulted() {
            return;
        }
        let w = self.map.words();
        w.magic.store(CLOSED, Ordering::Release);
        for t in &w.tick {
            t.0.fetch_add(1, Ordering::Release);
            wake_all(&t.0);
        }
    }
}

impl Drop for WakeWorld {
    fn drop(&mut self) {
        self.close();
        let _ = std::fs::remove_file(&self.path);
    }
}
