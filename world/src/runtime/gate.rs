//! The world's door on every agent's command service: only commands from
//! the process it spawned for that agent, sealed with that process's key,
//! come through ([`safeswarm_interfaces::auth`]). Anything else is counted
//! (`rejected_messages`), logged once per source, and dropped before any
//! validation sees it; the agent itself is not flagged, because the message
//! was not its own.

use std::collections::HashSet;

use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::ipc;
use safeswarm_interfaces::auth::{self, Credential};
use safeswarm_interfaces::messages::Command;
use safeswarm_verify::Ledger;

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
            let c = *sample.payload();
            match auth::check(credential, &c) {
                Ok(()) => return Some(c),
                Err(why) => {
                    ledger.rejected();
                    self.log(i, tick, c.pid, &why);
                }
            }
        }
        None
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
