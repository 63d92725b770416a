//! Run names and everything they scope (docs/runtime.md §2): the iceoryx2 namespace of a
//! run (its `/dev/shm` prefix and its root directory for node and service
//! files), its lock, and the names of its services.
//!
//! Each run gets its own iceoryx2 [`Config`], so runs with different names
//! share nothing, not even the node registry (iceoryx2 keeps one per root path). The
//! prefix and the directory carry the user id and live in the user's own
//! root ([`crate::user_root`]), so two users' runs of one name never meet.
//!
//! iceoryx2 names its event sockets `<root>/<prefix><up to 39 digits>.event`
//! and a unix socket path holds at most 107 bytes: names longer than
//! [`SHORT_NAME`] characters are hashed into a short tag, and the user root
//! is chosen to fit ([`RunName::paths`]).

use std::os::unix::fs::{DirBuilderExt, OpenOptionsExt};
use std::path::{Path, PathBuf};

use iceoryx2::config::Config;
use iceoryx2::prelude::{FileName, SemanticString};

use safeswarm_os::run_lock::{LockError, Role, RunLock};
use safeswarm_os::user_root::{self, RootError};

/// Longest run name [characters].
pub const MAX_RUN_NAME: usize = 64;

/// Longest name used as is in file names [characters]; a longer one is
/// replaced by `+` and 12 hex digits of its FNV-1a hash.
pub const SHORT_NAME: usize = 12;

/// Most bytes of a unix socket path (`sun_path` is 108 with the NUL).
pub const SUN_PATH_MAX: usize = 107;

/// What iceoryx2 appends to `<root>/<prefix>` for an event socket: up to
/// 39 digits and `.event` [bytes].
pub const SOCKET_SUFFIX: usize = 39 + ".event".len();

/// A bad run name.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("run name {name:?}: {rule} (use 1–{MAX_RUN_NAME} characters from A–Z, a–z, 0–9, '-' and '_')")]
pub struct RunNameError {
    /// The name given.
    pub name: String,
    /// The rule it broke.
    pub rule: &'static str,
}

/// Where a run's files live.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RunPaths {
    /// The directory of the run's node and service files.
    pub root: PathBuf,
    /// The run lock ([`RunLock`]).
    pub lock: PathBuf,
}

/// A validated run name: 1–64 characters of `[A-Za-z0-9_-]`, so that it is a
/// valid file name, service name segment and shared-memory prefix, and no
/// run's prefix is a prefix of another's (the separator `.` is not allowed
/// in names, and a hashed tag starts with `+`).
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct RunName(String);

