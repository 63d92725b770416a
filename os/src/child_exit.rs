//! Whether any child of this process has exited and not been reaped yet,
//! in one system call however many children there are: `waitid(P_ALL, …,
//! WEXITED | WNOHANG | WNOWAIT)` looks at every child and reaps none.
//!
//! A world with N agents looking at each pending agent with `waitpid` on a
//! late tick made N system calls (at N = 128, a tenth of its thread's time
//! on a late tick, which made the next tick later: docs/performance.md §8);
//! it now looks per agent only when this says some child has exited.

/// Whether some child has exited (a zombie waiting to be reaped). False
/// when there are no children at all. On any other failure of `waitid`,
/// true: the caller then looks at each child, as it would without this.
#[must_use]
pub fn any_child_exited() -> bool {
    match look() {
        Ok(pid) => pid.is_some(),
        Err(e) => e.raw_os_error() != Some(libc::ECHILD),
    }
}

/// The process id of some child that has exited and not been reaped yet
/// (it stays waitable); `None` when none has, or `waitid` fails.
#[must_use]
pub fn exited_child() -> Option<u32> {
    look().ok().flatten()
}

/// One `waitid(P_ALL, …, WEXITED | WNOHANG | WNOWAIT)`.
fn look() -> std::io::Result<Option<u32>> {
    // SAFETY: a zeroed siginfo_t is valid; waitid writes at most one into it.
    let mut info: libc::siginfo_t = unsafe { std::mem::zeroed() };
    // SAFETY: valid pointer to `info`; WNOWAIT leaves the child waitable,
    // so no other reaper in this process loses its status.
    let rc = unsafe { libc::waitid(libc::P_ALL, 0, &raw mut info, libc::WEXITED | libc::WNOHANG | libc::WNOWAIT) };
    if rc != 0 {
        return Err(std::io::Error::last_os_error());
    }
    // SAFETY: waitid filled `info` (si_pid stays 0 when no child is waitable).
    let pid = unsafe { info.si_pid() };
    Ok(u32::try_from(pid).ok().filter(|&p| p != 0))
}
