//! A SIGBUS on a shared mapping whose file another process shrank is
//! survived, not fatal: the handler maps anonymous zero pages over the
//! mapping, marks it faulted, and returns, so the access that faulted reads
//! zero and the owner sees [`Guard::faulted`] (docs/runtime.md §18, "What is
//! checked in the segment").
//!
//! Only the ranges registered here ([`Guard::register`]) are handled. A
//! SIGBUS anywhere else goes to the handler that was installed before this
//! one (Rust's own, for a stack overflow), or ends the process as it would
//! have without this module: the default action is put back and the signal
//! raised again (a fault re-faults when the handler returns).

use std::sync::OnceLock;
use std::sync::atomic::{AtomicU8, AtomicUsize, Ordering};

/// Most ranges registered at once in one process (a world holds one, an
/// agent one; the in-process tests up to 65).
pub const SLOTS: usize = 256;

/// A slot's states.
const FREE: u8 = 0;
/// Being filled by [`Guard::register`]: not yet a range.
const FILLING: u8 = 1;
/// A live range.
const ACTIVE: u8 = 2;
/// A live range the handler has replaced by zero pages.
const FAULTED: u8 = 3;

/// One registered range.
struct Slot {
    state: AtomicU8,
    start: AtomicUsize,
    len: AtomicUsize,
}

#[allow(clippy::declare_interior_mutable_const)]
const EMPTY: Slot = Slot { state: AtomicU8::new(FREE), start: AtomicUsize::new(0), len: AtomicUsize::new(0) };

static TABLE: [Slot; SLOTS] = [EMPTY; SLOTS];

/// The SIGBUS action before [`install`] (Rust's, or the default).
static PREVIOUS: OnceLock<Previous> = OnceLock::new();

/// A copy of the action found at installation.
struct Previous(libc::sigaction);

// SAFETY: a plain C struct of integers and function addresses, written once
// before the handler is installed and only read afterwards.
unsafe impl Sync for Previous {}
// SAFETY: it owns nothing (no pointer it frees, no thread-bound state):
// moving it to another thread moves only the copied bits.
unsafe impl Send for Previous {}

/// Registering a range failed.
#[derive(Debug, thiserror::Error)]
pub enum GuardError {
    /// Every slot is taken.
    #[error("more than {SLOTS} shared segments guarded against SIGBUS in one process")]
    Full,
    /// The kernel refused the handler.
    #[error("installing the SIGBUS handler: {0}")]
    Install(std::io::Error),
}

/// A registered range; dropping it unregisters the range (drop it before
/// unmapping).
#[derive(Debug)]
pub struct Guard {
    slot: usize,
}

impl Guard {
    /// Guards the mapping `[start, start + len)` (page-aligned `start`,
    /// `len` a whole number of pages or the mapping's length): a SIGBUS in
    /// it from now on maps zero pages over all of it.
    ///
    /// # Errors
    /// Every slot is taken, or the handler cannot be installed.
    pub fn register(start: *mut libc::c_void, len: usize) -> Result<Self, GuardError> {
        install()?;
        let slot = TABLE
            .iter()
            .position(|s| s.state.compare_exchange(FREE, FILLING, Ordering::AcqRel, Ordering::Acquire).is_ok())
            .ok_or(GuardError::Full)?;
        let s = &TABLE[slot];
        s.start.store(start as usize, Ordering::Relaxed);
        s.len.store(len, Ordering::Relaxed);
        s.state.store(ACTIVE, Ordering::Release);
        Ok(Self { slot })
    }

    /// Whether a SIGBUS hit the range: it now holds zero pages, not the
    /// file.
    #[must_use]
    pub fn faulted(&self) -> bool {
        TABLE[self.slot].state.load(Ordering::Acquire) == FAULTED
    }
}

impl Drop for Guard {
    fn drop(&mut self) {
        TABLE[self.slot].state.store(FREE, Ordering::Release);
    }
}

