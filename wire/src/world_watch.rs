//! Whether the run's world process is alive, at the same small cost at any
//! number of agents (docs/runtime.md §24): the world's pid is found once
//! in iceoryx2's node registry (a scan over every node of the run) and
//! then watched by a pidfd ([`ProcessExit`]), one `poll(2)` per check.
//! An agent whose parent is the world needs no scan at all: it watches its
//! parent. Where a pidfd cannot be opened (a kernel older than 5.3), every
//! check scans the registry, as all checks did before.

use crate::naming::{WORLD_NODE, presence};
use iceoryx2::config::Config;
use safeswarm_os::process_exit::{ProcessExit, WatchError};

/// The world processes an agent watches.
#[derive(Debug, Default)]
pub struct WorldWatch {
    /// One watch per live world process the registry named.
    watched: Vec<ProcessExit>,
    /// A pidfd could not be opened on a live world: scan every time.
    scan: bool,
    /// The one world watched is this process's parent ([`WorldWatch::pin`]).
    parent: bool,
}

impl WorldWatch {
    /// Watches every live world process of the run the registry names.
    pub fn find(config: &Config) -> Self {
        let mut w = Self::default();
        for pid in presence(config, WORLD_NODE).alive {
            w.add(pid);
        }
        w
    }

    /// Keeps watching `pid` alone (the world of the static data). When
    /// it is this process's parent (the world or a joining host's bridge
    /// spawned it), its pidfd is opened without a scan; otherwise it is
    /// opened only if the registry names `pid` as a live world.
    pub fn pin(&mut self, config: &Config, pid: u32) {
        if let Some(parent) = parent_watch(pid) {
            self.watched = vec![parent];
            self.parent = true;
            return;
        }
        self.parent = false;
        self.watched.retain(|p| p.pid() == pid);
        if self.watched.is_empty() && presence(config, WORLD_NODE).alive.contains(&pid) {
            self.add(pid);
        }
    }

    /// Whether the world watched is this process's parent: it spawned this
    /// process, and checks the run's files once its agents have connected
    /// (`naming::restrict_shared_memory`).
    #[must_use]
    pub const fn is_parent(&self) -> bool {
        self.parent
    }

    /// Whether a watched world is alive. With nothing watched (no world
    /// was alive at the scan, or its pid could not be watched) the
    /// registry is scanned again: a world that appears late is found.
    pub fn alive(&self, config: &Config, pid: Option<u32>) -> bool {
        if self.scan || self.watched.is_empty() {
            let alive = presence(config, WORLD_NODE).alive;
            return match pid {
                Some(p) => alive.contains(&p),
                None => !alive.is_empty(),
            };
        }
        self.watched.iter().any(|p| !p.exited())
    }

    /// Whether a watched world is alive, as [`WorldWatch::alive`]; a scan
    /// that finds live worlds watches them from then on, so a process
    /// that asks again and again scans once, not every time.
    pub fn alive_or_find(&mut self, config: &Config) -> bool {
        if self.watched.is_empty() && !self.scan {
            let alive = presence(config, WORLD_NODE).alive;
            for &pid in &alive {
                self.add(pid);
            }
            return !alive.is_empty();
        }
        self.alive(config, None)
    }

    fn add(&mut self, pid: u32) {
        match ProcessExit::open(pid) {
            Ok(p) => self.watched.push(p),
            // Exited meanwhile: the next check scans and sees it gone.
            Err(WatchError::Gone(_)) => {}
            Err(WatchError::Unwatchable { .. }) => self.scan = true,
        }
    }
}

/// A watch on this process's parent when it is process `pid`: the pidfd
/// is opened, then the parent asked again, so the watch names the parent
/// even if it exited meanwhile (an orphan's parent is the reaper, never
/// `pid` again).
fn parent_watch(pid: u32) -> Option<ProcessExit> {
    let parent = std::os::unix::process::parent_id;
    if parent() != pid {
        return None;
    }
    let watch = ProcessExit::open(pid).ok()?;
    (parent() == pid).then_some(watch)
}
