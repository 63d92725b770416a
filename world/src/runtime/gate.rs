//! The world's door on every agent's command service: only commands from
//! the process it spawned for that agent, sealed with that process's key,
//! come through ([`safeswarm_wire::auth`]). Anything else is counted
//! (`rejected_messages`), logged once per source, and dropped before any
//! validation sees it; the agent itself is not flagged, because the message
//! was not its own.

use std::collections::HashSet;

use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::ipc;
use safeswarm_verify::Ledger;
use safeswarm_wire::auth::{self, Credential};
use safeswarm_wire::messages::Command;

/// Most sources logged by name; later ones are counted only, so a flood of
/// pids cannot flood the log or grow the world's memory.
const MAX_LOGGED: usize = 32;

/// The forged sources seen so far.
#[derive(Debug, Default)]
pub struct Gate {
    /// (agent, pid on the wire) already logged.
    logged: HashSet<(usize, u32)>,
    /// The "no more are named" line was printed.
    saturated: bool,
}

impl Gate {
    /// The next authentic command on agent i's service at `tick`, if any;
    /// forged ones before it are counted in `ledger` and dropped.
    pub fn receive(
        &mut self,
        i: usize,
        tick: u64,
        sub: &Subscriber<ipc::Service, Command, ()>,
        credential: Option<&Credential>,
        ledger: &mut Ledger,
    ) -> Option<Command> {
        while let Ok(Some(sample)) = sub.receive() {
            let c = self.admit(i, tick, *sample.payload(), credential, ledger);
            if c.is_some() {
                return c;
            }
        }
        None
    }

    /// `c`, a copy of a command on agent i's service or in its slot of the
    /// wake segment, if it is authentic; else counted in `ledger`, logged
    /// and dropped.
    pub fn admit(
        &mut self,
        i: usize,
        tick: u64,
        c: Command,
        credential: Option<&Credential>,
        ledger: &mut Ledger,
    ) -> Option<Command> {
        match auth::check(credential, &c) {
            Ok(()) => Some(c),
            Err(why) => {
                ledger.rejected();
                self.log(i, tick, c.pid, &why);
                None
            }
        }
    }

    fn log(&mut self, i: usize, tick: u64, pid: u32, why: &auth::Forgery) {
        if self.logged.contains(&(i, pid)) || self.saturated {
            return;
        }
        if self.logged.len() == MAX_LOGGED {
            self.saturated = true;
            eprintln!("world: tick {tick}: more forged commands from other sources; counted, no longer named");
            return;
        }
        self.logged.insert((i, pid));
        eprintln!(
            "world: tick {tick}: rejected a command on agent {i}'s service sent as pid {pid}: {why}; \
             it is not integrated (further ones from that pid are counted only)"
        );
    }
}

#[cfg(test)]
mod tests {
    use std::time::Duration;

    use safeswarm_wire::RunName;
    use safeswarm_wire::auth::Key;
    use safeswarm_wire::messages::CommandStatus;
    use safeswarm_wire::services::{self, Access};

    use super::*;
    use crate::runtime::ports::Ports;
    use safeswarm_host::Namespace;

    #[test]
    fn forged_commands_are_counted_and_dropped_before_the_true_one() {
        let run = RunName::new(&format!("gate{}", std::process::id())).expect("run name");
        let namespace = Namespace::acquire(&run).expect("namespace");
        let ports = Ports::create(namespace.node(), &run, 1, 1).expect("ports");
        let service = services::command(namespace.node(), &run, 0, Access::Open).expect("command service");
        let agent = service.publisher_builder().create().expect("publisher");
        let credential = Credential { pid: 4242, key: Key::generate().expect("key") };
        let sealed = |pid: u32, key: &Key| {
            let mut c = Command::empty(7, 1, CommandStatus::Ok);
            c.pid = pid;
            key.seal(&mut c);
            c
        };
        let other_key = Key::generate().expect("key");
        for forged in [sealed(4242, &other_key), sealed(999, &credential.key)] {
            agent.send_copy(forged).expect("send");
        }
        agent.send_copy(sealed(4242, &credential.key)).expect("send");
        let (mut gate, mut ledger) = (Gate::default(), Ledger::new(1));
        let first = gate.receive(0, 7, &ports.agents[0].command, Some(&credential), &mut ledger);
        let after = gate.receive(0, 7, &ports.agents[0].command, Some(&credential), &mut ledger);
        let rejected = ledger.merged(safeswarm_verify::Summary::empty("gate")).rejected_messages;
        drop((agent, service, ports));
        assert!(namespace.release(Duration::from_secs(1)).is_empty());
        assert_eq!(first.map(|c| c.pid), Some(4242), "the true command comes through");
        assert!(after.is_none(), "nothing else came: {after:?}");
        assert_eq!(rejected, 2, "both forgeries counted");
    }
}
