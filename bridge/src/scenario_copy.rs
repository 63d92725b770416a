//! Host B's copy of the run's scenario text (a join's or a watch's agents
//! and monitors read the scenario from a file): one file per bridge in the
//! user root, and the leftovers of killed bridges removed by the next one.

use std::path::PathBuf;

use safeswarm_wire::RunName;

use crate::BridgeError;

/// The scenario text in a file of this user's root,
/// `<tag>.scenario.<pid>.toml` (the pid: this bridge's), removed on drop.
/// A bridge killed (SIGKILL skips the drop) leaves its copy; the next join
/// or watch on this host removes it: at its start every copy whose writer
/// is dead ([`ScenarioCopy::remove_stale`]), and once it holds the run lock
/// every other copy of its run (no live process of the run can own one).
pub(crate) struct ScenarioCopy(pub(crate) PathBuf);

/// The folder of the run's copy (the user root) and the file names' start.
fn copy_place(run: &RunName) -> Result<(PathBuf, String), BridgeError> {
    let dir = run.root_dir().map_err(|e| BridgeError::Ipc(e.to_string()))?;
    Ok((dir.parent().unwrap_or(&dir).to_path_buf(), format!("{}.scenario.", run.tag())))
}

/// The writer's pid of a copy named `<tag>.scenario.<pid>.toml`.
fn copy_pid(name: &str) -> Option<(&str, i32)> {
    let (head, pid) = name.strip_suffix(".toml")?.rsplit_once(".scenario.")?;
    Some((head, pid.parse().ok()?))
}

/// Whether no process has the id `pid`.
fn dead(pid: i32) -> bool {
    // SAFETY: kill with signal 0 only checks that the process exists.
    let found = unsafe { libc::kill(pid, 0) } == 0;
    !found && std::io::Error::last_os_error().raw_os_error() == Some(libc::ESRCH)
}

/// Removes the copies in `root` that `stale` says are stale (by tag, pid).
fn remove_copies(root: &std::path::Path, stale: impl Fn(&str, i32) -> bool) {
    let Ok(d) = std::fs::read_dir(root) else { return };
    for e in d.filter_map(Result::ok) {
        let name = e.file_name();
        if name.to_str().and_then(copy_pid).is_some_and(|(tag, pid)| stale(tag, pid)) {
            let _ = std::fs::remove_file(e.path());
        }
    }
}

impl ScenarioCopy {
    /// Removes every copy of this user's root (any run) whose writer is dead.
    pub(crate) fn remove_stale(run: &RunName) {
        if let Ok((root, _)) = copy_place(run) {
            remove_copies(&root, |_, pid| pid > 0 && dead(pid));
        }
    }

    /// Writes the copy; call with the run lock of `run` held (it removes
    /// every other copy of the run, a pid reused since included).
    pub(crate) fn write(run: &RunName, text: &str) -> Result<Self, BridgeError> {
        use std::os::unix::fs::OpenOptionsExt as _;
        let (root, prefix) = copy_place(run)?;
        let me = std::process::id();
        let tag = run.tag();
        remove_copies(&root, |t, pid| t == tag && pid != me as i32);
        // The copy's name before it carried the pid.
        let _ = std::fs::remove_file(root.join(format!("{tag}.scenario.toml")));
        let path = root.join(format!("{prefix}{me}.toml"));
        let mut f = std::fs::OpenOptions::new()
            .write(true)
            .create(true)
            .truncate(true)
            .mode(0o600)
            .open(&path)
            .map_err(|e| BridgeError::Ipc(format!("writing {}: {e}", path.display())))?;
        std::io::Write::write_all(&mut f, text.as_bytes())
            .map_err(|e| BridgeError::Ipc(format!("writing {}: {e}", path.display())))?;
        Ok(Self(path))
    }
}

impl Drop for ScenarioCopy {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
    }
}

#[cfg(test)]
mod tests {
    use super::copy_pid;

    #[test]
    fn a_copys_name_gives_its_run_and_its_writer() {
        assert_eq!(copy_pid("swap.scenario.4242.toml"), Some(("swap", 4242)));
        assert_eq!(copy_pid("+0123456789ab.scenario.7.toml"), Some(("+0123456789ab", 7)));
        assert_eq!(copy_pid("-x.scenario.9.toml"), Some(("-x", 9)));
        for other in ["swap.scenario.toml", "swap.scenario.x.toml", "swap.lock", "swap.link.12.sock"] {
            assert_eq!(copy_pid(other), None, "{other}");
        }
    }
}
