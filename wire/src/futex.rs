//! The two Linux futex operations the one-wake-up tick path needs
//! ([`crate::wake`]): wait while a shared 32-bit word holds a value, until
//! an absolute deadline on CLOCK_MONOTONIC, and wake every waiter of a word.
//!
//! Both operate on words in a `MAP_SHARED` mapping, so the futexes are the
//! shared (not `FUTEX_PRIVATE_FLAG`) kind: the kernel keys them by the
//! mapped page, and processes that map the same file meet on the same word.

use std::sync::atomic::AtomicU32;

/// Why [`wait_while`] returned.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Woken {
    /// A wake on the word, or the word no longer held the value (the caller
    /// re-reads the word: a wake-up may be spurious).
    Changed,
    /// The deadline passed.
    TimedOut,
    /// A signal arrived (the signal handlers do not set `SA_RESTART`).
    Interrupted,
    /// The kernel could not read the word (EFAULT: the file under a shared
    /// mapping shrank past it). The caller stops using the word.
    Unreadable,
}

/// Sleeps while `word` holds `value`, at most until `deadline_ns` on
/// CLOCK_MONOTONIC (`FUTEX_WAIT_BITSET`, whose timeout is absolute: a
/// retried wait never stretches the deadline).
///
/// The kernel compares the word with `value` atomically with queueing the
/// caller, so a wake that happens after the caller read the word and before
/// it slept is never lost: the call returns at once with [`Woken::Changed`].
pub fn wait_while(word: &AtomicU32, value: u32, deadline_ns: u64) -> Woken {
    let ts = libc::timespec {
        tv_sec: (deadline_ns / 1_000_000_000) as libc::time_t,
        tv_nsec: (deadline_ns % 1_000_000_000) as libc::c_long,
    };
    // SAFETY: `word` is a live, aligned 32-bit atomic for the whole call; the
    // timespec is valid; FUTEX_WAIT_BITSET reads the word and may sleep, and
    // touches no other memory (the two trailing arguments are unused by it
    // apart from the bitset).
    let rc = unsafe {
        libc::syscall(
            libc::SYS_futex,
            word.as_ptr(),
            libc::FUTEX_WAIT_BITSET,
            value,
            &raw const ts,
            std::ptr::null::<u32>(),
            libc::FUTEX_BITSET_MATCH_ANY,
        )
    };
    if rc == 0 {
        return Woken::Changed;
    }
    match std::io::Error::last_os_error().raw_os_error() {
        Some(libc::ETIMEDOUT) => Woken::TimedOut,
        Some(libc::EINTR) => Woken::Interrupted,
        Some(libc::EFAULT) => Woken::Unreadable,
        // EAGAIN: the word did not hold `value` when the kernel looked.
        _ => Woken::Changed,
    }
}

/// Wakes every process sleeping in [`wait_while`] on `word` (one system
/// call however many wait). Returns how many were woken.
pub fn wake_all(word: &AtomicU32) -> usize {
    wake(word, i32::MAX)
}

/// Wakes at most one process sleeping on `word`.
pub fn wake_one(word: &AtomicU32) -> usize {
    wake(word, 1)
}

fn wake(word: &AtomicU32, count: i32) -> usize {
    // SAFETY: `word` is a live, aligned 32-bit atomic; FUTEX_WAKE only uses
    // its address as the key and reads no memory.
    let rc = unsafe { libc::syscall(libc::SYS_futex, word.as_ptr(), libc::FUTEX_WAKE, count, 0usize, 0usize, 0u32) };
    usize::try_from(rc).unwrap_or(0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use safeswarm_os::clock::now_ns;
    use std::sync::Arc;
    use std::sync::atomic::Ordering;

    #[test]
    fn a_word_that_differs_returns_at_once() {
        let w = AtomicU32::new(7);
        assert_eq!(wait_while(&w, 6, now_ns() + 5_000_000_000), Woken::Changed);
    }

    #[test]
    fn the_deadline_is_absolute() {
        let w = AtomicU32::new(0);
        let start = now_ns();
        assert_eq!(wait_while(&w, 0, start + 20_000_000), Woken::TimedOut);
        assert!(now_ns() >= start + 20_000_000);
        assert_eq!(wait_while(&w, 0, start), Woken::TimedOut, "a deadline in the past returns at once");
    }

    #[test]
    fn a_wake_reaches_a_sleeper() {
        let w = Arc::new(AtomicU32::new(0));
        let sleeper = {
            let w = Arc::clone(&w);
            std::thread::spawn(move || {
                let deadline = now_ns() + 10_000_000_000;
                while w.load(Ordering::Acquire) == 0 {
                    assert_ne!(wait_while(&w, 0, deadline), Woken::TimedOut, "the wake was lost");
                }
            })
        };
        std::thread::sleep(std::time::Duration::from_millis(10));
        w.store(1, Ordering::Release);
        wake_all(&w);
        sleeper.join().expect("the sleeper saw the change");
    }
}
