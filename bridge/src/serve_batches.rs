//! Host A's side of the batches (docs/runtime.md §19): each tick's sensing
//! samples of a joined host's agents go out as one message to that host
//! ([`SensingOut`]), and each host's command batch is checked and its
//! commands published on their agents' services ([`CommandsIn`]).

use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use safeswarm_os::clock::now_ns;
use safeswarm_wire::messages::{Command, Sensing, SensingKind};
use zenoh::Wait as _;
use zenoh::qos::CongestionControl;

use crate::batch::{self, BatchError, HostKey, Kind, Writer};
use crate::claims::Claims;
use crate::gather::{Gather, Phase};
use crate::link::{self, Keys};
use crate::wire::Stamps;
use crate::{BridgeError, POLL};

/// One joined host's sensing, gathered and sent.
struct HostOut {
    number: u32,
    key: HostKey,
    /// Host A's index (in `--remote` order) of each of its agents.
    slots: Vec<usize>,
    gather: Gather<Sensing>,
    stops: StopsSent,
    publisher: zenoh::pubsub::Publisher<'static>,
}

impl HostOut {
    /// The batch of the entries gathered, with the stops sent before
    /// ([`StopsSent`]); whether it carries a stop.
    fn batch(&mut self, ids: &[usize]) -> (Vec<u8>, bool) {
        let entries = self.gather.take();
        let again = self.stops.again(&entries);
        let mut w = Writer::new(Kind::Sensing, self.number, now_ns(), entries.len() + again.len());
        for (n, s) in entries.iter().chain(&again) {
            w.sensing(ids[self.slots[*n]], s);
        }
        (w.finish(&self.key), self.stops.any())
    }
}

/// One host's stops sent, per agent (its index on the host). The joined
/// host keeps only its newest batches in real time, and a tick's or the
/// stops' entries may go in several: so every batch after an agent's stop
/// carries that stop again, and the newest batch has every stop so far.
#[derive(Debug, Clone, Default)]
struct StopsSent(Vec<Option<Sensing>>);

impl StopsSent {
    fn new(agents: usize) -> Self {
        Self(vec![None; agents])
    }

    /// Takes in the stops among `entries` (the next batch's); the stops
    /// sent before that it must carry again.
    fn again(&mut self, entries: &[(usize, Sensing)]) -> Vec<(usize, Sensing)> {
        for (n, s) in entries {
            if s.kind == SensingKind::Stop as u32 {
                self.0[*n] = Some(*s);
            }
        }
        // Carried again unless the agent's last entry in this batch is its
        // stop: a tick entry after it would be newest on the joined host.
        let carried = |n: usize| {
            entries.iter().rev().find(|(m, _)| *m == n).is_some_and(|(_, s)| s.kind == SensingKind::Stop as u32)
        };
        self.0.iter().enumerate().filter(|(n, _)| !carried(*n)).filter_map(|(n, s)| s.map(|s| (n, s))).collect()
    }

    /// Whether any stop went.
    fn any(&self) -> bool {
        self.0.iter().any(Option::is_some)
    }
}

/// The remote agents' sensing, one batch per joined host and tick.
pub(crate) struct SensingOut {
    ids: Vec<usize>,
    claims: Arc<Mutex<Claims>>,
    hosts: Vec<HostOut>,
    /// Per remote agent (its index in `ids`): its host and its index there.
    place: Vec<Option<(usize, usize)>>,
    congestion: CongestionControl,
    /// [`Claims::held`] when the hosts were last taken in.
    held: usize,
}

impl SensingOut {
    /// For the remote agents `ids`, their holders in `claims`; `lockstep`
    /// publishes with `Block` (no sample may be lost), real time with `Drop`.
    pub(crate) fn new(ids: &[usize], claims: &Arc<Mutex<Claims>>, lockstep: bool) -> Self {
        let congestion = if lockstep { CongestionControl::Block } else { CongestionControl::Drop };
        Self {
            ids: ids.to_vec(),
            claims: claims.clone(),
            hosts: Vec::new(),
            place: vec![None; ids.len()],
            congestion,
            held: 0,
        }
    }

    /// Takes in the hosts that joined since the last call.
    fn learn_hosts(&mut self, session: &zenoh::Session, k: &Keys) -> Result<(), BridgeError> {
        let Ok(claims) = self.claims.lock() else { return Ok(()) };
        if claims.held() == self.held {
            return Ok(());
        }
        self.held = claims.held();
        let hosts = claims.hosts().to_vec();
        drop(claims);
        for h in hosts {
            let slots: Vec<usize> = h.agents.iter().filter_map(|i| self.ids.iter().position(|x| x == i)).collect();
            for (n, &j) in slots.iter().enumerate() {
                self.place[j] = Some((h.number as usize, n));
            }
            if let Some(out) = self.hosts.iter_mut().find(|o| o.number == h.number) {
                // Another host's join changes nothing here: what this host's
                // batch holds (in lockstep, entries it must not lose) and
                // the stops it was sent stay.
                if out.slots != slots {
                    out.gather = Gather::new(slots.len());
                    out.stops = StopsSent::new(slots.len());
                    out.slots = slots;
                }
                continue;
            }
            let p = session.declare_publisher(k.sensing_batch(h.number)).congestion_control(self.congestion);
            let publisher =
                p.express(true).wait().map_err(|e| BridgeError::Link(link::LinkError::Zenoh(e.to_string())))?;
            let (gather, stops) = (Gather::new(slots.len()), StopsSent::new(slots.len()));
            self.hosts.push(HostOut { number: h.number, key: h.batch_key(), slots, gather, stops, publisher });
        }
        self.hosts.sort_by_key(|h| h.number);
        Ok(())
    }

