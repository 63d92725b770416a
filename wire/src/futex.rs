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
/// retried wait never stretches the deadline). Any wake of the word ends
/// it ([`wait_while_in`] with every bit).
///
/// The kernel compares the word with `value` atomically with queueing the
/// caller, so a wake that happens after the caller read the word and before
/// it slept is never lost: the call returns at once with [`Woken::Changed`].
pub fn wait_while(word: &AtomicU32, value: u32, deadline_ns: u64) -> Woken {
    wait_while_in(word, value, deadline_ns, ANY)
}

/// Every waiter, whatever its bits.
const ANY: u32 = libc::FUTEX_BITSET_MATCH_ANY as u32;

/// The waiters' bit of a word that holds `value` ([`wait_while_in`]): one
/// of 32 classes, value mod 32. A word that counts up one at a time (a
/// tick word) so tells the sleepers on its current value from those still
/// on any of the 31 before it, which the kernel queues on the same word.
#[must_use]
pub const fn class_bit(value: u32) -> u32 {
    1 << (value & 31)
}

/// The bits of a wake ([`wake_in`]) that reaches every sleeper of a word
/// except those asleep on `value`'s class ([`class_bit`]): the sleepers
/// behind a word that now holds `value`.
#[must_use]
pub const fn behind(value: u32) -> u32 {
    !class_bit(value)
}

/// [`wait_while`], woken only by a wake whose bits share one with `bits`
/// (and by the word's change, a signal or the deadline as before).
pub fn wait_while_in(word: &AtomicU32, value: u32, deadline_ns: u64, bits: u32) -> Woken {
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
            bits,
        )
    };
    if rc == 0 {
        return Woken::Changed;
    }
    match std::io::Error::last_os_error().raw_os_error() {
        Some(libc::ETIMEDOUT) => Woken::TimedOut,
        Some(libc::EINTR) => Woken::Interrupted,
        Some(libc::EFAULT) => Woken::Unreadable,
        // EAGAIN: the word did not hold `value` when the kernel looked;
        // EINVAL (bits 0) cannot happen: every caller passes a bit.
        _ => Woken::Changed,
    }
}

/// Wakes every process sleeping in [`wait_while`] on `word` (one system
/// call however many wait). Returns how many were woken.
pub fn wake_all(word: &AtomicU32) -> usize {
    wake_in(word, usize::MAX, ANY)
}

/// Wakes at most one process sleeping on `word`.
pub fn wake_one(word: &AtomicU32) -> usize {
    wake_in(word, 1, ANY)
}

/// Wakes at most `count` processes sleeping on `word` whose bits share one
/// with `bits` (`FUTEX_WAKE_BITSET`; the kernel wakes them in the order
/// they slept, among equal priorities). Returns how many were woken.
pub fn wake_in(word: &AtomicU32, count: usize, bits: u32) -> usize {
    let count = i32::try_from(count).unwrap_or(i32::MAX);
    // SAFETY: `word` is a live, aligned 32-bit atomic; FUTEX_WAKE_BITSET
    // only uses its address as the key and reads no memory (the timeout
    // and second address are unused).
    let rc =
        unsafe { libc::syscall(libc::SYS_futex, word.as_ptr(), libc::FUTEX_WAKE_BITSET, count, 0usize, 0usize, bits) };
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

    /// A sleeper thread on `w` while it holds `value`, with that value's
    /// class bit; returns once the thread is asleep in the kernel (its
    /// state in /proc is `S`), so a wake after this reaches it or not by
    /// its bits alone, whatever the machine's speed.
    fn sleeper_on(w: &Arc<AtomicU32>, value: u32) -> std::thread::JoinHandle<Woken> {
        let (tx, rx) = std::sync::mpsc::channel();
        let w = Arc::clone(w);
        let t = std::thread::spawn(move || {
            // SAFETY: gettid takes no arguments and cannot fail.
            tx.send(unsafe { libc::gettid() }).unwrap();
            wait_while_in(&w, value, now_ns() + 20_000_000_000, class_bit(value))
        });
        let tid = rx.recv().unwrap();
        let stat = format!("/proc/self/task/{tid}/stat");
        let asleep = || {
            std::fs::read_to_string(&stat).is_ok_and(|s| s.rsplit(')').next().unwrap().trim_start().starts_with('S'))
        };
        let deadline = now_ns() + 10_000_000_000;
        while !asleep() {
            assert!(now_ns() < deadline, "the sleeper never slept");
            std::thread::sleep(std::time::Duration::from_millis(1));
        }
        t
    }

    #[test]
    fn a_wake_behind_a_value_leaves_its_sleepers_and_reaches_every_older_one() {
        // Sleepers on values 5, 6 and 7 of one word; the word now holds 7.
        // A wake behind 7 reaches the two on older values (6, and 5 two
        // ticks behind), not the one already on 7.
        let w = Arc::new(AtomicU32::new(5));
        let two_behind = sleeper_on(&w, 5);
        w.store(6, Ordering::Release);
        let one_behind = sleeper_on(&w, 6);
        w.store(7, Ordering::Release);
        let current = sleeper_on(&w, 7);
        assert_eq!(wake_in(&w, usize::MAX, behind(7)), 2, "the two on older values");
        assert_eq!(two_behind.join().unwrap(), Woken::Changed);
        assert_eq!(one_behind.join().unwrap(), Woken::Changed);
        assert!(!current.is_finished(), "the sleeper on the current value sleeps on");
        assert_eq!(wake_in(&w, usize::MAX, class_bit(7)), 1);
        assert_eq!(current.join().unwrap(), Woken::Changed);
    }
}