/// Installs the handler once per process.
fn install() -> Result<(), GuardError> {
    static INSTALLED: OnceLock<Result<(), i32>> = OnceLock::new();
    let done = INSTALLED.get_or_init(|| {
        // SAFETY: a zeroed sigaction is valid; querying first, then setting
        // an SA_SIGINFO handler that only makes async-signal-safe calls.
        unsafe {
            let mut old: libc::sigaction = std::mem::zeroed();
            if libc::sigaction(libc::SIGBUS, std::ptr::null(), &raw mut old) != 0 {
                return Err(std::io::Error::last_os_error().raw_os_error().unwrap_or(0));
            }
            let _ = PREVIOUS.set(Previous(old));
            let mut action: libc::sigaction = std::mem::zeroed();
            action.sa_sigaction =
                on_sigbus as extern "C" fn(libc::c_int, *mut libc::siginfo_t, *mut libc::c_void) as libc::sighandler_t;
            action.sa_flags = libc::SA_SIGINFO | libc::SA_ONSTACK;
            libc::sigemptyset(&raw mut action.sa_mask);
            if libc::sigaction(libc::SIGBUS, &raw const action, std::ptr::null_mut()) != 0 {
                return Err(std::io::Error::last_os_error().raw_os_error().unwrap_or(0));
            }
        }
        Ok(())
    });
    done.map_err(|e| GuardError::Install(std::io::Error::from_raw_os_error(e)))
}

/// The handler: zero pages over a registered range that faulted, else the
/// previous action. Async-signal-safe: atomics, `mmap`, `sigaction`,
/// `raise`.
extern "C" fn on_sigbus(sig: libc::c_int, info: *mut libc::siginfo_t, ctx: *mut libc::c_void) {
    // SAFETY: the kernel passes a valid siginfo to an SA_SIGINFO handler.
    let (code, addr) = unsafe { ((*info).si_code, (*info).si_addr() as usize) };
    // A signal sent by a process (si_code <= 0) has no faulting address.
    if code <= 0 {
        pass_on(sig, info, ctx);
        return;
    }
    for s in &TABLE {
        let state = s.state.load(Ordering::Acquire);
        if state != ACTIVE && state != FAULTED {
            continue;
        }
        let (start, len) = (s.start.load(Ordering::Relaxed), s.len.load(Ordering::Relaxed));
        if addr < start || addr >= start + len {
            continue;
        }
        // SAFETY: the range is a live mapping of its owner (registered and
        // not yet unregistered, which happens before it is unmapped);
        // MAP_FIXED replaces exactly it with private zero pages.
        let p = unsafe {
            libc::mmap(
                start as *mut libc::c_void,
                len,
                libc::PROT_READ | libc::PROT_WRITE,
                libc::MAP_PRIVATE | libc::MAP_ANONYMOUS | libc::MAP_FIXED,
                -1,
                0,
            )
        };
        if p != libc::MAP_FAILED {
            s.state.store(FAULTED, Ordering::Release);
            return;
        }
        break;
    }
    pass_on(sig, info, ctx);
}

/// A SIGBUS that is not ours: to the previous handler, or the default
/// action (which ends the process).
fn pass_on(sig: libc::c_int, info: *mut libc::siginfo_t, ctx: *mut libc::c_void) {
    let previous = PREVIOUS.get().map(|p| p.0);
    // SAFETY: calling the previous handler with the arguments this one got,
    // as the kernel would have; or putting back the default action and
    // raising the signal, which is delivered when this handler returns.
    unsafe {
        if let Some(old) = previous
            && old.sa_sigaction != libc::SIG_DFL
            && old.sa_sigaction != libc::SIG_IGN
        {
            if old.sa_flags & libc::SA_SIGINFO != 0 {
                let f: extern "C" fn(libc::c_int, *mut libc::siginfo_t, *mut libc::c_void) =
                    std::mem::transmute(old.sa_sigaction);
                f(sig, info, ctx);
            } else {
                let f: extern "C" fn(libc::c_int) = std::mem::transmute(old.sa_sigaction);
                f(sig);
            }
            return;
        }
        let mut dfl: libc::sigaction = std::mem::zeroed();
        dfl.sa_sigaction = libc::SIG_DFL;
        libc::sigaction(sig, &raw const dfl, std::ptr::null_mut());
        // A fault re-faults on return; a sent signal must be sent again.
        if (*info).si_code <= 0 {
            libc::raise(sig);
        }
    }
}

#[cfg(test)]
#[path = "sigbus_tests.rs"]
mod tests;
