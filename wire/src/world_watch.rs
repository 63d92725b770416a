//! Whether the run's world process is alive, at the same small cost at any
//! number of agents (docs/runtime.md §24): the world's pid is found once
//! in iceoryx2's node registry (a scan over every node of the run) and
//! then watched by a pidfd ([`ProcessExit`]), one `poll(2)` per check.
//! Where a pidfd cannot be opened (a kernel older than 5.3), every check
//! scans the registry, as all checks did before.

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

    /// Keeps watching `pid` alone (the world of the static data): opened
    /// now if the first scan did not see it.
    pub fn pin(&mut self, config: &Config, pid: u32) {
        self.watched.retain(|p| p.pid() == pid);
        if self.watched.is_empty() && presence(config, WORLD_NODE).alive.contains(&pid) {
            self.add(pid);
        }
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

    fn add(&mut self, pid: u32) {
        match ProcessExit::open(pid) {
            Ok(p) => self.watched.push(p),
            // Exited meanwhile: the next check scans and sees it gone.
            Err(WatchError::Gone(_)) => {}
            Err(WatchError::Unwatchable { .. }) => self.scan = true,
        }
    }
}
