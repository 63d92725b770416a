//! Where a joined host's sensing batches wait for its down thread
//! (docs/runtime.md §19). Host A sends a host's entries of one tick as one
//! batch when they come together, but as several when some come late
//! (`crate::gather`): up to one per agent and tick, and the stops likewise.
//! So the queue is sized per agent, and in lockstep it never drops: the
//! world waits for every agent's command, so a lost batch is a tick its
//! agents never see (the world takes them over after the agent timeout).

use std::time::Duration;

use zenoh::Wait as _;
use zenoh::handlers::{FifoChannel, FifoChannelHandler, RingChannel, RingChannelHandler};
use zenoh::pubsub::Subscriber;
use zenoh::sample::Sample;

use crate::link::{self, LinkError};

/// Sensing batches queued per agent of this host in lockstep (default 4:
/// one batch per agent is the most a tick sends, and its stop another).
/// A full queue holds Zenoh's receiving thread, so host A's `Block`
/// publisher waits: nothing is lost.
pub const LOCKSTEP_FIFO: usize = 4;

/// A joined host's sensing subscription: a FIFO in lockstep, a ring of
/// [`link::SENSING_RING`] batches per agent (newest win) in real time.
pub enum Inbox {
    /// Lockstep: every batch, in order.
    Fifo(Subscriber<FifoChannelHandler<Sample>>),
    /// Real time: the newest batches.
    Ring(Subscriber<RingChannelHandler<Sample>>),
}

impl Inbox {
    /// Subscribes to `key` for `agents` agents.
    ///
    /// # Errors
    /// Zenoh cannot declare the subscriber.
    pub fn declare(session: &zenoh::Session, key: String, agents: usize, lockstep: bool) -> Result<Self, LinkError> {
        let z = |e: zenoh::Error| LinkError::Zenoh(e.to_string());
        let n = agents.max(1);
        let sub = session.declare_subscriber(key);
        Ok(if lockstep {
            Self::Fifo(sub.with(FifoChannel::new(LOCKSTEP_FIFO * n)).wait().map_err(z)?)
        } else {
            Self::Ring(sub.with(RingChannel::new(link::SENSING_RING * n)).wait().map_err(z)?)
        })
    }

    /// The next batch, waiting at most `timeout`.
    pub fn recv_timeout(&self, timeout: Duration) -> Option<Sample> {
        match self {
            Self::Fifo(s) => s.recv_timeout(timeout).ok().flatten(),
            Self::Ring(s) => s.recv_timeout(timeout).ok().flatten(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A session of its own, listening nowhere: its puts reach its own
    /// subscribers.
    fn session() -> zenoh::Session {
        let mut c = zenoh::Config::default();
        c.insert_json5("scouting/multicast/enabled", "false").expect("config");
        c.insert_json5("listen/endpoints", "[]").expect("config");
        zenoh::open(c).wait().expect("a local session")
    }

    /// The batches waiting after `sent` puts on `inbox`'s key, unread.
    fn kept(s: &zenoh::Session, inbox: &Inbox, sent: u8) -> Vec<u8> {
        let p = s.declare_publisher("ssw/test/s").wait().expect("publisher");
        for b in 0..sent {
            p.put(vec![b]).wait().expect("put");
        }
        let mut got = Vec::new();
        while let Some(x) = inbox.recv_timeout(Duration::from_millis(200)) {
            got.push(x.payload().to_bytes()[0]);
        }
        got
    }

    /// One tick of 4 agents split into a batch per agent, unread by a busy
    /// down thread: in lockstep every one is delivered (a ring of 2 per host
    /// kept the last 2, and agents 0 and 1 never saw the tick).
    #[test]
    fn a_tick_split_into_a_batch_per_agent_is_kept_whole() {
        let s = session();
        let lockstep = Inbox::declare(&s, "ssw/test/s".into(), 4, true).expect("inbox");
        assert_eq!(kept(&s, &lockstep, 4), [0, 1, 2, 3]);
        drop(lockstep);
        let real_time = Inbox::declare(&s, "ssw/test/s".into(), 4, false).expect("inbox");
        assert_eq!(kept(&s, &real_time, 4), [0, 1, 2, 3], "a ring of SENSING_RING per agent");
        assert_eq!(kept(&s, &real_time, 9), [1, 2, 3, 4, 5, 6, 7, 8], "newest win past it");
        let _ = s.close().wait();
    }
}
