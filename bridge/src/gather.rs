//! When a batch goes (docs/runtime.md §19): a bridge gathers one host's
//! entries of a tick and sends them as one message as soon as every agent
//! it expects has its entry for that tick, or [`GATHER`] after the first
//! entry came, whichever is first. An agent whose entry missed its batch
//! is not waited for again (its entries go out as they come, alone or with
//! others ready), until it is on time again or [`REFRESH`] batches later;
//! an entry of a tick already sent goes at once. An entry of a newer tick
//! than the one gathered ends that tick's wait (its missing agents took the
//! newer sample and will not answer it): the gathered entries go at once,
//! and the newer entry opens its own tick's batch, so the agents answering
//! it are gathered as usual (sent along with the old tick's entries, the
//! newer tick's batch waited out for agents whose entries had already
//! gone, one tick after another). Real-time semantics are
//! the world's: a late command is applied when it lands, the last one
//! held meanwhile.

use std::time::{Duration, Instant};

use safeswarm_wire::messages::{Command, CommandStatus, Sensing, SensingKind};

/// Longest a batch waits for the entries of agents it expects after its
/// first entry came [ms] (default 1: WaitSet timeouts are whole
/// milliseconds).
pub const GATHER: Duration = Duration::from_millis(1);
/// Batches after which every live agent is expected again (default 64).
pub const REFRESH: u32 = 64;

/// How far past the open tick an entry may be and still be held back to
/// open its own batch [ticks] (default 2: an agent's answers come a tick
/// apart, or two when it skipped one). One further ahead (a program's
/// future tick, which the world rejects) goes along with the open batch at
/// once, as it did before entries were held back: it opens no batch, so it
/// cannot make every later entry look late.
pub const AHEAD: u64 = 2;

/// Whether `round` is more than [`AHEAD`] ticks past `open`, in the same
/// phase (a new phase's first tick is no tick ahead of the last phase's).
fn far_ahead(round: u64, open: u64) -> bool {
    round >> 56 == open >> 56 && round > open.saturating_add(AHEAD)
}

/// A run's phases in the order they come; each counts its ticks from 0.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u64)]
pub enum Phase {
    /// An agent's hello command.
    Hello = 0,
    /// The raw floor's echoes (`world stress`).
    Echo = 1,
    /// The run's ticks and the stop.
    Run = 2,
}

impl Phase {
    /// Of a sensing sample.
    #[must_use]
    pub fn of_sensing(s: &Sensing) -> Self {
        if s.kind == SensingKind::Echo as u32 { Self::Echo } else { Self::Run }
    }

    /// Of a command.
    #[must_use]
    pub fn of_command(c: &Command) -> Self {
        match c.status {
            x if x == CommandStatus::Hello as u32 => Self::Hello,
            x if x == CommandStatus::Echo as u32 => Self::Echo,
            _ => Self::Run,
        }
    }

    /// The round a gather orders entries by: the phase, then the tick.
    #[must_use]
    pub fn round(self, tick: u64) -> u64 {
        ((self as u64) << 56) | (tick & ((1 << 56) - 1))
    }
}

/// One host's entries of one direction, `E` each.
#[derive(Debug)]
pub struct Gather<E> {
    /// Per agent (its index on the host): waited for.
    expected: Vec<bool>,
    /// Per agent: still running (an agent known gone is never waited for).
    alive: Vec<bool>,
    /// Per agent: has its entry of the open tick.
    have: Vec<bool>,
    /// The tick gathered, and when its first entry came.
    open: Option<(u64, Instant)>,
    /// The newest tick sent.
    sent: Option<u64>,
    /// An entry that must go now (late, or of a newer tick than the open one).
    urgent: bool,
    /// The next batch's entries, each with its round.
    entries: Vec<(usize, u64, E)>,
    /// Entries of a tick newer than the open one, held for the next batch
    /// (each with its round and arrival).
    next: Vec<(usize, u64, E, Instant)>,
    /// The batch goes out of order (an older tick's entry): it says nothing
    /// of who is on time, so who is expected stays as it was.
    keep_expected: bool,
    batches: u32,
}