/// FNV-1a, 64 bits: a stable hash (the same in every process and build).
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3))
}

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
        if name.starts_with("--") {
            // `--run-name --monitor` would otherwise name a run `--monitor`.
            return err("begins with `--` (it reads as a flag: is the name missing before it?)");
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

    /// The name in file names: itself when at most [`SHORT_NAME`]
    /// characters, else `+` and 12 hex digits of its hash.
    #[must_use]
    pub fn tag(&self) -> String {
        if self.0.len() <= SHORT_NAME { self.0.clone() } else { format!("+{:012x}", fnv1a(self.0.as_bytes()) >> 16) }
    }

    /// The prefix of every shared-memory file of the run in `/dev/shm`:
    /// `ssw.<tag>.<uid>.`.
    #[must_use]
    pub fn shm_prefix(&self) -> String {
        format!("ssw.{}.{}.", self.tag(), user_root::uid())
    }

    /// The run's directory and lock in the user root, chosen so that every
    /// socket path fits [`SUN_PATH_MAX`] (the root is created and checked).
    ///
    /// # Errors
    /// No root fits, or the root is unsafe ([`user_root::choose`]).
    pub fn paths(&self) -> Result<RunPaths, RootError> {
        let tag = self.tag();
        let budget = SUN_PATH_MAX.saturating_sub(SOCKET_SUFFIX + self.shm_prefix().len() + 2 + tag.len());
        let root = user_root::choose(&self.0, budget)?;
        Ok(RunPaths { root: root.join(&tag), lock: root.join(format!("{tag}.lock")) })
    }

    /// The directory of the run's node and service files.
    ///
    /// # Errors
    /// As [`RunName::paths`].
    pub fn root_dir(&self) -> Result<PathBuf, RootError> {
        Ok(self.paths()?.root)
    }

    /// The iceoryx2 configuration of the run: its own prefix and root path.
    ///
    /// # Errors
    /// As [`RunName::paths`], or iceoryx2 refuses the prefix or the path.
    pub fn config(&self) -> Result<Config, RootError> {
        let mut config = Config::default();
        let invalid = |what, value: String| RootError::Invalid { run: self.0.clone(), what, value };
        let prefix = self.shm_prefix();
        config.global.prefix =
            FileName::new(prefix.as_bytes()).map_err(|_| invalid("the shared-memory prefix", prefix.clone()))?;
        let root = self.root_dir()?;
        let mut root = root
            .into_os_string()
            .into_string()
            .map_err(|r| invalid("the root path", r.to_string_lossy().into_owned()))?;
        root.push('/');
        let path = iceoryx2::prelude::Path::new(root.as_bytes()).map_err(|_| invalid("the root path", root.clone()))?;
        config.global.set_root_path(&path);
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

/// A node could not be created.
#[derive(Debug, thiserror::Error)]
pub enum NodeError {
    /// The run's paths.
    #[error(transparent)]
    Root(#[from] RootError),
    /// iceoryx2 failed on every attempt.
    #[error("iceoryx2 could not create the node: {0}")]
    Ipc(#[from] iceoryx2::node::NodeCreationFailure),
    /// iceoryx2's management segment could not be made owner-only
    /// ([`crate::global_mgmt`]).
    #[error(transparent)]
    Segment(crate::global_mgmt::SegmentError),
    /// A file of the run's namespace belongs to someone else.
    #[error(
        "{path} belongs to uid {owner}, not to you (uid {me}): another user holds this run's shared-memory names; pick another run name"
    )]
    Foreign {
        /// The file.
        path: String,
        /// Its owner.
        owner: u32,
        /// The effective user id.
        me: u32,
    },
}

impl From<crate::global_mgmt::SegmentError> for NodeError {
    fn from(e: crate::global_mgmt::SegmentError) -> Self {
        match e {
            crate::global_mgmt::SegmentError::Foreign { path, owner, me } => Self::Foreign { path, owner, me },
            other => Self::Segment(other),
        }
    }
}

/// Creates node `name` in the run's namespace, with iceoryx2's signal
/// handling disabled ([`crate::signals`]), the run's shared memory
/// owner-only from its creation ([`crate::global_mgmt`]); the run's
/// shared-memory files are looked through before and after
/// ([`restrict_shared_memory`]).
///
/// The run's directory is made first; a node of another process created
/// while a leaving process removes an empty namespace finds its directory
/// gone and iceoryx2 reports `InternalError`, so the creation is retried,
/// [`NODE_CREATE_ATTEMPTS`] times 5 ms apart; so is a creation after which
/// the management segment is not the one secured before it.
///
/// # Errors
/// iceoryx2 fails on every attempt (the last failure is returned), a
/// file of the namespace belongs to another user, or the management
/// segment cannot be made owner-only.
pub fn create_node(
    run: &RunName,
    config: &Config,
    name: &iceoryx2::prelude::NodeName,
) -> Result<iceoryx2::node::Node<iceoryx2::prelude::ipc::Service>, NodeError> {
    restrict_shared_memory(run)?;
    let node = create_agent_node(run, config, name)?;
    restrict_shared_memory(run)?;
    Ok(node)
}

/// Set (to anything) in the environment of an agent its spawner has already
/// looked for (a restarted one): it looks through the run's files itself,
/// as an agent its world did not spawn does.
pub const LOOK_ENV: &str = "SAFESWARM_LOOK_AT_FILES";

/// [`create_node`] without its two looks through the run's shared-memory
/// files ([`restrict_shared_memory`]), for an agent: N agents each reading
/// every file of the run (about nine per agent) made a start O(N²). The
/// process that spawned the agents (the world, a joining host's bridge)
/// looks once they have connected; an agent that process did not spawn,
/// or spawned after its look ([`LOOK_ENV`]), looks itself once it knows
/// its world (`safeswarm_agent`'s connect). Each process still lists
/// `/dev/shm` once for another management segment
/// (`global_mgmt::Pinned::check_alone`: names only, no `stat`).
///
/// # Errors
/// As [`create_node`].
pub fn create_agent_node(
    run: &RunName,
    config: &Config,
    name: &iceoryx2::prelude::NodeName,
) -> Result<iceoryx2::node::Node<iceoryx2::prelude::ipc::Service>, NodeError> {
    let root = run.root_dir()?;
    if let Some(user_root) = root.parent() {
        use_as_global(config, user_root);
    }
    quiet_iceoryx2();
    let mut attempt = 1;
    let node = loop {
        let _ = std::fs::DirBuilder::new().mode(0o700).create(&root);
        match create_once(run, config, name)? {
            Ok(node) => break node,
            Err(e) if attempt >= NODE_CREATE_ATTEMPTS => return Err(e),
            Err(_) => {
                attempt += 1;
                std::thread::sleep(std::time::Duration::from_millis(5));
            }
        }
    };
    Ok(node)
}

/// One attempt of [`create_node`]: secures the management segment, creates
/// the node, and checks that iceoryx2 used the secured segment. The outer
/// error is final; the inner one may pass on a later attempt.
fn create_once(
    run: &RunName,
    config: &Config,
    name: &iceoryx2::prelude::NodeName,
) -> Result<Result<iceoryx2::node::Node<iceoryx2::prelude::ipc::Service>, NodeError>, NodeError> {
    let pinned = crate::global_mgmt::secure(config)?;
    let created = iceoryx2::node::NodeBuilder::new()
        .name(name)
        .config(config)
        .signal_handling_mode(safeswarm_os::signals::MODE)
        .create::<iceoryx2::prelude::ipc::Service>();
    Ok(match created {
        Ok(node) if pinned.is_current() => match pinned.check_alone(&run.shm_prefix()) {
            Ok(()) => Ok(node),
            Err(e) => {
                drop(node);
                let _ = restrict_shared_memory(run);
                return Err(e.into());
            }
        },
        Ok(node) => {
            drop(node);
            pinned.remove_replacement();
            let path = pinned.path().display().to_string();
            Err(NodeError::Segment(crate::global_mgmt::SegmentError::Unstable { path, attempts: NODE_CREATE_ATTEMPTS }))
        }
        Err(e) => Err(NodeError::Ipc(e)),
    })
}

/// Checks that every shared-memory file of the run is the user's own, and
/// makes any that is not owner-only so (mode 0600). Every file is created
/// owner-only ([`crate::global_mgmt`] creates the one iceoryx2 would make
/// 0666), so this only repairs files of an older build.
///
/// # Errors
/// A file of the run belongs to another user (squatted names).
pub fn restrict_shared_memory(run: &RunName) -> Result<(), NodeError> {
    use std::os::unix::fs::{MetadataExt, PermissionsExt};
    let me = user_root::uid();
    for path in namespace_files(run).0 {
        let Ok(m) = std::fs::symlink_metadata(&path) else { continue };
        if m.uid() != me {
            return Err(NodeError::Foreign { path: path.display().to_string(), owner: m.uid(), me });
        }
        if m.mode() & 0o077 != 0 {
            let _ = std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o600));
        }
    }
    Ok(())
}

