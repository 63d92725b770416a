//! The agent's ports on its own services: sensing in (subscriber and its
//! wake-up listener), commands out (publisher and the world's notifier),
//! every command sealed with the agent's key.

use iceoryx2::node::Node;
use iceoryx2::prelude::ipc;
use safeswarm_wire::RunName;
use safeswarm_wire::auth::Key;
use safeswarm_wire::messages::{Command, CommandStatus, Sensing};
use safeswarm_wire::services::{self, Access};

use crate::error::{ConnectError, RecvError, ReplyError};

/// Agent `id`'s ports.
pub(crate) struct Link {
    pub(crate) key: Key,
    pub(crate) hash: u64,
    /// This process's id, as every command carries it.
    pub(crate) pid: u32,
    subscriber: iceoryx2::port::subscriber::Subscriber<ipc::Service, Sensing, ()>,
    pub(crate) listener: iceoryx2::port::listener::Listener<ipc::Service>,
    publisher: iceoryx2::port::publisher::Publisher<ipc::Service, Command, ()>,
    notifier: iceoryx2::port::notifier::Notifier<ipc::Service>,
}

impl Link {
    /// Opens agent `id`'s services of the run the world created.
    pub(crate) fn open(
        node: &Node<ipc::Service>,
        run: &RunName,
        id: usize,
        key: Key,
        hash: u64,
    ) -> Result<Self, ConnectError> {
        let subscriber = services::sensing(node, run, id, Access::Open)?.subscriber_builder().create()?;
        let wake = services::event(node, run, &services::sensing_event(id), services::SENSING_LISTENERS, Access::Open)?;
        let listener = wake.listener_builder().create()?;
        let publisher = services::command(node, run, id, Access::Open)?.publisher_builder().create()?;
        let done = services::event(node, run, &services::command_event(id), services::COMMAND_LISTENERS, Access::Open)?;
        let notifier = done.notifier_builder().create()?;
        Ok(Self { key, hash, pid: std::process::id(), subscriber, listener, publisher, notifier })
    }

    /// Sends a command as it is (its MAC already set); the number of
    /// receivers (0 before the world subscribed).
    pub(crate) fn send_sealed(&self, c: Command) -> Result<usize, ReplyError> {
        let n = self.publisher.send_copy(c)?;
        self.notifier.notify()?;
        Ok(n)
    }

    /// Seals `c` with the agent's key and sends it.
    pub(crate) fn send(&self, mut c: Command) -> Result<usize, ReplyError> {
        self.key.seal(&mut c);
        self.send_sealed(c)
    }

    /// Seals `c` and publishes it without the world's event (the futex
    /// wake path counts the reply in instead).
    pub(crate) fn publish(&self, mut c: Command) -> Result<usize, ReplyError> {
        self.key.seal(&mut c);
        Ok(self.publisher.send_copy(c)?)
    }

    /// Answers tick `tick` with a bare status (hello, rejected, echo …).
    pub(crate) fn answer(&self, tick: u64, status: CommandStatus) -> Result<usize, ReplyError> {
        self.send(self.blank(tick, status))
    }

    /// A command of this agent with every figure zero.
    pub(crate) fn blank(&self, tick: u64, status: CommandStatus) -> Command {
        Command::from_pid(tick, self.hash, status, self.pid)
    }

    /// Copies the newest sensing sample waiting, if any, into `into`
    /// (older ones are dropped: newest wins); whether there was one.
    /// `drain`: empty the sensing listener too (the events path; on the
    /// futex path no event comes after the first tick, and draining would
    /// cost two system calls a tick).
    ///
    /// Only the newest is copied, and only its fields and slots in use
    /// ([`Sensing::copy_in_use`]) into the agent's own reused buffer: a
    /// whole copy touched all 3.7 KB twice, cold after a context switch.
    pub(crate) fn latest(&self, drain: bool, into: &mut Sensing) -> Result<bool, RecvError> {
        if drain {
            let _ = self.listener.try_wait(|_| {});
        }
        let mut latest = None;
        while let Some(sample) = self.subscriber.receive()? {
            latest = Some(sample);
        }
        Ok(latest.map(|s| s.payload().copy_in_use(into)).is_some())
    }
}
