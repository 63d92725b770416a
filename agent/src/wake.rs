//! The agent's side of the futex wake path (`--wake futex`, docs/runtime.md,
//! "One wake-up each way"): once the world's first tick has begun, the agent
//! sleeps on the segment's tick word instead of its sensing listener, and
//! counts itself in after each command. Before that (connection, raw floor)
//! it waits on its events like any agent.

use std::io::ErrorKind;

use safeswarm_interfaces::RunName;
use safeswarm_interfaces::clock::now_ns;
use safeswarm_interfaces::wake::{TickWake, WakeAgent, WakeError, generation_of};

use crate::node::POLL;

/// What one wait on the tick word saw.
pub(crate) enum Waited {
    /// A new tick or a time-out: read the sensing subscriber.
    Look,
    /// The world asked every agent to stop.
    Stop,
}

/// The futex path's state of one agent.
pub(crate) struct TickWaker {
    run: RunName,
    id: usize,
    segment: Option<WakeAgent>,
    seen: Option<u32>,
}

impl TickWaker {
    /// For agent `id` of run `run` (the segment is opened once the world
    /// has made it).
    pub(crate) fn new(run: RunName, id: usize) -> Self {
        Self { run, id, segment: None, seen: None }
    }

    /// The segment, opened on first use; `None` while the world has not
    /// made it yet.
    ///
    /// # Errors
    /// The file exists but is not a segment this agent can trust.
    fn segment(&mut self) -> Result<Option<&WakeAgent>, WakeError> {
        if self.segment.is_none() {
            match WakeAgent::open(&self.run, self.id) {
                Ok(s) => self.segment = Some(s),
                Err(WakeError::File { source, .. }) if source.kind() == ErrorKind::NotFound => return Ok(None),
                Err(e) => return Err(e),
            }
        }
        Ok(self.segment.as_ref())
    }

    /// Whether the agent sleeps on the tick word (the segment is open), so
    /// its sensing events are no longer sent.
    pub(crate) fn on_segment(&self) -> bool {
        self.segment.is_some()
    }

    /// Waits up to [`POLL`] for the next tick; `None`: the ticks have not
    /// begun (the world makes the segment just before its first tick's
    /// samples), wait on the events instead. The first call on the segment
    /// returns at once, so a sample already published is read.
    ///
    /// # Errors
    /// As [`TickWaker::segment`].
    pub(crate) fn wait(&mut self) -> Result<Option<Waited>, WakeError> {
        let seen = self.seen;
        let Some(s) = self.segment()? else { return Ok(None) };
        let Some(seen) = seen else {
            self.seen = Some(s.generation());
            return Ok(Some(Waited::Look));
        };
        let waited = match s.wait_tick(seen, now_ns() + POLL.as_nanos() as u64) {
            TickWake::Tick(g) => {
                self.seen = Some(g);
                Waited::Look
            }
            TickWake::Stop => Waited::Stop,
            TickWake::TimedOut | TickWake::Interrupted => Waited::Look,
        };
        Ok(Some(waited))
    }

    /// Counts the agent's reply to tick `tick` in (after its command is
    /// published).
    ///
    /// # Errors
    /// As [`TickWaker::segment`].
    pub(crate) fn replied(&mut self, tick: u64) -> Result<(), WakeError> {
        if let Some(s) = self.segment()? {
            s.replied(generation_of(tick));
        }
        Ok(())
    }
}