impl<E> Gather<E> {
    /// The gatherer of `agents` agents, each expected.
    #[must_use]
    pub fn new(agents: usize) -> Self {
        Self {
            expected: vec![true; agents],
            alive: vec![true; agents],
            have: vec![false; agents],
            open: None,
            sent: None,
            urgent: false,
            entries: Vec::with_capacity(agents),
            next: Vec::new(),
            keep_expected: false,
            batches: 0,
        }
    }

    /// Agent `j`'s entry of `tick` (a [`Phase::round`]), arrived `now`;
    /// `must_go` sends it at once (a stop).
    pub fn offer(&mut self, j: usize, tick: u64, e: E, now: Instant, must_go: bool) {
        let late = self.sent.is_some_and(|s| tick <= s);
        if must_go {
            // A stop never overtakes an entry held back: it goes after it.
            self.entries.extend(self.next.drain(..).map(|(j, r, e, _)| (j, r, e)));
        } else if self.next.iter().any(|(m, ..)| *m == j) {
            // Behind the agent's own entry held back, whatever it is.
            self.urgent = true;
            self.next.push((j, tick, e, now));
            return;
        }
        self.urgent |= must_go || late;
        match self.open {
            Some((t, at)) if tick < t && !far_ahead(t, tick) => self.before_open(j, tick, (t, at), (late, now)),
            _ if late => {}
            Some((t, _)) if tick > t && !must_go && !far_ahead(tick, t) => {
                self.urgent = true;
                self.next.push((j, tick, e, now));
                return;
            }
            None => self.open_at(j, tick, now),
            Some((t, _)) if t == tick => self.have[j] = true,
            // The open tick is a program's future tick: this one is the batch's.
            Some((t, at)) if far_ahead(t, tick) => self.open_at(j, tick, at),
            // Too far ahead of the open tick: along with this batch, at once.
            Some(_) => self.urgent = true,
        }
        self.entries.push((j, tick, e));
    }

    /// Opens the batch of `tick` (first entry at `at`) with agent `j`'s.
    fn open_at(&mut self, j: usize, tick: u64, at: Instant) {
        self.open = Some((tick, at));
        self.have.fill(false);
        self.have[j] = true;
    }

    /// Agent `j`'s entry of a tick older than the open one (`open`): late,
    /// or not sent yet. It goes now, without the open tick's entries, which
    /// are held back to reopen their batch as it was (sent along, they made
    /// every later entry of their tick look late); who is expected stays.
    fn before_open(&mut self, j: usize, tick: u64, open: (u64, Instant), (late, now): (bool, Instant)) {
        let (held, rest): (Vec<_>, Vec<_>) =
            std::mem::take(&mut self.entries).into_iter().partition(|(_, r, _)| *r == open.0);
        self.entries = rest;
        self.next.splice(0..0, held.into_iter().map(|(m, r, e)| (m, r, e, open.1)));
        self.open = None;
        self.have.fill(false);
        if !late {
            self.open_at(j, tick, now);
        }
        (self.urgent, self.keep_expected) = (true, true);
    }

    /// Agent `j` is gone: never waited for again.
    pub fn gone(&mut self, j: usize) {
        self.alive[j] = false;
        self.expected[j] = false;
    }

    fn complete(&self) -> bool {
        self.expected.iter().zip(&self.have).all(|(e, h)| !e || *h)
    }

    /// Whether the entries gathered must go now.
    #[must_use]
    pub fn due(&self, now: Instant) -> bool {
        !self.entries.is_empty()
            && (self.urgent || self.complete() || self.open.is_some_and(|(_, t)| now.duration_since(t) >= GATHER))
    }

    /// How long until [`Gather::due`] turns true by itself, if entries wait.
    #[must_use]
    pub fn wait(&self, now: Instant) -> Option<Duration> {
        self.open.map(|(_, t)| GATHER.saturating_sub(now.duration_since(t)))
    }

