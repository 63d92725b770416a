//! Run names and everything they scope (SPEC §6): the iceoryx2 namespace of a
//! run (its `/dev/shm` prefix and its root directory for node and service
//! files) and the names of its services.
//!
//! Each run gets its own iceoryx2 [`Config`], so runs with different names
//! share nothing, not even the node registry (NOTES-iceoryx2 trap 4).

use std::path::{Path, PathBuf};

use iceoryx2::config::Config;
use iceoryx2::prelude::{FileName, SemanticString};

/// Longest run name [characters].
pub const MAX_RUN_NAME: usize = 48;

/// Where every run's iceoryx2 node and service files live, under the
/// temporary directory: `$TMPDIR/safeswarm-iox2/<run>/`.
pub const ROOT_DIR_NAME: &str = "safeswarm-iox2";

/// A bad run name.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("run name {name:?}: {rule} (use 1–{MAX_RUN_NAME} characters from A–Z, a–z, 0–9, '-' and '_')")]
pub struct RunNameError {
    /// The name given.
    pub name: String,
    /// The rule it broke.
    pub rule: &'static str,
}

/// A validated run name: 1–48 characters of `[A-Za-z0-9_-]`, so that it is a
/// valid file name, service name segment and shared-memory prefix, and no
/// run's prefix is a prefix of another's (the separator `.` is not allowed
/// in names).
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct RunName(String);

impl RunName {
    /// Validates a name.
    ///
    /// # Errors
    /// The name is empty, too long or has a character outside the set.
    pub fn new(name: &str) -> Result<Self, RunNameError> {
        let err = |rule| Err(RunNameError { name: name.to_owned(), rule });
        if name.is_empty() {
            return err("is empty");
        }
        if name.chars().count() > MAX_RUN_NAME {
            return err("is too long");
        }
        if !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_') {
            return err("has a character outside the allowed set");
        }
        Ok(Self(name.to_owned()))
    }

    /// The default name of a run of a scenario: its name with every other
    /// character replaced by `_`, cut to the maximum length.
    #[must_use]
    pub fn from_scenario(scenario_name: &str) -> Self {
        let mut s: String = scenario_name
            .chars()
            .map(|c| if c.is_ascii_alphanumeric() || c == '-' || c == '_' { c } else { '_' })
            .take(MAX_RUN_NAME)
            .collect();
        if s.is_empty() {
            s.push_str("run");
        }
        Self(s)
    }

    /// The name.
    #[must_use]
    pub fn as_str(&self) -> &str {
        &self.0
    }

    /// The prefix of every shared-memory file of the run in `/dev/shm`.
    #[must_use]
    pub fn shm_prefix(&self) -> String {
        format!("ssw.{}.", self.0)
    }

    /// The directory of the run's node and service files.
    #[must_use]
    pub fn root_dir(&self) -> PathBuf {
        std::env::temp_dir().join(ROOT_DIR_NAME).join(&self.0)
    }

    /// The iceoryx2 configuration of the run: its own prefix and root path.
    ///
    /// # Errors
    /// The temporary directory's path is not one iceoryx2 accepts.
    pub fn config(&self) -> Result<Config, RunNameError> {
        let mut config = Config::default();
        let bad = |rule| RunNameError { name: self.0.clone(), rule };
        config.global.prefix =
            FileName::new(self.shm_prefix().as_bytes()).map_err(|_| bad("makes an invalid shared-memory prefix"))?;
        let mut root = self.root_dir().into_os_string().into_string().map_err(|_| bad("makes a non-UTF-8 path"))?;
        root.push('/');
        let root = iceoryx2::prelude::Path::new(root.as_bytes()).map_err(|_| bad("makes an invalid root path"))?;
        config.global.set_root_path(&root);
        Ok(config)
    }

    /// Service `name` of the run: `safeswarm/<run>/<name>`.
    #[must_use]
    pub fn service(&self, name: &str) -> String {
        format!("safeswarm/{}/{name}", self.0)
    }
}

