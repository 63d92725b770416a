//! The run lock: one file per run name in the user's root, `flock`ed for
//! as long as a world owns the run's namespace (or while a leaving agent or
//! monitor clears what a dead world left). It is taken before anything of
//! the namespace is touched, so of two worlds started at once with the same
//! name exactly one gets it; the other reads the holder's pid from the file
//! and touches nothing.
//!
//! The holder removes the file before it lets go. Whoever opened the old
//! file meanwhile and then gets its lock finds that the path names another
//! file (or none) and tries again, so two holders never coexist.

use std::fs::{File, OpenOptions};
use std::io::{Read, Seek, Write};
use std::os::unix::fs::{MetadataExt, OpenOptionsExt};
use std::os::unix::io::AsRawFd;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Who holds a run lock.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// A world running the run.
    World,
    /// An agent or monitor clearing what is left after the run.
    Cleanup,
}

impl Role {
    fn word(self) -> &'static str {
        match self {
            Self::World => "world",
            Self::Cleanup => "cleanup",
        }
    }
}

/// The lock could not be taken.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum LockError {
    /// Another process holds it: its pid and role, once it has written them.
    #[error("run lock {path} is held by {}", holder.map_or("a process that has not written its pid yet".to_owned(), |(pid, r)| format!("a {} (pid {pid})", r.word())))]
    Held {
        /// The lock file.
        path: String,
        /// The holder's pid and role.
        holder: Option<(u32, Role)>,
    },
    /// The lock file could not be used.
    #[error("run lock {path}: {detail}")]
    Io {
        /// The lock file.
        path: String,
        /// The OS error.
        detail: String,
    },
}

/// A held run lock; released (and its file removed) on drop.
#[derive(Debug)]
pub struct RunLock {
    file: File,
    path: PathBuf,
}

impl RunLock {
    /// Takes the lock at `path` without waiting and writes `role` and this
    /// process's pid into it.
    ///
    /// # Errors
    /// Another process holds it, or the file cannot be opened or written.
    pub fn try_take(path: &Path, role: Role) -> Result<Self, LockError> {
        let io = |e: std::io::Error| LockError::Io { path: path.display().to_string(), detail: e.to_string() };
        loop {
            let mut file = OpenOptions::new()
                .read(true)
                .write(true)
                .create(true)
                .truncate(false)
                .mode(0o600)
                .custom_flags(libc::O_NOFOLLOW | libc::O_CLOEXEC)
                .open(path)
                .map_err(io)?;
            // SAFETY: flock on a descriptor we own.
            if unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) } != 0 {
                let e = std::io::Error::last_os_error();
                if e.raw_os_error() == Some(libc::EWOULDBLOCK) {
                    return Err(LockError::Held { path: path.display().to_string(), holder: holder(&mut file) });
                }
                return Err(io(e));
            }
            let mine = file.metadata().map_err(io)?;
            let same = std::fs::symlink_metadata(path).is_ok_and(|m| m.dev() == mine.dev() && m.ino() == mine.ino());
            if !same {
                continue; // its holder removed it meanwhile: take the new one
            }
            file.set_len(0).map_err(io)?;
            file.write_all(format!("{} {}\n", std::process::id(), role.word()).as_bytes()).map_err(io)?;
            return Ok(Self { file, path: path.to_path_buf() });
        }
    }

    /// Like [`RunLock::try_take`], retrying for up to `patience` while the
    /// holder is a cleanup (brief) or has not written its pid yet.
    ///
    /// # Errors
    /// A world holds it, or the holder kept it past `patience`.
    pub fn take_patiently(path: &Path, role: Role, patience: Duration) -> Result<Self, LockError> {
        let start = Instant::now();
        loop {
            match Self::try_take(path, role) {
                Err(LockError::Held { holder: Some((_, Role::World)), .. }) => return Self::try_take(path, role),
                Err(e @ LockError::Held { .. }) if start.elapsed() >= patience => return Err(e),
                Err(LockError::Held { .. }) => std::thread::sleep(Duration::from_millis(5)),
                other => return other,
            }
        }
    }
}

impl Drop for RunLock {
    fn drop(&mut self) {
        // Removed while still held: see the module documentation.
        let _ = std::fs::remove_file(&self.path);
        let _ = &self.file;
    }
}

/// The pid and role written in a held lock file, if written yet.
fn holder(file: &mut File) -> Option<(u32, Role)> {
    let mut s = String::new();
    file.rewind().ok()?;
    file.take(64).read_to_string(&mut s).ok()?;
    let mut words = s.split_whitespace();
    let pid: u32 = words.next()?.parse().ok()?;
    let role = match words.next()? {
        "world" => Role::World,
        "cleanup" => Role::Cleanup,
        _ => return None,
    };
    (pid > 0).then_some((pid, role))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_holder_at_a_time_and_the_file_goes_with_it() {
        let path = std::env::temp_dir().join(format!("ssw-lock-test-{}.lock", std::process::id()));
        let a = RunLock::try_take(&path, Role::World).unwrap();
        match RunLock::try_take(&path, Role::World) {
            Err(LockError::Held { holder: Some((pid, Role::World)), .. }) => assert_eq!(pid, std::process::id()),
            other => panic!("second take: {other:?}"),
        }
        drop(a);
        assert!(!path.exists(), "the lock file is removed on release");
        let b = RunLock::try_take(&path, Role::Cleanup).unwrap();
        drop(b);
        assert!(!path.exists());
    }
}
