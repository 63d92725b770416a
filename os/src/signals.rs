//! The one owner of the termination signals of every safeswarm process.
//!
//! iceoryx2 would install its own handlers on the first wait and report an
//! interrupted wait (EINTR) as `Interrupt`, which a stop/continue
//! (SIGSTOP then SIGCONT, Ctrl-Z then `fg`, a debugger attaching) also
//! causes. So its signal handling is disabled on every node and WaitSet
//! ([`MODE`]), and [`install`] handles SIGINT, SIGTERM and SIGHUP here: the
//! handler only records the signal, without `SA_RESTART`, so a blocking wait
//! wakes with EINTR and the caller checks [`requested`]. An interrupted wait
//! without a recorded signal is not a request to stop.

use std::sync::atomic::{AtomicI32, Ordering};

use iceoryx2::prelude::{SignalHandlingMode, WaitSetBuilder};

/// iceoryx2's signal handling on every node and WaitSet: none (this module
/// owns the signals).
pub const MODE: SignalHandlingMode = SignalHandlingMode::Disabled;

/// The signals that end a process: Ctrl-C, a termination request and a
/// closed terminal.
pub const TERMINATING: [i32; 3] = [libc::SIGINT, libc::SIGTERM, libc::SIGHUP];

/// The first terminating signal received (0: none).
static RECEIVED: AtomicI32 = AtomicI32::new(0);

extern "C" fn record(sig: libc::c_int) {
    // Async-signal-safe: one atomic store; the first signal is kept.
    let _ = RECEIVED.compare_exchange(0, sig, Ordering::SeqCst, Ordering::SeqCst);
}

/// Installs the handler for SIGINT, SIGTERM and SIGHUP (call first in
/// `main`, before any iceoryx2 object exists). A signal the process was
/// started with ignored (`nohup` ignores SIGHUP; a shell ignores SIGINT for
/// a background job) stays ignored.
///
/// # Errors
/// The kernel refused a `sigaction`.
pub fn install() -> std::io::Result<()> {
    for sig in TERMINATING {
        if ignored(sig)? {
            continue;
        }
        // SAFETY: a zeroed sigaction is valid; the handler is an
        // `extern "C" fn(c_int)` that only does an atomic store; no
        // SA_RESTART, so blocking calls return EINTR.
        let rc = unsafe {
            let mut action: libc::sigaction = std::mem::zeroed();
            action.sa_sigaction = record as extern "C" fn(libc::c_int) as libc::sighandler_t;
            action.sa_flags = 0;
            libc::sigemptyset(&raw mut action.sa_mask);
            libc::sigaction(sig, &raw const action, std::ptr::null_mut())
        };
        if rc != 0 {
            return Err(std::io::Error::last_os_error());
        }
    }
    Ok(())
}

/// Whether `sig` is ignored now.
fn ignored(sig: i32) -> std::io::Result<bool> {
    // SAFETY: querying only (a null new action); `old` is a valid out-pointer.
    let (rc, old) = unsafe {
        let mut old: libc::sigaction = std::mem::zeroed();
        (libc::sigaction(sig, std::ptr::null(), &raw mut old), old)
    };
    if rc != 0 {
        return Err(std::io::Error::last_os_error());
    }
    Ok(old.sa_sigaction == libc::SIG_IGN)
}

/// The terminating signal received so far, if any.
#[must_use]
pub fn requested() -> Option<i32> {
    match RECEIVED.load(Ordering::SeqCst) {
        0 => None,
        s => Some(s),
    }
}

/// The signal's name (SIGINT, SIGTERM, SIGHUP, or its number).
#[must_use]
pub fn name(sig: i32) -> String {
    match sig {
        libc::SIGINT => "SIGINT".into(),
        libc::SIGTERM => "SIGTERM".into(),
        libc::SIGHUP => "SIGHUP".into(),
        s => format!("signal {s}"),
    }
}

/// A WaitSet builder with iceoryx2's signal handling disabled.
#[must_use]
pub fn waitset() -> WaitSetBuilder {
    WaitSetBuilder::new().signal_handling_mode(MODE)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_raised_signal_is_recorded_not_fatal() {
        install().unwrap();
        assert_eq!(requested(), None);
        // SAFETY: raising a signal whose handler is installed above.
        unsafe { libc::raise(libc::SIGHUP) };
        assert_eq!(requested(), Some(libc::SIGHUP));
        assert_eq!(name(libc::SIGHUP), "SIGHUP");
    }
}