/// Makes `config` iceoryx2's global configuration too (once per process),
/// so iceoryx2 never looks for a config file of its own and prints no
/// warning about it (it reads the global one, e.g., when it cleans up a
/// dead node). iceoryx2 loads a global config only from a file: it is
/// written owner-only into the user root, loaded, and removed.
fn use_as_global(config: &Config, dir: &Path) {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let Ok(text) = toml::to_string(config) else { return };
        let file = dir.join(format!(".iceoryx2-{}.toml", std::process::id()));
        let written = std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .mode(0o600)
            .open(&file)
            .and_then(|mut f| std::io::Write::write_all(&mut f, text.as_bytes()));
        if written.is_ok()
            && let Some(s) = file.to_str()
            && let Ok(fp) = iceoryx2::prelude::FilePath::new(s.as_bytes())
        {
            let _ = Config::setup_global_config_from_file(&fp);
        }
        let _ = std::fs::remove_file(&file);
    });
}

/// iceoryx2's own log (stderr, default level Info) is limited to fatal
/// messages: its warnings (e.g. a 6 KB `[W] BuilderWithServiceType …
/// Trying to cleanup stale resources` after a killed run) are not
/// safeswarm's, and every failure they precede is reported by safeswarm
/// itself. `IOX2_LOG_LEVEL` (Trace, Debug, Info, Warn, Error, Fatal) still
/// overrides it, for debugging.
pub fn quiet_iceoryx2() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| iceoryx2::prelude::set_log_level_from_env_or(iceoryx2::prelude::LogLevel::Fatal));
}

/// A process that is not the world leaves the run: if no world holds the
/// run (its lock is free) and no process of the run is alive, it removes
/// every file of the namespace, as its world would. Call after dropping
/// every iceoryx2 object. Returns whether it removed them.
#[must_use]
pub fn leave(run: &RunName) -> bool {
    let Ok(paths) = run.paths() else { return false };
    let Some(lock) = cleanup_lock(&paths.lock) else { return false };
    let Ok(config) = run.config() else { return false };
    let p = presence(&config, "");
    let empty = p.alive.is_empty() && p.others_alive.is_empty();
    if empty {
        remove_namespace(run);
    }
    drop(lock);
    empty
}

/// Longest a process leaving the run waits for another one's look (its
/// clean-up lock) to end before taking its own [ms]: 500.
const CLEANUP_WAIT: std::time::Duration = std::time::Duration::from_millis(500);
/// How often it tries again meanwhile [ms]: 5.
const CLEANUP_POLL: std::time::Duration = std::time::Duration::from_millis(5);

