//! The world's one blocking call: a WaitSet over one listener per agent
//! (each agent's command event has one notifier, so no wake-up is lost) and
//! the deadline timer. A faster wake-up path (one futex for all agents) is
//! another implementation of [`Wakes`], with the same answer, a [`Wake`].

use std::collections::HashMap;
use std::time::Duration;

use iceoryx2::port::listener::Listener;
use iceoryx2::prelude::{CallbackProgression, WaitSet, WaitSetAttachmentId, WaitSetGuard, ipc};
use iceoryx2::waitset::{WaitSetAttachmentError, WaitSetCreateError};
use safeswarm_os::signals;

use super::timer::DeadlineTimer;

/// Why the waiter could not be set up.
#[derive(Debug, thiserror::Error)]
pub enum WaiterError {
    /// The WaitSet could not be created.
    #[error("creating the world's WaitSet: {0}")]
    Create(#[from] WaitSetCreateError),
    /// A listener or the timer could not be attached.
    #[error("attaching {what} to the world's WaitSet: {source}")]
    Attach {
        /// "agent 3's command event", "the deadline timer".
        what: String,
        /// iceoryx2's reason.
        source: WaitSetAttachmentError,
    },
}

/// What one wait saw.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Wake {
    /// Agents whose command event fired (their listeners are drained).
    pub agents: Vec<usize>,
    /// The deadline timer fired.
    pub timer: bool,
    /// SIGINT, SIGTERM or SIGHUP was received (a stop/continue is not one).
    pub interrupted: bool,
    /// The futex path's reply count moved: some agent answered (which one
    /// is not known until the commands are read).
    pub replies: bool,
}

/// How the world blocks for its agents' commands.
pub trait Wakes {
    /// Blocks up to `timeout` for an agent's command, the deadline timer or
    /// a terminating signal; the agents' pending notifications are consumed.
    fn wait(&self, timeout: Duration) -> Wake;

    /// Consumes agent i's pending notifications (its samples are read from
    /// the subscriber, whatever the notification said).
    fn drain(&self, i: usize);

    /// Blocks up to `timeout` for agent i alone (a restarted agent's hello).
    fn wait_for(&self, i: usize, timeout: Duration);
}

/// A WaitSet for a run (signals handled by the world: see
/// `safeswarm_os::signals`).
///
/// # Errors
/// iceoryx2 could not create it.
pub fn waitset() -> Result<WaitSet<ipc::Service>, WaiterError> {
    Ok(signals::waitset().create::<ipc::Service>()?)
}

/// Waits on agent listeners and a timer, attached to a WaitSet the caller
/// owns (the attachments borrow it).
pub struct Waiter<'w> {
    waitset: &'w WaitSet<ipc::Service>,
    which: HashMap<WaitSetAttachmentId<ipc::Service>, usize>,
    timer: WaitSetAttachmentId<ipc::Service>,
    listeners: Vec<&'w Listener<ipc::Service>>,
    _guards: Vec<WaitSetGuard<'w, 'w, ipc::Service>>,
}

impl<'w> Waiter<'w> {
    /// Attaches agent i's command listener `listeners[i]` and `timer`.
    ///
    /// # Errors
    /// An attachment failed (the WaitSet's capacity, or iceoryx2).
    pub fn new(
        waitset: &'w WaitSet<ipc::Service>,
        listeners: Vec<&'w Listener<ipc::Service>>,
        timer: &'w DeadlineTimer,
    ) -> Result<Self, WaiterError> {
        let mut which = HashMap::new();
        let mut guards = Vec::with_capacity(listeners.len() + 1);
        for (i, l) in listeners.iter().enumerate() {
            let g = waitset
                .attach_notification(*l)
                .map_err(|source| WaiterError::Attach { what: format!("agent {i}'s command event"), source })?;
            which.insert(WaitSetAttachmentId::from_guard(&g), i);
            guards.push(g);
        }
        let g = waitset
            .attach_notification(timer)
            .map_err(|source| WaiterError::Attach { what: "the deadline timer".into(), source })?;
        let timer = WaitSetAttachmentId::from_guard(&g);
        guards.push(g);
        Ok(Self { waitset, which, timer, listeners, _guards: guards })
    }
}

impl Wakes for Waiter<'_> {
    /// Blocks up to `timeout` (rounded up to whole milliseconds by epoll)
    /// for an agent's event, the timer or a signal; drains the listeners
    /// that fired.
    fn wait(&self, timeout: Duration) -> Wake {
        let mut wake = Wake::default();
        let r = self.waitset.wait_and_process_once_with_timeout(
            |id| {
                if id == self.timer {
                    wake.timer = true;
                } else if let Some(&i) = self.which.get(&id) {
                    wake.agents.push(i);
                }
                CallbackProgression::Continue
            },
            timeout,
        );
        if let Err(e) = r {
            eprintln!("world: the WaitSet wait failed: {e}");
        }
        for &i in &wake.agents {
            self.drain(i);
        }
        // A wait cut short by a stop/continue is not a request to stop:
        // only a received SIGINT, SIGTERM or SIGHUP is.
        wake.interrupted = signals::requested().is_some();
        wake
    }

    fn drain(&self, i: usize) {
        let _ = self.listeners[i].try_wait(|_| {});
    }

    fn wait_for(&self, i: usize, timeout: Duration) {
        let _ = self.listeners[i].timed_wait(|_| {}, timeout);
    }
}

#[cfg(test)]
mod tests;