    /// Remote agent `j`'s sample (arrived `now`); a sample of an agent no
    /// host holds yet has nobody to go to.
    pub(crate) fn offer(&mut self, j: usize, s: Sensing, now: Instant) {
        let Some((h, n)) = self.place[j] else { return };
        if let Some(out) = self.hosts.iter_mut().find(|o| o.number as usize == h) {
            out.gather.offer(n, Phase::of_sensing(&s).round(s.tick), s, now, s.kind == SensingKind::Stop as u32);
        }
    }

    /// Sends every batch that is due; how long the next may wait.
    ///
    /// # Errors
    /// A new host's publisher cannot be declared.
    pub(crate) fn flush(&mut self, session: &zenoh::Session, k: &Keys) -> Result<Duration, BridgeError> {
        self.learn_hosts(session, k)?;
        let now = Instant::now();
        let mut wait = POLL;
        for out in &mut self.hosts {
            // A batch taken can leave the next one due at once (entries of
            // a newer tick held back: `Gather::take`).
            while out.gather.due(now) {
                let (bytes, stop) = out.batch(&self.ids);
                // The end of the run must arrive: a stop goes with `Block`.
                let _ = if stop {
                    session.put(k.sensing_batch(out.number), bytes).congestion_control(CongestionControl::Block).wait()
                } else {
                    out.publisher.put(bytes).wait()
                };
            }
            if let Some(w) = out.gather.wait(now) {
                wait = wait.min(w);
            }
        }
        Ok(wait)
    }
}

/// Host A's check of command batches: a batch is taken only from the key
/// of a joined host, with that host's tag and its agents only.
pub(crate) struct CommandsIn {
    claims: Arc<Mutex<Claims>>,
    /// Per host number: its key and agents (cached from `claims`).
    hosts: Vec<(HostKey, Vec<usize>)>,
    /// [`Claims::held`] when `hosts` was taken.
    held: usize,
}

impl CommandsIn {
    pub(crate) fn new(claims: &Arc<Mutex<Claims>>) -> Self {
        Self { claims: claims.clone(), hosts: Vec::new(), held: 0 }
    }

    /// The commands of the batch on host `h`'s key, or why it is refused.
    pub(crate) fn open(&mut self, h: u32, bytes: &[u8]) -> Result<Vec<(usize, Stamps, Command)>, BatchError> {
        if let Ok(c) = self.claims.lock()
            && c.held() != self.held
        {
            self.held = c.held();
            self.hosts = c.hosts().iter().map(|x| (x.batch_key(), x.agents.clone())).collect();
        }
        let (key, agents) = self.hosts.get(h as usize).ok_or(BatchError::UnknownHost(h))?;
        batch::decode_commands(bytes, &batch::Origin { host: h, key, agents })
    }
}

#[cfg(test)]
mod tests {
    use safeswarm_control::AgentState;

    use super::*;

    fn tick(t: u64) -> Sensing {
        Sensing::new(t, 7, AgentState::default(), &[], None)
    }

    fn agents(v: &[(usize, Sensing)]) -> Vec<usize> {
        v.iter().map(|(n, _)| *n).collect()
    }

    /// The stops of 4 agents went in three batches ([0], [1], [2, 3]); a
    /// receiver that kept only the last two lost agent 0's stop, and agent
    /// 0 ran on after the end. Now the last batch carries every stop.
    #[test]
    fn every_batch_after_a_stop_carries_it_again() {
        let (mut s, stop) = (StopsSent::new(4), Sensing::stop(7));
        assert!(s.again(&[(0, tick(9)), (1, tick(9))]).is_empty() && !s.any());
        assert!(s.again(&[(0, stop)]).is_empty(), "the stop itself is in the batch");
        assert_eq!(agents(&s.again(&[(1, stop)])), [0]);
        assert_eq!(agents(&s.again(&[(2, stop), (3, stop)])), [0, 1]);
        assert_eq!(agents(&s.again(&[(3, stop)])), [0, 1, 2], "a stop once");
        assert!(s.any());
        // A tick entry of agent 0 after its stop (held back, then sent):
        // the stop goes again after it, so the newest is still the stop.
        assert_eq!(agents(&s.again(&[(0, tick(9))])), [0, 1, 2, 3]);
        assert_eq!(agents(&s.again(&[(1, stop), (1, tick(9))])), [0, 1, 2, 3], "a tick after the stop");
    }
}
