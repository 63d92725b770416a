//! The futex wake path of the ticks (`--wake futex`, docs/runtime.md,
//! "One wake-up each way"): the tick's reply count is opened before its
//! samples go out, one `FUTEX_WAKE` starts every agent, and the world sleeps
//! on the reply word until the last reply, the deadline or the agent
//! timeout. It only says when to read: every command is still read,
//! authenticated and classified as on the events path. A segment found
//! corrupt (truncated, overwritten, closed by an agent that found it so, a
//! word that wakes the world again and again: docs/runtime.md §18 "What is
//! checked in the segment") is closed and removed, said once on stderr, and
//! the run goes on over the events path.

use std::time::Duration;

use safeswarm_os::clock::now_ns;
use safeswarm_os::signals;
use safeswarm_wire::messages::Mode;
use safeswarm_wire::wake::{
    Corrupt, ReplyWake, UNCOUNTED_TICKS, WAVES, WakeError, WakePath, WakeWorld, populated, wave_of,
};

use super::Remote;
use super::collect::is_faulty;
use super::outside::{Segment, waits_on_events};
use crate::runtime::agent_link::Health;
use crate::runtime::sensing_wire::Route;
use crate::runtime::waiter::Wake;
use safeswarm_verify::Ledger;
use safeswarm_wire::messages::Command;

/// How often the world looks at the slots of a segment it left this tick
/// for commands written before their agents saw it closed [ms]: 1.
const LEAVING_POLL: Duration = Duration::from_millis(1);

/// Longest the world waits before its first tick for its agents to be on
/// the segment ([`Remote::prime_segment`]) [ms]: 250, two and a half of
/// an agent's waits on its tick word (`POLL`, 100 ms), so that after a
/// short count the agents' timed-out waits do not fall just as the first
/// tick's samples go out (an agent that reads one after a timed-out wait
/// before its word moved leaves the segment, [`UNDRIVEN_TICKS`]).
const PRIME_WAIT: Duration = Duration::from_millis(250);

/// The futex path's state in a [`Remote`].
#[derive(Default)]
pub(super) struct FutexWake {
    /// The segment (made at the first tick, removed on drop).
    world: Option<WakeWorld>,
    /// The reply word when the world last read the commands.
    seen: u32,
    /// This tick also notifies every agent's event: the first tick, when
    /// some agents may still wait on their events (connection, raw floor)
    /// because the prime's count fell short ([`Remote::prime_segment`]).
    notify_events: bool,
    /// Agents `0..split` are in the chunk waves, each started as soon as
    /// its samples are out (`--rt --rt-place shared`: the agents off the
    /// world's CPU; else every agent, while the world publishes the rest).
    split: usize,
    /// Waves `0..started` have been started this tick.
    started: usize,
    /// This tick's sleepers were nudged ([`Remote::nudge_sleepers`]).
    nudged: bool,
    /// The segment was found corrupt: the events path for the rest of the
    /// run.
    off: bool,
    /// The tick being collected (for the warning).
    tick: u64,
    /// Ticks in a row whose every command came while the count stayed
    /// short.
    uncounted: u32,
    /// Agent i has answered in its slot: its samples go there alone (until
    /// then over its service too, where an agent not yet on the segment
    /// looks).
    on_slot: Vec<bool>,
    /// The sequence word of agent i's last command taken from its slot.
    taken: Vec<u32>,
    /// Agent i wakes on its events, not on the segment
    /// ([`super::outside::outside_agents`]).
    outside: Vec<bool>,
    /// The first tick has begun.
    begun: bool,
    /// The segment left during this tick (closed, its agents woken): its
    /// slots are still read until the tick ends, since commands written
    /// there before an agent saw the mark are this tick's.
    leaving: Option<WakeWorld>,
}

