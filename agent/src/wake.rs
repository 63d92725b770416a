//! The agent's side of the futex wake path (`--wake futex`, docs/runtime.md,
//! "One wake-up each way"): once the world's first tick has begun, the agent
//! sleeps on the segment's tick word instead of its sensing listener, and
//! counts itself in after each command. Before that (connection, raw floor)
//! it waits on its events like any agent, and so it does for the rest of
//! the run once the segment cannot be used (it will not open, or it was
//! found corrupt or closed: §18 "What is checked in the segment"). Nothing
//! in the segment makes the agent stop: only the world's sealed `Stop`
//! sample does.

use std::io::ErrorKind;

use safeswarm_os::clock::now_ns;
use safeswarm_wire::RunName;
use safeswarm_wire::messages::{Command, Sensing};
use safeswarm_wire::wake::{Corrupt, PRIME, TickWake, UNDRIVEN_TICKS, WakeAgent, WakeError, generation_of};

use crate::node::POLL;

/// The futex path's state of one agent.
pub(crate) struct TickWaker {
    run: RunName,
    id: usize,
    agents: usize,
    segment: Option<WakeAgent>,
    /// The segment just left, kept for one last look at this agent's slot:
    /// the world may have written the tick's sample there before it (or
    /// this agent) closed the segment.
    parting: Option<WakeAgent>,
    seen: Option<u32>,
    /// The segment could not be used: the events path for the rest of the
    /// run.
    off: bool,
    /// The last wait on the tick word timed out.
    timed_out: bool,
    /// A tick word of the segment has moved: the ticks are on it.
    begun: bool,
    /// Ticks in a row answered after a time-out that the word never showed.
    undriven: u32,
}

impl TickWaker {
    /// For agent `id` of the `agents` agents of run `run` (the segment is
    /// opened once the world has made it).
    pub(crate) fn new(run: RunName, id: usize, agents: usize) -> Self {
        Self {
            run,
            id,
            agents,
            segment: None,
            parting: None,
            seen: None,
            off: false,
            timed_out: false,
            begun: false,
            undriven: 0,
        }
    }

    /// The segment once its ticks have begun; `None` while the world has
    /// not made it yet or no tick word has moved (the world makes it before
    /// the raw floor, whose samples come on the events; the agent opens and
    /// maps it meanwhile), or once the agent has left it. A file that is
    /// there but cannot be trusted sends the agent to the events path.
    fn segment(&mut self) -> Option<&mut WakeAgent> {
        if self.segment.is_none() && !self.off {
            match WakeAgent::open(&self.run, self.id, self.agents) {
                Ok(s) => self.segment = Some(s),
                Err(WakeError::File { source, .. }) if source.kind() == ErrorKind::NotFound => {}
                // Made outside the segment (not the world's own program, to the
                // world): on the events, as the world expects; nothing to say.
                Err(WakeError::Outside { .. }) => self.leave(None),
                Err(e) => self.leave(Some(e.to_string())),
            }
        }
        if !self.begun {
            self.begun = self.segment.as_ref().is_some_and(|s| s.generation() != 0);
        }
        self.segment.as_mut().filter(|_| self.begun)
    }

    /// Goes on over the events path for good, saying why (`None`: the
    /// world closed the segment, the normal end).
    fn leave(&mut self, warning: Option<String>) {
        if let Some(s) = self.segment.take() {
            s.abandon();
            self.parting = Some(s);
        }
        if let Some(why) = warning.filter(|_| !self.off) {
            // One line, one write: the agents share the world's stderr.
            let line = format!("agent {}: warning: {why}; waiting on the events path from now on\n", self.id);
            let _ = std::io::Write::write_all(&mut std::io::stderr(), line.as_bytes());
        }
        self.off = true;
    }

