//! Owning a run's iceoryx2 namespace: refuse a name a live world holds,
//! clear what dead processes of an earlier run left, and leave nothing
//! behind at the end (NOTES-iceoryx2 traps 4 and 5).

use std::time::{Duration, Instant};

use iceoryx2::config::Config;
use iceoryx2::node::Node;
use iceoryx2::prelude::ipc;
use safeswarm_interfaces::RunName;
use safeswarm_interfaces::naming::{MONITOR_NODE, WORLD_NODE, create_node, presence, remove_namespace};

/// How long a new world waits for the leftover processes of a dead world's
/// run (agents, monitors) to notice and exit before it gives up.
pub const STALE_GRACE: Duration = Duration::from_secs(3);

/// Why the namespace could not be taken.
#[derive(Debug, thiserror::Error)]
pub enum NamespaceError {
    /// A live world runs under the name.
    #[error("run name {run:?} is in use by a running world (pid {pid}); pick another with --run-name")]
    InUse {
        /// The run.
        run: String,
        /// The other world's process id.
        pid: u32,
    },
    /// iceoryx2 failed.
    #[error("run {run:?}: {detail}")]
    Ipc {
        /// The run.
        run: String,
        /// What failed.
        detail: String,
    },
}

/// A run's namespace, held by its world.
#[derive(Debug)]
pub struct Namespace {
    /// The run.
    pub run: RunName,
    /// Its config.
    pub config: Config,
}

impl Namespace {
    /// Takes the run's namespace: fails if a live world holds it; removes
    /// dead nodes and, when no process of the run is alive, every leftover
    /// file.
    ///
    /// # Errors
    /// The name is in use or iceoryx2 fails.
    pub fn acquire(run: &RunName) -> Result<(Self, Node<ipc::Service>), NamespaceError> {
        let ipc_err = |detail: String| NamespaceError::Ipc { run: run.to_string(), detail };
        let config = run.config().map_err(|e| ipc_err(e.to_string()))?;
        let me = std::process::id();
        let start = Instant::now();
        loop {
            if let Some(&pid) = presence(&config, WORLD_NODE).alive.iter().find(|&&pid| pid != me) {
                return Err(NamespaceError::InUse { run: run.to_string(), pid });
            }
            // Live processes other than monitors are a dead world's agents:
            // they exit within a second. A monitor waiting for the run to
            // start stays and is welcome (its files must not be removed).
            let monitors = presence(&config, MONITOR_NODE);
            if monitors.others_alive.is_empty() {
                if monitors.alive.is_empty() {
                    remove_namespace(run);
                }
                break;
            }
            if start.elapsed() > STALE_GRACE {
                break;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        let name = WORLD_NODE.try_into().map_err(|e| ipc_err(format!("{e:?}")))?;
        let node =
            create_node(run, &config, &name).map_err(|e| ipc_err(format!("creating the world's node: {e:?}")))?;
        let _ = node.try_cleanup_dead_nodes();
        Ok((Self { run: run.clone(), config }, node))
    }

    /// Waits up to `timeout` for every other process of the run to leave,
    /// then removes the namespace's files if none is left. Returns the
    /// process ids still attached (their files stay until the next run).
    #[must_use]
    pub fn release(self, timeout: Duration) -> Vec<u32> {
        let start = Instant::now();
        loop {
            let left = presence(&self.config, "").others_alive;
            if left.is_empty() {
                remove_namespace(&self.run);
                return left;
            }
            if start.elapsed() > timeout {
                return left;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
    }
}