impl FutexWake {
    /// Where agent i's sample goes: into its slot while the segment is in
    /// use, over its service too until the agent has answered in the slot
    /// (or on the first tick, when the agents still wait on their events,
    /// then notified).
    pub(super) fn route(&self, i: usize) -> Route<'_> {
        if self.is_outside(i) {
            return Route { slot: None, service: true, notify: true };
        }
        let notify = self.world.is_none() || self.notify_events;
        let service = notify || !self.on_slot.get(i).copied().unwrap_or(false);
        Route { slot: self.world.as_ref(), service, notify }
    }

    /// Agent i wakes on its events, outside the segment.
    fn is_outside(&self, i: usize) -> bool {
        self.outside.get(i) == Some(&true)
    }

    /// Whether agent i counts in on the segment's replies this tick: healthy
    /// (`health`) and not outside.
    fn counted(&self, i: usize, health: Health) -> bool {
        health == Health::Ok && !self.is_outside(i)
    }
}

impl Remote<'_> {
    /// Futex path: opens tick k's reply count for the healthy agents before
    /// any sample goes out (the segment was made before the raw floor,
    /// [`make_segment`]). A segment found corrupt is said once on stderr,
    /// and the run goes on over the events path; nothing about the segment
    /// fails the run.
    pub(super) fn prepare_wake(&mut self, k: u64) {
        self.futex.leaving = None;
        if self.o.overrides.wake != WakePath::Futex || self.futex.off {
            return;
        }
        self.futex.tick = k;
        if self.last_tick_uncounted() {
            let c = Corrupt::Uncounted { ticks: self.futex.uncounted };
            self.leave_segment(k, c);
            return;
        }
        // The first tick also notifies the events unless the prime put
        // every agent on its tick word: the others wait on them until a
        // tick word moves.
        self.futex.notify_events = !std::mem::replace(&mut self.futex.begun, true);
        if self.futex.world.is_none() {
            return;
        }
        (self.futex.started, self.futex.nudged) = (0, false);
        let expected = (0..self.links.len()).filter(|&i| self.futex.counted(i, self.links[i].health())).count();
        let prepared = self.futex.world.as_mut().map(|w| w.prepare(k, expected).map(|_| w.replies_seen()));
        match prepared {
            Some(Ok(seen)) => self.futex.seen = seen,
            Some(Err(c)) => self.leave_segment(k, c),
            None => {}
        }
    }

    /// Futex path, before the first tick (docs/runtime.md §18, "Onto the
    /// segment before the first tick"): primes the segment, wakes every
    /// healthy agent on its event (they wait there since the connection
    /// and the raw floor) and waits, at most [`PRIME_WAIT`], until all have
    /// counted themselves in on it, so the first tick wakes them on their
    /// tick words alone. A count still short leaves the first tick to
    /// notify the events too, as it did before; nothing here fails the run.
    pub fn prime_segment(&mut self) {
        if self.o.overrides.wake != WakePath::Futex || self.futex.off {
            return;
        }
        let healthy: Vec<usize> =
            (0..self.links.len()).filter(|&i| self.futex.counted(i, self.links[i].health())).collect();
        let Some(w) = self.futex.world.as_mut().filter(|_| !healthy.is_empty()) else { return };
        let mut seen = match w.prime(healthy.len()) {
            Ok(seen) => seen,
            Err(c) => return self.leave_segment(0, c),
        };
        healthy.iter().for_each(|&i| self.wire.wake(i));
        let deadline = now_ns() + PRIME_WAIT.as_nanos() as u64;
        loop {
            let Some(w) = self.futex.world.as_mut() else { return };
            match w.wait_replies(seen, deadline) {
                ReplyWake::Replies if w.replied() >= w.expected() => break self.futex.begun = true,
                ReplyWake::Replies => seen = w.replies_seen(),
                ReplyWake::TimedOut | ReplyWake::Interrupted => break,
                ReplyWake::Corrupt(c) => break self.leave_segment(0, c),
            }
        }
    }

    /// Futex path: takes the segment made for this run ([`make_segment`],
    /// before the raw floor, so the agents open and map it while they wait
    /// for their first tick, not in it), or says why there is none and
    /// goes on over the events path.
    pub(super) fn adopt_segment(&mut self, made: Option<Result<Segment, WakeError>>) {
        match made {
            Some(Ok(Segment { world, split, outside })) => {
                let n = self.links.len();
                (self.futex.split, self.futex.on_slot, self.futex.taken) = (split, vec![false; n], vec![0; n]);
                (self.futex.world, self.futex.outside) = (Some(world), outside);
            }
            Some(Err(e)) => {
                eprintln!("world: warning: before the first tick: {e}; the ticks go on over the events path");
                self.futex.off = true;
            }
            None => {}
        }
    }

    /// Futex path: whether the count fell short of commands that all came
    /// for [`UNCOUNTED_TICKS`] ticks in a row (some agent is not on this
    /// segment: it could not open it, or opened another file), judged on
    /// the tick just collected.
    fn last_tick_uncounted(&mut self) -> bool {
        // Before the first tick the count is the prime's, not a tick's.
        let Some(w) = self.futex.world.as_ref().filter(|w| !w.primed_last()) else { return false };
        let short = self.pending.is_empty() && w.replied() < w.expected();
        self.futex.uncounted = if short { self.futex.uncounted + 1 } else { 0 };
        self.futex.uncounted >= UNCOUNTED_TICKS
    }

    /// Futex path: the segment is corrupt (`c`, found at tick `k`): closes
    /// and removes it (its agents wake and go on over their events) and
    /// says so; the run goes on over the events path.
    fn leave_segment(&mut self, k: u64, c: Corrupt) {
        if let Some(w) = self.futex.world.take() {
            eprintln!(
                "world: warning: tick {k}: wake segment {}: {c}; the ticks go on over the events path",
                w.path().display()
            );
            w.close();
            self.futex.leaving = Some(w);
        }
        self.futex.off = true;
    }

    /// Futex path: pending agent i died mid-tick, so the others' last reply
    /// completes the count (else the world would sleep to the deadline);
    /// an agent outside the segment was never counted.
    pub(super) fn expect_fewer_replies(&mut self, i: usize) {
        let outside = self.futex.is_outside(i);
        if let Some(w) = self.futex.world.as_mut().filter(|_| !outside) {
            w.expect_fewer();
        }
    }

    /// Agent i's command in its slot of the segment, if a new one came and
    /// it is authentic (forged ones counted in `ledger`).
    pub(super) fn slot_command(&mut self, i: usize, k: u64, ledger: &mut Ledger) -> Option<Command> {
        if self.futex.is_outside(i) {
            return None;
        }
        let w = self.futex.world.as_ref().or(self.futex.leaving.as_ref())?;
        let c = w.read_command(i, self.futex.taken.get_mut(i)?)?;
        let c = self.wire.admit(i, k, c, ledger)?;
        self.futex.on_slot[i] = true;
        Some(c)
    }

    /// Agent i answers in its slot of the segment in use (not one left
    /// this tick), so nothing but forged or stale messages can come over
    /// its service.
    pub(super) fn slot_only(&self, i: usize) -> bool {
        self.futex.world.is_some() && self.futex.leaving.is_none() && self.futex.on_slot.get(i) == Some(&true)
    }

    /// A new process replaces agent i: its slot is emptied, and its samples
    /// go over its service too until it answers in the slot.
    pub(super) fn slot_restarted(&mut self, i: usize) {
        if let Some(w) = &self.futex.world {
            w.clear_slot(i);
        }
        if let (Some(on), Some(taken)) = (self.futex.on_slot.get_mut(i), self.futex.taken.get_mut(i)) {
            (*on, *taken) = (false, 0);
        }
    }

    /// Futex path, before agent i's sample goes out: the waves before
    /// agent i's have all their samples out: wake them, so they run on
    /// their CPUs while the world publishes the rest.
    pub(super) fn before_sample(&mut self, i: usize) {
        self.start_waves_before(wave_of(i, self.futex.split));
    }

    /// Futex path: every sample is out, wake the agents not woken yet.
    pub(super) fn start_wake(&mut self) {
        self.start_waves_before(WAVES);
    }

    /// Starts the waves not started yet below `wave` (an empty one is not
    /// woken: no system call).
    fn start_waves_before(&mut self, wave: usize) {
        let Some(w) = &mut self.futex.world else { return };
        let (split, n) = (self.futex.split, self.links.len());
        while self.futex.started < wave {
            if populated(self.futex.started, split, n) {
                w.start_wave(self.futex.started);
            }
            self.futex.started += 1;
        }
    }

    /// Futex path, once a tick whose commands are not all in: wakes the
    /// agents of its waves still asleep on the previous tick (the agent
    /// that was to wake its wave stopped first, [`WakeWorld::nudge`]) and
    /// counts them (`wake_nudged` of the run's figures). A no-op on the
    /// events path and after the first call of the tick.
    pub(super) fn nudge_sleepers(&mut self) {
        let Some(w) = &self.futex.world else { return };
        if !std::mem::replace(&mut self.futex.nudged, true) {
            self.timing.run.wake_nudged += w.nudge() as u64;
        }
    }

    /// How many agents answered in their slot of the segment (0 on the
    /// events path).
    pub fn agents_on_segment(&self) -> u64 {
        self.futex.on_slot.iter().filter(|&&on| on).count() as u64
    }

    /// Whether this tick's sleepers are still to be nudged (the futex path).
    pub(super) fn nudge_due(&self) -> bool {
        self.futex.world.is_some() && !self.futex.nudged
    }

    /// Whether every agent this wait is for is outside the segment
    /// ([`waits_on_events`]).
    fn awaits_outside_only(&self) -> bool {
        let outside = &self.futex.outside;
        if self.pending.is_empty() {
            let unanswered =
                (0..self.links.len()).filter(|&i| is_faulty(self.links[i].health()) && self.got[i].is_none());
            waits_on_events(outside, unanswered)
        } else {
            waits_on_events(outside, self.pending.iter().copied())
        }
    }

    /// One wait for commands: on the reply word (futex path) until the
    /// count is in, `deadline` [ns] (real time) or `timeout`; else, and
    /// when every agent awaited is outside the segment, on the per-agent
    /// events (the deadline's timer is among them).
    pub(super) fn wait_once(&mut self, deadline: u64, timeout: Duration) -> Wake {
        if self.futex.world.is_some() && self.awaits_outside_only() {
            return self.wire.waiter.wait(timeout);
        }
        let Some(w) = &mut self.futex.world else {
            // Commands may still come in a segment left this tick, with no
            // event: look at its slots every millisecond until the tick ends.
            let step = if self.futex.leaving.is_some() { timeout.min(LEAVING_POLL) } else { timeout };
            return self.wire.waiter.wait(step);
        };
        let until = (now_ns() + timeout.as_nanos() as u64).min(deadline);
        let woke = w.wait_replies(self.futex.seen, until);
        // Read before the commands are: a reply after it moves the word.
        self.futex.seen = w.replies_seen();
        // A corrupt segment: read the commands now (they may all be in),
        // then wait on the events.
        let replies = match woke {
            ReplyWake::Replies => true,
            ReplyWake::Corrupt(c) => {
                self.leave_segment(self.futex.tick, c);
                true
            }
            ReplyWake::TimedOut | ReplyWake::Interrupted => false,
        };
        let timer = self.o.mode == Mode::Realtime && now_ns() >= deadline;
        Wake { agents: Vec::new(), timer, interrupted: signals::requested().is_some(), replies }
    }
}
