//! Whether another process is still alive, in one system call that costs
//! the same at any number of processes: a pidfd (`pidfd_open(2)`, Linux
//! ≥ 5.3) becomes readable when its process exits, and keeps naming that
//! process even if its pid is reused.
//!
//! An agent used to ask iceoryx2's node registry whether its world was
//! alive: a scan that opens and parses every node's details file, so N
//! agents asking every 100 ms cost O(N²) file reads per second (at N = 256,
//! more CPU than two cores have: docs/runtime.md §24).

use std::io;
use std::os::fd::{AsRawFd, FromRawFd, OwnedFd};

/// Why a process cannot be watched.
#[derive(Debug, thiserror::Error)]
pub enum WatchError {
    /// No such process: it has exited (and been reaped) already.
    #[error("process {0} does not exist")]
    Gone(u32),
    /// `pidfd_open` failed otherwise (no permission, a kernel older than
    /// 5.3, no descriptors left).
    #[error("cannot watch process {pid}: {source}")]
    Unwatchable {
        /// The process.
        pid: u32,
        /// What `pidfd_open` said.
        source: io::Error,
    },
}

/// One process, watched for its exit.
#[derive(Debug)]
pub struct ProcessExit {
    /// The pidfd: readable once the process has exited.
    fd: OwnedFd,
    /// The process id it was opened on.
    pid: u32,
}

impl ProcessExit {
    /// Opens a watch on process `pid`.
    ///
    /// # Errors
    /// No such process ([`WatchError::Gone`]), or no pidfd for it.
    pub fn open(pid: u32) -> Result<Self, WatchError> {
        let unwatchable = |source| WatchError::Unwatchable { pid, source };
        let raw = libc::pid_t::try_from(pid).map_err(|_| unwatchable(io::Error::from(io::ErrorKind::InvalidInput)))?;
        // SAFETY: pidfd_open takes a pid and flags and returns a new
        // descriptor or -1; it touches no memory of this process.
        let fd = unsafe { libc::syscall(libc::SYS_pidfd_open, raw, 0) };
        if fd < 0 {
            let e = io::Error::last_os_error();
            return Err(if e.raw_os_error() == Some(libc::ESRCH) { WatchError::Gone(pid) } else { unwatchable(e) });
        }
        let fd = i32::try_from(fd).map_err(|_| unwatchable(io::Error::other("a descriptor out of range")))?;
        // SAFETY: `fd` was just returned by pidfd_open: open, and owned by
        // nothing else.
        Ok(Self { fd: unsafe { OwnedFd::from_raw_fd(fd) }, pid })
    }

    /// The process id watched.
    #[must_use]
    pub const fn pid(&self) -> u32 {
        self.pid
    }

    /// Whether the process has exited (its pidfd is readable), without
    /// waiting. A poll that fails says "exited" only when the descriptor
    /// itself is reported invalid; any other failure says "alive", as the
    /// run's other checks (time-outs, signals) still end a wait.
    #[must_use]
    pub fn exited(&self) -> bool {
        let mut poll = libc::pollfd { fd: self.fd.as_raw_fd(), events: libc::POLLIN, revents: 0 };
        // SAFETY: one valid pollfd for the duration of the call; a zero
        // time-out never blocks.
        let n = unsafe { libc::poll(&mut poll, 1, 0) };
        n > 0 && poll.revents & (libc::POLLIN | libc::POLLHUP | libc::POLLNVAL) != 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_live_process_is_alive_and_a_reaped_one_exited() {
        let mut child = std::process::Command::new("sleep").arg("30").spawn().expect("spawn sleep");
        let watch = ProcessExit::open(child.id()).expect("pidfd_open");
        assert_eq!(watch.pid(), child.id());
        assert!(!watch.exited(), "a sleeping child is alive");
        child.kill().expect("kill");
        child.wait().expect("wait");
        assert!(watch.exited(), "a killed and reaped child has exited");
    }

    #[test]
    fn an_exited_but_unreaped_child_has_exited() {
        let mut child = std::process::Command::new("true").spawn().expect("spawn true");
        let watch = ProcessExit::open(child.id()).expect("pidfd_open on a zombie works");
        let deadline = std::time::Instant::now() + std::time::Duration::from_secs(10);
        while !watch.exited() && std::time::Instant::now() < deadline {
            std::thread::sleep(std::time::Duration::from_millis(5));
        }
        assert!(watch.exited(), "`true` exits at once");
        child.wait().expect("wait");
    }

    #[test]
    fn this_process_is_alive_and_a_pid_out_of_range_is_refused() {
        let me = ProcessExit::open(std::process::id()).expect("pidfd_open on self");
        assert!(!me.exited());
        assert!(matches!(ProcessExit::open(u32::MAX), Err(WatchError::Unwatchable { .. })), "a pid out of range");
        let mut child = std::process::Command::new("true").spawn().expect("spawn true");
        let pid = child.id();
        child.wait().expect("wait");
        assert!(matches!(ProcessExit::open(pid), Err(WatchError::Gone(p)) if p == pid), "a reaped child is gone");
    }
}
