//! The truth samples monitors read: every agent's state, applied control,
//! B_i, flags and misses, then the obstacles.

use safeswarm_os::clock::now_ns;
use safeswarm_wire::messages::{TruthEntry, TruthHeader, TruthKind, flags};

use super::Remote;
use crate::drive::{Controls, Publish, Tick};

impl Remote<'_> {
    /// Publishes the truth at the tick (a runaway's flagged
    /// [`flags::RUNAWAY`]: its control is not applied).
    pub(super) fn publish_truth(&mut self, tick: Tick<'_>, controls: &Controls, what: Publish) {
        let (kind, round_trip_ns) = match what {
            Publish::Tick => (TruthKind::Tick, self.clock.last_in - self.clock.published),
            Publish::Runaway(i) => {
                self.flags[i] |= flags::RUNAWAY;
                (TruthKind::Tick, 0)
            }
            Publish::End => (TruthKind::End, 0),
        };
        let truth = tick.truth;
        let agents = truth.agents();
        let obstacles = truth.obstacles();
        let Ok(sample) = self.wire.ports.truth.loan_slice_uninit(agents.len() + obstacles.len()) else {
            return;
        };
        let mut sample = sample.write_from_fn(|j| {
            if j < agents.len() {
                let link = &self.links[j];
                TruthEntry {
                    body: agents[j].into(),
                    u: controls.u[j].into(),
                    u_nominal: controls.nominal[j].into(),
                    barrier: link.applied.barrier,
                    flags: self.flags[j] | if controls.replaced[j] { flags::REPLACED } else { 0 },
                    misses: link.misses(),
                    active: link.applied.active,
                    reserved: 0,
                }
            } else {
                TruthEntry { body: obstacles[j - agents.len()].into(), ..TruthEntry::default() }
            }
        });
        *sample.user_header_mut() = TruthHeader {
            tick: tick.k,
            t: tick.t,
            hash: self.wire.hash,
            sent_ns: now_ns(),
            round_trip_ns,
            kind: kind as u32,
            n_agents: agents.len() as u32,
            n_obstacles: obstacles.len() as u32,
            has_leader: u32::from(truth.leader.is_some()),
            leader: truth.leader.map(Into::into).unwrap_or_default(),
        };
        let _ = sample.send();
        let _ = self.wire.ports.truth_wake.notify();
    }
}