/// The run's lock for a clean-up, unless a world holds it (it cleans up
/// itself). Another process leaving at the same moment holds it only for
/// its look: it is waited for (at most [`CLEANUP_WAIT`]), because that one
/// may have seen this process still alive and left the files, and this one
/// may be the last out. Taking it once and giving up left a killed world's
/// files behind when two agents left together.
fn cleanup_lock(path: &Path) -> Option<RunLock> {
    let until = std::time::Instant::now() + CLEANUP_WAIT;
    loop {
        match RunLock::try_take(path, Role::Cleanup) {
            Ok(l) => return Some(l),
            Err(LockError::Held { holder: None | Some((_, Role::Cleanup)), .. })
                if std::time::Instant::now() < until =>
            {
                std::thread::sleep(CLEANUP_POLL);
            }
            Err(_) => return None,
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
/// directory (which may not exist, or not be determinable).
#[must_use]
pub fn namespace_files(run: &RunName) -> (Vec<PathBuf>, Option<PathBuf>) {
    let prefix = run.shm_prefix();
    let shm = std::fs::read_dir(Path::new("/dev/shm"))
        .map(|d| {
            d.filter_map(Result::ok)
                .filter(|e| e.file_name().to_string_lossy().starts_with(&prefix))
                .map(|e| e.path())
                .collect()
        })
        .unwrap_or_default();
    (shm, run.root_dir().ok())
}

/// Removes every file of the run's namespace; call only when no process of
/// the run is alive (and holding the run lock). Returns how many
/// shared-memory files were removed. The user root stays.
pub fn remove_namespace(run: &RunName) -> usize {
    let (shm, root) = namespace_files(run);
    let n = shm.iter().filter(|p| std::fs::remove_file(p).is_ok()).count();
    if let Some(root) = root {
        let _ = std::fs::remove_dir_all(&root);
    }
    n
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn creating_a_node_limits_iceoryx2_to_fatal_messages() {
        // iceoryx2's default is Info (its warnings reach the user's stderr).
        assert!(std::env::var_os("IOX2_LOG_LEVEL").is_none(), "run without IOX2_LOG_LEVEL");
        quiet_iceoryx2();
        assert_eq!(iceoryx2_log::get_log_level(), iceoryx2::prelude::LogLevel::Fatal as u8);
    }

    #[test]
    fn names_are_validated() {
        assert!(RunName::new("swap-1_a").is_ok());
        for bad in ["", "a.b", "a/b", "a b", "--monitor", &"x".repeat(MAX_RUN_NAME + 1)] {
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

    /// Two processes leave at once: the first holds the clean-up lock while
    /// it looks; the second waits for it instead of giving up, and, nobody
    /// being alive, removes the namespace (before, it returned at once and
    /// the files stayed).
    #[test]
    fn the_last_one_out_waits_for_another_leaving_and_cleans_up() {
        let run = RunName::new(&format!("leave{}", std::process::id())).unwrap();
        let file = PathBuf::from(format!("/dev/shm/{}wake", run.shm_prefix()));
        std::fs::write(&file, b"left").unwrap();
        let paths = run.paths().unwrap();
        let other = RunLock::try_take(&paths.lock, Role::Cleanup).expect("the other process's look");
        let second = std::thread::spawn(move || leave(&run));
        std::thread::sleep(std::time::Duration::from_millis(50));
        drop(other);
        assert!(second.join().unwrap(), "the second one out cleaned up");
        assert!(!file.exists(), "the namespace's file is gone");
    }

    /// A world holding the run: a process leaving does not wait for it.
    #[test]
    fn a_process_leaving_a_live_worlds_run_returns_at_once() {
        let run = RunName::new(&format!("leavew{}", std::process::id())).unwrap();
        let paths = run.paths().unwrap();
        let world = RunLock::try_take(&paths.lock, Role::World).expect("the world's lock");
        let start = std::time::Instant::now();
        assert!(!leave(&run));
        assert!(start.elapsed() < CLEANUP_WAIT, "it did not wait for the world");
        drop(world);
    }

    #[test]
    fn long_names_get_short_distinct_tags_and_fitting_sockets() {
        let long = RunName::new(&"n".repeat(MAX_RUN_NAME)).unwrap();
        let other = RunName::new(&format!("{}m", "n".repeat(MAX_RUN_NAME - 1))).unwrap();
        assert!(long.tag().starts_with('+') && long.tag().len() == 13, "{}", long.tag());
        assert_ne!(long.tag(), other.tag());
        assert_eq!(RunName::new("short").unwrap().tag(), "short");
        let root = long.root_dir().unwrap();
        let socket = root.as_os_str().len() + 1 + long.shm_prefix().len() + SOCKET_SUFFIX;
        assert!(socket <= SUN_PATH_MAX, "{socket} bytes");
    }
}
