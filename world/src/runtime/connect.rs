//! Before the ticks: every agent says hello (or the run fails naming the
//! silent ones), and a monitor the world spawned subscribes to the truth;
//! during the ticks, a restarted agent's hello.

use std::time::{Duration, Instant};

use iceoryx2::service::port_factory::PortFactory as _;
use safeswarm_verify::Ledger;
use safeswarm_wire::naming::restrict_shared_memory;

use super::agent_link::{AgentLink, LinkEvent};
use super::error::RunError;
use super::sensing_wire::Wire;

/// Longest single wait: children are checked for death at least this often.
pub const POLL: Duration = Duration::from_millis(50);

/// How often the world looks for its monitor's subscription.
const MONITOR_POLL: Duration = Duration::from_millis(2);

impl Wire<'_> {
    /// Waits until every agent has said hello, as long as one more says it
    /// within each `timeout` (hundreds of agents starting on two cores
    /// take longer than one time-out in all, each of them far less).
    ///
    /// # Errors
    /// `timeout` passed with no new hello ([`RunError::NotConnected`]), an
    /// agent exited first, or a terminating signal came.
    pub fn connect(&mut self, links: &mut [AgentLink], ledger: &mut Ledger, timeout: Duration) -> Result<(), RunError> {
        let mut start = Instant::now();
        let mut greeted = 0;
        while links.iter().any(|l| !l.greeted()) {
            let now = links.iter().filter(|l| l.greeted()).count();
            if now > greeted {
                (greeted, start) = (now, Instant::now());
            }
            if start.elapsed() > timeout {
                // A name another user planted can be why: say so first.
                self.check_files()?;
                let missing = (0..links.len()).filter(|&i| !links[i].greeted()).collect();
                let run = self.children.run().to_string();
                return Err(RunError::NotConnected { missing, seconds: timeout.as_secs_f64(), run });
            }
            if self.waiter.wait(POLL).interrupted {
                return Err(RunError::Interrupted("the agents were connecting"));
            }
            self.update_connections();
            // One system call says whether any child has exited; only then
            // is each agent not yet greeted looked at.
            let some_exited = safeswarm_os::child_exit::any_child_exited();
            for (i, link) in links.iter_mut().enumerate() {
                self.waiter.drain(i);
                while let Some(c) = self.receive(i, 0, ledger) {
                    if self.is_hello(&c) {
                        link.on(LinkEvent::Hello);
                    }
                }
                if some_exited
                    && !link.greeted()
                    && let Some(status) = self.children.exited(i)
                {
                    self.check_files()?;
                    let run = self.children.run().to_string();
                    return Err(RunError::ExitedBeforeConnecting { agent: i, status, run });
                }
            }
        }
        self.check_files()
    }

    /// Looks through the run's shared-memory files for another user's
    /// (`naming::restrict_shared_memory`), for the agents this world
    /// spawned: they do not look themselves (`naming::create_agent_node`),
    /// but those spawned after it (restarted ones) will.
    ///
    /// # Errors
    /// A file of the run belongs to another user (exit 2, naming it).
    fn check_files(&mut self) -> Result<(), RunError> {
        let run = self.children.run();
        restrict_shared_memory(run).map_err(|source| RunError::Files { run: run.to_string(), source })?;
        // A restarted agent looks itself.
        self.children.agents_look = true;
        Ok(())
    }

    /// A monitor the world spawned sees the run from tick 0: waits (up to
    /// `timeout`) for its truth subscription, handing it the static data.
    ///
    /// # Errors
    /// A terminating signal came.
    pub fn await_monitor(&mut self, timeout: Duration) -> Result<(), RunError> {
        let start = Instant::now();
        while self.ports.truth_service.dynamic_config().number_of_subscribers() == 0 {
            self.update_connections();
            let exited = self.children.monitor.as_mut().is_none_or(|m| !matches!(m.try_wait(), Ok(None)));
            if exited || start.elapsed() > timeout {
                eprintln!("world: the monitor did not subscribe; the run starts without waiting for it");
                break;
            }
            if self.waiter.wait(MONITOR_POLL).interrupted {
                return Err(RunError::Interrupted("waiting for the monitor"));
            }
        }
        Ok(())
    }

    /// Blocks on agent i's command event until its hello arrives (true),
    /// its process exits, `timeout` passes or a signal comes.
    pub fn await_hello(&mut self, i: usize, k: u64, ledger: &mut Ledger, timeout: Duration) -> bool {
        let start = Instant::now();
        while start.elapsed() < timeout && safeswarm_os::signals::requested().is_none() {
            // The new process reads the static data from history, which is
            // delivered on the world's next connection update.
            self.update_connections();
            self.waiter.wait_for(i, POLL);
            while let Some(c) = self.receive(i, k, ledger) {
                if self.is_hello(&c) {
                    return true;
                }
            }
            if self.children.exited(i).is_some() {
                return false;
            }
        }
        false
    }
}
