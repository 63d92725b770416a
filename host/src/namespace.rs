//! Owning a run's iceoryx2 namespace: take the run lock first (so of two
//! worlds started at once exactly one proceeds and the other touches
//! nothing), clear what dead processes of an earlier run left, and leave
//! nothing behind on any exit (even a clean exit leaves iceoryx2 files, and
//! a killed node's are removed only by a later node of the namespace).

use std::time::{Duration, Instant};

use iceoryx2::config::Config;
use iceoryx2::node::Node;
use iceoryx2::prelude::{SemanticStringError, ipc};
use safeswarm_os::run_lock::{LockError, Role, RunLock};
use safeswarm_os::user_root::RootError;
use safeswarm_wire::RunName;
use safeswarm_wire::exit::{self, HasExitCode};
use safeswarm_wire::naming::{MONITOR_NODE, NodeError, WORLD_NODE, create_node, presence, remove_namespace};

/// How long a new world waits for the leftover processes of a dead world's
/// run (agents, monitors) to notice and exit before it gives up.
pub const STALE_GRACE: Duration = Duration::from_secs(3);

/// How long a starting world waits for a run lock held by a leaving agent
/// or monitor (a cleanup takes milliseconds) or by a world that has not
/// written its pid yet.
pub const LOCK_PATIENCE: Duration = Duration::from_secs(2);

/// How long a world ending on an error waits for the others to leave
/// before it removes the files.
const DROP_GRACE: Duration = Duration::from_millis(500);

/// Why the namespace could not be taken.
#[derive(Debug, thiserror::Error)]
pub enum NamespaceError {
    /// A live world runs under the name.
    #[error("run name {run:?} is in use by a running world (pid {pid})")]
    InUse {
        /// The run.
        run: String,
        /// The other world's process id.
        pid: u32,
    },
    /// The run lock is held by a process that did not say who it is.
    #[error("run name {run:?} is in use: {source}")]
    Locked {
        /// The run.
        run: String,
        /// The lock's state.
        source: LockError,
    },
    /// The run's directory or names cannot be used.
    #[error(transparent)]
    Root(#[from] RootError),
    /// The world's node could not be created: another user's file, or
    /// iceoryx2 failed.
    #[error("run {run:?}: the world's node: {source}")]
    Node {
        /// The run.
        run: String,
        /// Why.
        source: NodeError,
    },
    /// The world's node name is not accepted by iceoryx2.
    #[error("the world's node name {WORLD_NODE:?}: {0}")]
    NodeName(#[from] SemanticStringError),
}

impl NamespaceError {
    /// The name is taken by another process: the fix is another name, given
    /// with the flag of the command that named it (`world run --run-name`,
    /// `world join --local-name`), which the caller's message says.
    #[must_use]
    pub fn in_use(&self) -> bool {
        matches!(self, NamespaceError::InUse { .. } | NamespaceError::Locked { .. })
    }
}

impl HasExitCode for NamespaceError {
    /// A name in use or an unusable run directory is bad input (exit 2);
    /// iceoryx2 failing is a runtime failure (exit 1).
    fn exit_code(&self) -> u8 {
        match self {
            NamespaceError::InUse { .. } | NamespaceError::Locked { .. } => exit::USAGE,
            NamespaceError::Root(e) => e.exit_code(),
            NamespaceError::Node { source, .. } => source.exit_code(),
            NamespaceError::NodeName(_) => exit::RUNTIME,
        }
    }
}

/// A run's namespace, held by its world: the run lock and the world's node.
/// Dropping it (on an error) stops being the owner cleanly: the node goes,
/// the files go once the others have left, then the lock.
#[derive(Debug)]
pub struct Namespace {
    /// The run.
    pub run: RunName,
    /// Its config.
    pub config: Config,
    node: Option<Node<ipc::Service>>,
    lock: Option<RunLock>,
}

impl Namespace {
    /// Takes the run lock, then the namespace: removes dead nodes and, when
    /// no process of the run is alive, every leftover file.
    ///
    /// # Errors
    /// The name is in use, its directory is unsafe, or iceoryx2 fails.
    pub fn acquire(run: &RunName) -> Result<Self, NamespaceError> {
        let paths = run.paths()?;
        let lock = match RunLock::take_patiently(&paths.lock, Role::World, LOCK_PATIENCE) {
            Ok(l) => l,
            Err(LockError::Held { holder: Some((pid, Role::World)), .. }) => {
                return Err(NamespaceError::InUse { run: run.to_string(), pid });
            }
            Err(source) => return Err(NamespaceError::Locked { run: run.to_string(), source }),
        };
        let config = run.config()?;
        clear_leftovers(run, &config);
        let name = WORLD_NODE.try_into()?;
        let node = create_node(run, &config, &name).map_err(|e| match e {
            NodeError::Root(r) => NamespaceError::Root(r),
            source => NamespaceError::Node { run: run.to_string(), source },
        })?;
        let _ = node.try_cleanup_dead_nodes();
        Ok(Self { run: run.clone(), config, node: Some(node), lock: Some(lock) })
    }

    /// The world's node.
    ///
    /// # Panics
    /// Never: the node is only taken by [`Namespace::release`], which
    /// consumes the namespace.
    #[must_use]
    pub fn node(&self) -> &Node<ipc::Service> {
        self.node.as_ref().expect("the node lives until release")
    }

    /// Drops the world's node, waits up to `timeout` for every other
    /// process of the run to leave, then removes the namespace's files if
    /// none is left, and lets the run lock go. Returns the process ids still
    /// attached (their files stay until the last of them leaves).
    #[must_use]
    pub fn release(mut self, timeout: Duration) -> Vec<u32> {
        self.finish(timeout)
    }

    fn finish(&mut self, timeout: Duration) -> Vec<u32> {
        drop(self.node.take());
        let start = Instant::now();
        let left = loop {
            let left = presence(&self.config, "").others_alive;
            if left.is_empty() {
                remove_namespace(&self.run);
                break left;
            }
            if start.elapsed() > timeout {
                break left;
            }
            std::thread::sleep(Duration::from_millis(10));
        };
        drop(self.lock.take());
        left
    }
}

impl Drop for Namespace {
    fn drop(&mut self) {
        if self.lock.is_some() {
            let left = self.finish(DROP_GRACE);
            if !left.is_empty() {
                let pids: Vec<String> = left.iter().map(ToString::to_string).collect();
                eprintln!(
                    "world: {} process(es) of run {} still attached (pids {}); their files stay until the last of them leaves",
                    left.len(),
                    self.run,
                    pids.join(", ")
                );
            }
        }
    }
}

/// With the run lock held: waits (up to [`STALE_GRACE`]) for a dead world's
/// agents to leave, then removes every leftover file unless a monitor is
/// waiting for the run (its files must stay: it is welcome).
fn clear_leftovers(run: &RunName, config: &Config) {
    let start = Instant::now();
    loop {
        let monitors = presence(config, MONITOR_NODE);
        if monitors.others_alive.is_empty() {
            if monitors.alive.is_empty() {
                remove_namespace(run);
            }
            return;
        }
        if start.elapsed() > STALE_GRACE {
            return;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}
