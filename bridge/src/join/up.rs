//! Host B's commands up (docs/runtime.md §19): its agents' commands,
//! gathered per tick ([`crate::gather`]) and sent to host A as one batch
//! ([`crate::batch`]) with the stamps of the sensing samples they answer.

use std::time::Instant;

use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::update_connections::UpdateConnections as _;
use iceoryx2::prelude::{CallbackProgression, ipc};
use safeswarm_host::Children;
use safeswarm_os::clock::now_ns;
use safeswarm_os::signals;
use safeswarm_wire::RunName;
use safeswarm_wire::messages::{Command, RunInfo};
use safeswarm_wire::naming::restrict_shared_memory;
use zenoh::Wait as _;
use zenoh::qos::CongestionControl;
use zenoh::sample::SampleKind;

use super::{Join, Stamped, ThisHost};
use crate::batch;
use crate::gather::{Gather, Phase};
use crate::link::{self, Keys};
use crate::ports;
use crate::wire::Stamps;
use crate::{BridgeError, POLL};

/// Up: the agents' commands to Zenoh, one batch per tick.
pub(super) struct Up {
    ins: Vec<ports::CommandIn>,
    batch: UpBatch,
}

/// This host's command batches: gathered, stamped, tagged and sent.
struct UpBatch {
    ids: Vec<usize>,
    out: zenoh::pubsub::Publisher<'static>,
    host: ThisHost,
    gather: Gather<Command>,
    stamped: Stamped,
    /// Which agents have sent a command (their hello first), until all
    /// have and the run's files were looked through ([`UpBatch::check_files`]).
    heard: Option<Vec<bool>>,
}

impl Up {
    pub(super) fn new(
        node: &iceoryx2::node::Node<ipc::Service>,
        session: &zenoh::Session,
        k: &Keys,
        o: &Join,
        (stamped, host): (&Stamped, ThisHost),
    ) -> Result<Self, BridgeError> {
        let z = |e: zenoh::Error| BridgeError::Link(link::LinkError::Zenoh(e.to_string()));
        let ins = o.ids.iter().map(|&i| ports::command_in(node, &o.local, i)).collect::<Result<Vec<_>, _>>()?;
        let p = session.declare_publisher(k.command_batch(host.number));
        let out = p.congestion_control(CongestionControl::Block).express(true).wait().map_err(z)?;
        let gather = Gather::new(o.ids.len());
        let heard = Some(vec![false; o.ids.len()]);
        Ok(Self { ins, batch: UpBatch { ids: o.ids.clone(), out, host, gather, stamped: stamped.clone(), heard } })
    }
}

impl UpBatch {
    /// The commands waiting in `ins`, into the gather; the batch sent if due.
    fn forward(&mut self, ins: &[ports::CommandIn]) {
        let now = Instant::now();
        for (j, c) in ins.iter().enumerate() {
            let _ = c.done.try_wait(|_| {});
            while let Ok(Some(sample)) = c.sub.receive() {
                let cmd = *sample.payload();
                self.heard_or_gone(j);
                self.gather.offer(j, Phase::of_command(&cmd).round(cmd.tick), cmd, now, false);
            }
        }
        // A batch taken can leave the next one due at once (entries of a
        // newer tick held back: `Gather::take`).
        while self.gather.due(now) {
            self.send_batch();
        }
    }

    /// Agent `j` has sent a command, or exited without (so one agent that
    /// never speaks does not keep the look below from ever happening).
    fn heard_or_gone(&mut self, j: usize) {
        if let Some(h) = self.heard.as_mut() {
            h[j] = true;
        }
    }

    /// Once every agent here has sent a command or exited, looks through host B's
    /// files of the run for another user's (`naming::restrict_shared_memory`):
    /// the agents this bridge spawned do not look themselves
    /// (`naming::create_agent_node`).
    fn check_files(&mut self, run: &RunName) -> Result<(), BridgeError> {
        if self.heard.as_ref().is_some_and(|h| h.iter().all(|&x| x)) {
            self.heard = None;
            restrict_shared_memory(run).map_err(|e| BridgeError::Namespace(e.to_string()))?;
        }
        Ok(())
    }

    /// The entries gathered, as one batch to host A.
    fn send_batch(&mut self) {
        let entries = self.gather.take();
        let t3 = now_ns();
        let stamps = self.stamped.lock().ok().map(|v| v.clone()).unwrap_or_default();
        let mut w = batch::Writer::new(batch::Kind::Commands, self.host.number, 0, entries.len());
        for (j, c) in &entries {
            let st = stamps
                .get(*j)
                .copied()
                .flatten()
                .filter(|(tick, _)| *tick == c.tick)
                .map_or_else(Stamps::default, |(_, s)| Stamps { t3, ..s });
            w.command(self.ids[*j], st, c);
        }
        let _ = self.out.put(w.finish(&self.host.key)).wait();
    }
}

impl Up {
    /// Until every agent has exited, host A's bridge is gone longer than
    /// the link timeout, or a signal; returns whether the agents ended cleanly.
    pub(super) fn run(
        &mut self,
        session: &zenoh::Session,
        k: &Keys,
        o: &Join,
        children: &mut Children,
        info: &Publisher<ipc::Service, RunInfo, ()>,
    ) -> Result<bool, BridgeError> {
        let peer = link::serve_presence(session, k)?;
        let waitset = signals::waitset().create::<ipc::Service>().map_err(|e| BridgeError::Ipc(format!("{e:?}")))?;
        let mut guards = Vec::with_capacity(self.ins.len());
        for c in &self.ins {
            guards.push(waitset.attach_notification(&c.done).map_err(|e| BridgeError::Ipc(format!("{e:?}")))?);
        }
        let mut lost_since: Option<Instant> = None;
        let mut clean = true;
        let mut running: Vec<usize> = o.ids.clone();
        loop {
            let wait = self.batch.gather.wait(Instant::now()).map_or(POLL, |w| w.min(POLL));
            let _ = waitset.wait_and_process_once_with_timeout(|_| CallbackProgression::Continue, wait);
            if signals::requested().is_some() {
                return Err(BridgeError::Interrupted);
            }
            // Late joiners (agents, monitors) get the static data on a connection update.
            let _ = info.update_connections();
            self.batch.forward(&self.ins);
            self.batch.check_files(&o.local)?;
            while let Ok(Some(s)) = peer.try_recv() {
                lost_since = match s.kind() {
                    SampleKind::Delete => Some(Instant::now()),
                    SampleKind::Put => None,
                };
            }
            if lost_since.is_some_and(|t| t.elapsed() > o.link_timeout) {
                return Err(BridgeError::LinkLost(o.link_timeout));
            }
            running.retain(|&i| match children.exited(i) {
                Some(status) => {
                    clean &= status.success();
                    if let Some(j) = self.batch.ids.iter().position(|&x| x == i) {
                        self.batch.gather.gone(j);
                        self.batch.heard_or_gone(j);
                    }
                    false
                }
                None => true,
            });
            if running.is_empty() {
                return Ok(clean);
            }
        }
    }
}
