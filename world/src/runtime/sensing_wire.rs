//! The world's end of every agent's link over iceoryx2: the ports, the
//! children's credentials (every command passes the [`Gate`]), and the
//! [`Waiter`]. The connection, the floor and the ticks all talk through it.

use iceoryx2::port::update_connections::UpdateConnections;
use safeswarm_os::clock::now_ns;
use safeswarm_verify::Ledger;
use safeswarm_wire::messages::{Command, CommandStatus, Sensing};
use safeswarm_wire::wake::WakeWorld;

use super::gate::Gate;
use super::ports::Ports;
use super::waiter::Wakes;
use safeswarm_host::Children;

/// Where agent i's sample goes ([`Wire::publish_in_place`]).
#[derive(Clone, Copy)]
pub struct Route<'a> {
    /// Into the agent's slot of the wake segment (docs/runtime.md §18).
    pub slot: Option<&'a WakeWorld>,
    /// Over the agent's iceoryx2 service as well (always, without a slot).
    pub service: bool,
    /// With its event (over the service).
    pub notify: bool,
}

/// The transport to the agent processes.
pub struct Wire<'s> {
    /// The world's ports.
    pub ports: &'s Ports,
    /// The agent processes (their keys).
    pub children: &'s mut Children,
    /// Blocks for commands, the timer or a signal.
    pub waiter: Box<dyn Wakes + 's>,
    /// Drops forged commands.
    pub gate: Gate,
    /// The run's scenario hash.
    pub hash: u64,
    /// The sample being made, reused ([`Wire::publish_in_place`]).
    pub scratch: Box<Sensing>,
}

impl Wire<'_> {
    /// Agents.
    #[must_use]
    pub fn n(&self) -> usize {
        self.ports.agents.len()
    }

    /// The next authentic command of agent i at `tick` (forged ones are
    /// counted in `ledger` and dropped).
    pub fn receive(&mut self, i: usize, tick: u64, ledger: &mut Ledger) -> Option<Command> {
        let credential = self.children.credential(i);
        self.gate.receive(i, tick, &self.ports.agents[i].command, credential, ledger)
    }

    /// Sends agent i `s`, sealed with its process's key, and wakes it.
    pub fn send(&self, i: usize, s: Sensing) {
        self.publish(i, s);
        self.wake(i);
    }

    /// Wakes agent i on its event, with no sample (before the first tick:
    /// [`super::remote::Remote::prime_segment`]).
    pub fn wake(&self, i: usize) {
        let _ = self.ports.agents[i].wake.notify();
    }

    /// Sends agent i `s`, sealed, without its event (the futex wake path
    /// wakes every agent at once).
    pub fn publish(&self, i: usize, s: Sensing) {
        let _ = self.ports.agents[i].sensing.send_copy(self.children.sealed(i, s));
    }

    /// An authentic copy of a command read elsewhere (agent i's slot of
    /// the wake segment), or none (forged ones counted in `ledger`).
    pub fn admit(&mut self, i: usize, tick: u64, c: Command, ledger: &mut Ledger) -> Option<Command> {
        let credential = self.children.credential(i);
        self.gate.admit(i, tick, c, credential, ledger)
    }

    /// Sends agent i the sample `fill` makes, sealed with its process's
    /// key, where `route` says. `fill` writes the world's own
    /// reused buffer ([`Sensing::set_in_use`]); the buffer is stamped and
    /// sealed there, where no other process can write, and only then are
    /// its fields and slots in use copied into agent i's slot of the wake
    /// segment or a loaned slot of its service ([`Sensing::copy_in_use`]):
    /// no 3.7 KB build and copy per sample, and nothing read back from
    /// shared memory is sealed.
    pub fn publish_in_place(&mut self, i: usize, route: Route<'_>, fill: impl FnOnce(&mut Sensing)) {
        let s = &mut *self.scratch;
        fill(s);
        s.sent_ns = now_ns();
        self.children.seal(i, s);
        if let Some(w) = route.slot {
            w.write_sensing(i, s);
        }
        if route.service || route.slot.is_none() {
            self.send_scratch(i, route.notify);
        }
    }

    /// The sealed scratch sample over agent i's service, with its event
    /// when `notify`.
    fn send_scratch(&self, i: usize, notify: bool) {
        let s = &*self.scratch;
        let port = &self.ports.agents[i];
        if let Ok(slot) = port.sensing.loan_uninit() {
            // SAFETY: the slot is mapped shared memory, so its bytes are
            // initialized (the kernel zeroes a new file; whatever any process
            // wrote since is still bytes), and every bit pattern is a valid
            // `Sensing`: integer and float fields only, no padding
            // (`messages::tests::sensing_has_no_padding`). Nothing here is
            // read: `copy_in_use` only writes it.
            let mut slot = unsafe { slot.assume_init() };
            s.copy_in_use(slot.payload_mut());
            let _ = slot.send();
        }
        if notify {
            let _ = port.wake.notify();
        }
    }

    /// Hands late joiners the static data (delivered on a connection update).
    pub fn update_connections(&self) {
        let _ = self.ports.info.update_connections();
    }

    /// Whether `c` is a hello of this run.
    #[must_use]
    pub fn is_hello(&self, c: &Command) -> bool {
        c.status == CommandStatus::Hello as u32 && c.hash == self.hash
    }
}