    /// The tick loop has begun (the agent acts on a tick sample): from its
    /// next wait on, the agent sleeps on its tick word, even if the world
    /// has not moved it yet (it may still be publishing this tick's other
    /// samples; the word then moves and wakes the agent, nothing is lost).
    pub(crate) fn begin(&mut self) {
        self.begun = true;
    }

    /// Whether the agent sleeps on the tick word (the segment is open), so
    /// its sensing events are no longer sent.
    pub(crate) fn on_segment(&self) -> bool {
        self.begun && self.segment.is_some()
    }

    /// Waits up to [`POLL`] for the next tick; `false`: wait on the events
    /// instead (the ticks have not begun, the world makes the segment just
    /// before its first tick's samples, or the agent left the segment). The
    /// first call on the segment, and the call that leaves it, return at
    /// once, so a sample already published is read.
    pub(crate) fn wait(&mut self) -> bool {
        let seen = self.seen;
        let Some(s) = self.segment() else { return false };
        let Some(seen) = seen else {
            let g = s.generation();
            // Before the first tick the world waits for every agent to be
            // on the segment (docs/runtime.md §18, "Onto the segment
            // before the first tick").
            if g == PRIME {
                s.replied(PRIME);
            }
            self.seen = Some(g);
            return true;
        };
        let waited = s.wait_tick(seen, now_ns() + POLL.as_nanos() as u64);
        self.timed_out = waited == TickWake::TimedOut;
        match waited {
            TickWake::Tick(g) => self.seen = Some(g),
            TickWake::TimedOut | TickWake::Interrupted => {}
            TickWake::Corrupt(Corrupt::Closed) => self.leave(None),
            TickWake::Corrupt(c) => {
                let path = safeswarm_wire::wake::path(&self.run);
                self.leave(Some(format!("wake segment {}: {c}", path.display())));
            }
        }
        true
    }

    /// Copies the world's new sample in this agent's slot of the segment
    /// into `into`, if the agent is on the segment and one came; whether
    /// it did (docs/runtime.md §18, "The samples in the segment").
    pub(crate) fn read_slot(&mut self, into: &mut Sensing) -> bool {
        if let Some(s) = self.segment.as_mut() {
            return s.read_sensing(into);
        }
        self.parting.take().is_some_and(|mut s| s.read_sensing(into))
    }

    /// Writes the sealed command `c` into this agent's slot, if it is still
    /// on the segment; whether it did (else it goes over iceoryx2).
    pub(crate) fn write_slot(&self, c: &Command) -> bool {
        self.segment.as_ref().filter(|_| self.begun).map(|s| s.write_command(c)).is_some()
    }

    /// Whether the agent's command goes without its event, counted in on
    /// the segment instead ([`TickWaker::replied`]); opens the segment if
    /// the world has made it.
    pub(crate) fn counts_in(&mut self) -> bool {
        self.segment().is_some()
    }

    /// The agent leaves this tick unanswered on purpose (the `mute` test
    /// fault): its next wake-ups are not a storm, as after a reply, and
    /// nothing is counted in.
    pub(crate) fn left_unanswered(&mut self) {
        if let Some(s) = self.segment.as_mut() {
            s.left_unanswered();
        }
    }

    /// Counts the agent's reply to tick `tick` in (after its command is
    /// published without its event). A tick that came while the word stood
    /// still ([`UNDRIVEN_TICKS`] in a row) sends the agent to its events:
    /// nobody drives the segment it has.
    pub(crate) fn replied(&mut self, tick: u64) {
        let (g, timed_out) = (generation_of(tick), std::mem::take(&mut self.timed_out));
        let Some(s) = self.segment() else { return };
        let still = timed_out && s.generation() != g;
        s.replied(g);
        self.undriven = if still { self.undriven + 1 } else { 0 };
        if self.undriven >= UNDRIVEN_TICKS {
            let path = safeswarm_wire::wake::path(&self.run);
            let c = Corrupt::Undriven { ticks: self.undriven };
            self.leave(Some(format!("wake segment {}: {c}", path.display())));
        }
    }
}
