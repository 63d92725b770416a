//! The SIGBUS guard with real mappings of a file that is then truncated.

use super::*;
use std::fs::File;
use std::os::fd::AsRawFd;

/// One page [bytes].
const PAGE: usize = 4096;

/// A shared mapping of a fresh one-page file in a scratch folder (the file
/// removed at once: the mapping keeps it) and the open file.
fn mapped(tag: &str) -> (*mut u32, File) {
    let path = std::env::temp_dir().join(format!("safeswarm-sigbus-{tag}-{}", std::process::id()));
    let file = File::options().read(true).write(true).create_new(true).open(&path).expect("a scratch file");
    let _ = std::fs::remove_file(&path);
    file.set_len(PAGE as u64).expect("sized");
    // SAFETY: a fresh shared mapping of a one-page file.
    let p = unsafe {
        libc::mmap(
            std::ptr::null_mut(),
            PAGE,
            libc::PROT_READ | libc::PROT_WRITE,
            libc::MAP_SHARED,
            file.as_raw_fd(),
            0,
        )
    };
    assert_ne!(p, libc::MAP_FAILED);
    (p.cast(), file)
}

#[test]
fn a_truncated_guarded_mapping_reads_zero_and_says_so() {
    let (p, file) = mapped("guarded");
    let guard = Guard::register(p.cast(), PAGE).expect("registered");
    // SAFETY: `p` is the live one-page mapping above.
    unsafe { p.write_volatile(7) };
    assert!(!guard.faulted());
    file.set_len(0).expect("truncated");
    // SAFETY: as above; the page is past the file's end now, so this read
    // raises SIGBUS, which the guard turns into a zero page.
    let after = unsafe { p.read_volatile() };
    assert_eq!(after, 0, "zero pages replaced the file's");
    assert!(guard.faulted());
    drop(guard);
    // SAFETY: the mapping (now anonymous) is unmapped once.
    unsafe { libc::munmap(p.cast(), PAGE) };
}

#[test]
fn a_sigbus_elsewhere_still_ends_the_process() {
    let (guarded, _g) = mapped("other-guarded");
    let guard = Guard::register(guarded.cast(), PAGE).expect("registered");
    let (p, file) = mapped("unguarded");
    file.set_len(0).expect("truncated");
    // SAFETY: the child only touches the unguarded mapping (raw memory) and
    // exits with `_exit`, both async-signal-safe after a fork.
    let pid = unsafe { libc::fork() };
    if pid == 0 {
        // SAFETY: past the file's end: SIGBUS, not ours.
        unsafe {
            let _ = p.read_volatile();
            libc::_exit(0);
        }
    }
    assert!(pid > 0, "fork");
    let mut status = 0;
    // SAFETY: waiting for our own child.
    assert_eq!(unsafe { libc::waitpid(pid, &raw mut status, 0) }, pid);
    assert!(libc::WIFSIGNALED(status), "the child must die of its SIGBUS, status {status:#x}");
    assert_eq!(libc::WTERMSIG(status), libc::SIGBUS);
    assert!(!guard.faulted(), "another range's fault is not this one's");
}