    /// The entries gathered (each with its agent's index), in arrival order;
    /// who is expected next follows from who made this batch. Entries of a
    /// newer tick held back ([`Gather::offer`]) then open the next batch.
    pub fn take(&mut self) -> Vec<(usize, E)> {
        if let Some((tick, _)) = self.open.take() {
            let complete = self.complete();
            if !std::mem::take(&mut self.keep_expected) {
                for (e, h) in self.expected.iter_mut().zip(&self.have) {
                    *e = if complete { *e || *h } else { *h };
                }
            }
            self.sent = Some(self.sent.map_or(tick, |s| s.max(tick)));
            self.batches += 1;
            if self.batches.is_multiple_of(REFRESH) {
                self.expected.clone_from(&self.alive);
            }
        }
        self.have.fill(false);
        (self.urgent, self.keep_expected) = (false, false);
        let taken = std::mem::take(&mut self.entries).into_iter().map(|(j, _, e)| (j, e)).collect();
        let mut next = std::mem::take(&mut self.next);
        // The oldest tick first (stable: an agent's own entries keep their order).
        next.sort_by_key(|(_, tick, _, _)| *tick);
        for (j, tick, e, at) in next {
            self.offer(j, tick, e, at, false);
        }
        taken
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ids<E>(v: &[(usize, E)]) -> Vec<usize> {
        v.iter().map(|(j, _)| *j).collect()
    }

    #[test]
    fn a_batch_goes_when_every_expected_entry_came() {
        let (mut g, t) = (Gather::new(3), Instant::now());
        g.offer(0, 1, (), t, false);
        g.offer(2, 1, (), t, false);
        assert!(!g.due(t), "agent 1 is expected");
        g.offer(1, 1, (), t, false);
        assert!(g.due(t));
        assert_eq!(ids(&g.take()), [0, 2, 1]);
        assert!(!g.due(t + GATHER), "nothing left");
    }

    #[test]
    fn a_late_agent_is_not_waited_for_until_it_is_on_time_again() {
        let (mut g, t) = (Gather::new(2), Instant::now());
        g.offer(0, 1, (), t, false);
        assert!(!g.due(t) && g.due(t + GATHER), "waits GATHER at most");
        assert_eq!(ids(&g.take()), [0]);
        // Agent 1's late entry of tick 1 goes at once, alone.
        g.offer(1, 1, (), t, false);
        assert!(g.due(t));
        assert_eq!(ids(&g.take()), [1]);
        // Tick 2: agent 0 alone is expected.
        g.offer(0, 2, (), t, false);
        assert!(g.due(t));
        g.take();
        // Tick 3: agent 1 makes it with agent 0 and is expected again.
        g.offer(1, 3, (), t, false);
        g.offer(0, 3, (), t, false);
        g.take();
        g.offer(0, 4, (), t, false);
        assert!(!g.due(t), "agent 1 is expected again");
    }

    #[test]
    fn a_gone_agent_is_never_waited_for_and_refresh_expects_the_others() {
        let (mut g, t) = (Gather::new(2), Instant::now());
        g.gone(1);
        for tick in 1..=u64::from(REFRESH) + 1 {
            g.offer(0, tick, (), t, false);
            assert!(g.due(t), "tick {tick}");
            g.take();
        }
        let (mut g, t) = (Gather::new(2), Instant::now());
        g.offer(0, 1, (), t, false);
        g.take();
        for tick in 2..=u64::from(REFRESH) {
            g.offer(0, tick, (), t, false);
            assert!(g.due(t), "agent 1 not expected at tick {tick}");
            g.take();
        }
        g.offer(0, 100, (), t, false);
        assert!(!g.due(t), "expected again after REFRESH batches");
    }

    #[test]
    fn the_ticks_after_the_floor_are_not_late() {
        let (mut g, t) = (Gather::new(2), Instant::now());
        for j in 0..2 {
            g.offer(j, Phase::Echo.round(900), (), t, false);
        }
        g.take();
        g.offer(0, Phase::Run.round(0), (), t, false);
        assert!(!g.due(t), "tick 0 of the run comes after echo 900: agent 1 is waited for");
    }

    #[test]
    fn a_stop_or_a_newer_tick_goes_at_once() {
        let (mut g, t) = (Gather::new(2), Instant::now());
        g.offer(0, 1, (), t, true);
        assert!(g.due(t));
        g.take();
        g.offer(0, 2, (), t, false);
        g.offer(0, 3, (), t, false);
        assert!(g.due(t), "tick 2 is not waited for past tick 3");
        assert_eq!(ids(&g.take()), [0], "tick 2's entry alone");
        assert!(g.due(t), "tick 3 opened with the only agent expected");
        assert_eq!(ids(&g.take()), [0]);
    }

    /// Four agents; at tick 10 agents 0 and 2 skip to tick 11 (they took
    /// the newer sample). Tick 10 goes as soon as tick 11 shows up, and
    /// tick 11 is gathered on its own: it goes when the agents that
    /// answered tick 10 answer it, not a whole GATHER (or a tick) later.
    /// Rows: (agent, tick, due after it, the batch taken then).
    #[test]
    fn a_newer_tick_ends_the_wait_and_opens_its_own_batch() {
        let (mut g, t) = (Gather::new(4), Instant::now());
        let rows: [(usize, u64, bool, &[usize]); 7] = [
            (1, 10, false, &[]),
            (3, 10, false, &[]),
            (0, 11, true, &[1, 3]),
            (2, 11, false, &[]),
            (1, 11, false, &[]),
            (3, 11, true, &[0, 2, 1, 3]),
            (0, 12, false, &[]),
        ];
        for (i, &(j, tick, due, batch)) in rows.iter().enumerate() {
            g.offer(j, tick, (), t, false);
            assert_eq!(g.due(t), due, "row {i}: agent {j}, tick {tick}");
            if due {
                assert_eq!(ids(&g.take()), batch, "row {i}");
            }
        }
        assert_eq!(g.open.map(|o| o.0), Some(12), "tick 12 gathered next");
    }

    /// A stop that comes while an entry of agent 0's newer tick is held
    /// back goes after it, in the same batch: the joined host keeps the
    /// newest sample, and it must be the stop.
    #[test]
    fn a_stop_never_overtakes_a_held_back_entry() {
        let (mut g, t) = (Gather::new(2), Instant::now());
        g.offer(0, 10, 'a', t, false);
        g.offer(0, 11, 'b', t, false);
        g.offer(0, 12, 's', t, true);
        assert!(g.due(t));
        assert_eq!(g.take().iter().map(|(_, e)| *e).collect::<String>(), "abs");
        assert!(!g.due(t + GATHER), "nothing held back");
    }

    /// An entry far ahead of the open tick (a program's future tick) goes
    /// along at once and opens nothing: the next ticks are gathered as
    /// before, not all taken for late. An older, unsent tick's entry also
    /// goes at once, and held-back entries reopen oldest first.
    #[test]
    fn a_far_future_or_an_older_entry_goes_at_once_and_moves_nothing() {
        let (mut g, t) = (Gather::new(2), Instant::now());
        g.offer(0, 10, (), t, false);
        g.offer(1, 10 + AHEAD + 1, (), t, false);
        assert!(g.due(t));
        assert_eq!(ids(&g.take()), [0, 1], "along with tick 10");
        assert_eq!(g.sent, Some(10), "the future tick moved nothing");
        g.offer(0, 11, (), t, false);
        assert_eq!(g.open.map(|o| o.0), Some(11), "tick 11 is gathered, not taken for late");
        let (mut g, t) = (Gather::new(3), Instant::now());
        g.offer(0, 9, (), t, false);
        g.take();
        g.offer(0, 10, (), t, false);
        g.offer(1, 11, (), t, false);
        g.offer(2, 10, (), t, false);
        assert!(g.due(t));
        assert_eq!(ids(&g.take()), [0, 2], "tick 10, agent 1's tick 11 held back");
        g.offer(1, 10, (), t, false);
        assert!(g.due(t), "tick 10 was sent: agent 1's late entry goes at once");
        let (mut g, t) = (Gather::new(3), Instant::now());
        for j in 0..3 {
            g.offer(j, 9, (), t, false);
        }
        g.take();
        g.offer(0, 11, (), t, false);
        assert!(!g.due(t), "tick 11 waits for agents 1 and 2");
        g.offer(1, 10, (), t, false);
        assert!(g.due(t), "tick 10, older than the open tick and not sent, goes at once");
        let (mut g, t) = (Gather::new(3), Instant::now());
        g.offer(0, 20, (), t, false);
        g.offer(1, 22, (), t, false);
        g.offer(2, 21, (), t, false);
        assert_eq!(ids(&g.take()), [0], "tick 20 alone");
        assert_eq!(g.open.map(|o| o.0), Some(21), "tick 21 reopens first");
    }

    /// Everything `g` sends now, batch after batch (as the callers do).
    fn drain<E>(g: &mut Gather<E>, t: Instant) -> Vec<Vec<(usize, E)>> {
        let mut out = Vec::new();
        while g.due(t) {
            out.push(g.take());
        }
        out
    }

    /// An agent's entries leave in the order they came: ticks 11 and 12
    /// held back, 13 (far ahead) behind them, not before.
    #[test]
    fn an_agents_entries_leave_in_their_order() {
        let (mut g, t) = (Gather::new(2), Instant::now());
        g.offer(1, 10, 10, t, false);
        for k in 10..=13 {
            g.offer(0, k, k, t, false);
        }
        let of_0: Vec<u64> = drain(&mut g, t).concat().into_iter().filter(|(j, _)| *j == 0).map(|(_, k)| k).collect();
        assert_eq!(of_0, [10, 11, 12, 13]);
    }

    /// A program's future tick that opened the batch does not become the
    /// batch's tick: the next real tick is, and what was sent stays it.
    #[test]
    fn a_future_tick_that_opened_the_batch_gives_way_to_the_real_one() {
        let (mut g, t) = (Gather::new(2), Instant::now());
        g.offer(0, 10, (), t, false);
        g.offer(1, 10, (), t, false);
        g.take();
        g.offer(1, 500, (), t, false);
        g.offer(0, 11, (), t, false);
        assert!(!g.due(t), "tick 11 waits for agent 1");
        g.offer(1, 11, (), t, false);
        assert_eq!(ids(&g.take()), [1, 0, 1]);
        assert_eq!(g.sent, Some(11));
    }

    /// Entries of older ticks (one not sent, one late) go alone and leave
    /// the open tick's batch as it was: tick 11 goes whole, once, and every
    /// agent is still expected.
    #[test]
    fn an_older_entry_goes_alone_and_the_open_batch_stays_whole() {
        let (mut g, t) = (Gather::new(3), Instant::now());
        for j in 0..3 {
            g.offer(j, 9, (), t, false);
        }
        g.take();
        g.offer(0, 11, (), t, false);
        g.offer(1, 10, (), t, false);
        assert_eq!(drain(&mut g, t).iter().map(|b| ids(b)).collect::<Vec<_>>(), [vec![1]]);
        g.offer(2, 10, (), t, false);
        assert_eq!(drain(&mut g, t).iter().map(|b| ids(b)).collect::<Vec<_>>(), [vec![2]], "late: alone");
        g.offer(1, 11, (), t, false);
        assert!(!g.due(t), "tick 11 waits for agent 2");
        g.offer(2, 11, (), t, false);
        assert_eq!(drain(&mut g, t).iter().map(|b| ids(b)).collect::<Vec<_>>(), [vec![0, 1, 2]]);
        g.offer(0, 12, (), t, false);
        assert!(!g.due(t), "every agent still expected at tick 12");
    }

    /// The run's first tick after the floor's echoes is not "far ahead" of
    /// an echo (another phase): it is held back and opens its own batch.
    #[test]
    fn a_new_phase_is_no_tick_ahead() {
        let (mut g, t) = (Gather::new(2), Instant::now());
        g.offer(0, Phase::Echo.round(900), (), t, false);
        g.offer(1, Phase::Run.round(0), (), t, false);
        assert_eq!(ids(&g.take()), [0], "the echo alone");
        assert_eq!(g.open.map(|o| o.0), Some(Phase::Run.round(0)));
    }

    /// Both agents' entries of tick 11 came while tick 10 waited for agent
    /// 1: taking tick 10 leaves tick 11 complete, due at once (the callers
    /// send while due, not once per wake-up: a waiting batch would sit
    /// until the next tick's entries woke them).
    #[test]
    fn the_batch_after_a_held_back_tick_can_be_due_at_once() {
        let (mut g, t) = (Gather::new(2), Instant::now());
        g.offer(0, 10, (), t, false);
        g.offer(0, 11, (), t, false);
        g.offer(1, 11, (), t, false);
        assert!(g.due(t));
        assert_eq!(ids(&g.take()), [0]);
        assert!(g.due(t), "tick 11 is complete");
        assert_eq!(ids(&g.take()), [0, 1]);
        assert!(!g.due(t + GATHER), "nothing left");
    }
}