impl std::fmt::Display for RunName {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

/// How many times [`create_node`] tries before it gives up.
pub const NODE_CREATE_ATTEMPTS: u32 = 20;

/// Creates node `name` in the run's namespace.
///
/// Runs share the parent directory `$TMPDIR/safeswarm-iox2`, which a world
/// ending its run removes when it is empty ([`remove_namespace`]). A node of
/// another run created at that instant finds its directory gone and iceoryx2
/// reports `InternalError`; so the run's directory is made first and the
/// creation is retried, [`NODE_CREATE_ATTEMPTS`] times 5 ms apart.
///
/// # Errors
/// iceoryx2 fails on every attempt (the last failure is returned).
pub fn create_node(
    run: &RunName,
    config: &Config,
    name: &iceoryx2::prelude::NodeName,
) -> Result<iceoryx2::node::Node<iceoryx2::prelude::ipc::Service>, iceoryx2::node::NodeCreationFailure> {
    let mut attempt = 1;
    loop {
        let _ = std::fs::create_dir_all(run.root_dir());
        match iceoryx2::node::NodeBuilder::new().name(name).config(config).create::<iceoryx2::prelude::ipc::Service>() {
            Ok(node) => return Ok(node),
            Err(e) if attempt >= NODE_CREATE_ATTEMPTS => return Err(e),
            Err(_) => {
                attempt += 1;
                std::thread::sleep(std::time::Duration::from_millis(5));
            }
        }
    }
}

/// Node name of the world.
pub const WORLD_NODE: &str = "world";
/// Node name of a monitor.
pub const MONITOR_NODE: &str = "monitor";

/// Node name of agent i.
#[must_use]
pub fn agent_node(i: usize) -> String {
    format!("agent-{i}")
}

/// What the run's node registry says about one node name.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Presence {
    /// Process ids of live nodes with the name.
    pub alive: Vec<u32>,
    /// Dead nodes with the name (not yet cleaned up).
    pub dead: usize,
    /// Live nodes of any name (process ids).
    pub others_alive: Vec<u32>,
}

/// Looks up the nodes of the run named `node_name`.
#[must_use]
pub fn presence(config: &Config, node_name: &str) -> Presence {
    use iceoryx2::node::{Node, NodeState, NodeView};
    use iceoryx2::prelude::{CallbackProgression, ipc};
    let mut p = Presence::default();
    let _ = Node::<ipc::Service>::list(config, |state| {
        match &state {
            NodeState::Alive(v) => {
                if let Some(d) = v.details() {
                    let pid = d.process_id().value() as u32;
                    if d.name().as_str() == node_name {
                        p.alive.push(pid);
                    } else {
                        p.others_alive.push(pid);
                    }
                }
            }
            NodeState::Dead(v) => {
                if v.details().as_ref().is_some_and(|d| d.name().as_str() == node_name) {
                    p.dead += 1;
                }
            }
            NodeState::Inaccessible(_) | NodeState::Undefined(_) => {}
        }
        CallbackProgression::Continue
    });
    p
}

/// Every file the run's namespace holds: its shared-memory files and its root
/// directory (which may not exist).
#[must_use]
pub fn namespace_files(run: &RunName) -> (Vec<PathBuf>, PathBuf) {
    let prefix = run.shm_prefix();
    let shm = std::fs::read_dir(Path::new("/dev/shm"))
        .map(|d| {
            d.filter_map(Result::ok)
                .filter(|e| e.file_name().to_string_lossy().starts_with(&prefix))
                .map(|e| e.path())
                .collect()
        })
        .unwrap_or_default();
    (shm, run.root_dir())
}

/// Removes every file of the run's namespace; call only when no process of
/// the run is alive. Returns how many shared-memory files were removed.
pub fn remove_namespace(run: &RunName) -> usize {
    let (shm, root) = namespace_files(run);
    let n = shm.iter().filter(|p| std::fs::remove_file(p).is_ok()).count();
    let _ = std::fs::remove_dir_all(&root);
    if let Some(parent) = root.parent() {
        // Removed only when empty: other runs may live beside it.
        let _ = std::fs::remove_dir(parent);
    }
    n
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_validated() {
        assert!(RunName::new("swap-1_a").is_ok());
        for bad in ["", "a.b", "a/b", "a b", &"x".repeat(MAX_RUN_NAME + 1)] {
            let e = RunName::new(bad).unwrap_err();
            assert!(e.to_string().contains("run name"), "{e}");
        }
    }

    #[test]
    fn scenario_names_are_sanitised() {
        assert_eq!(RunName::from_scenario("swap (8 agents)").as_str(), "swap__8_agents_");
        assert_eq!(RunName::from_scenario("").as_str(), "run");
        assert!(RunName::new(RunName::from_scenario(&"é".repeat(100)).as_str()).is_ok());
    }

    #[test]
    fn configs_are_disjoint() {
        let a = RunName::new("a").unwrap();
        let ab = RunName::new("ab").unwrap();
        assert!(!ab.shm_prefix().starts_with(&a.shm_prefix()));
        let (ca, cb) = (a.config().unwrap(), ab.config().unwrap());
        assert_ne!(ca.global.prefix, cb.global.prefix);
        assert_ne!(ca.global.root_path(), cb.global.root_path());
    }
}
