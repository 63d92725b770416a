//! One guarded range of the wake segment's file mapped into this process
//! ([`super`]): the words, all the slots (the world), or one agent's slot.

use std::fs::File;
use std::os::fd::AsRawFd;
use std::path::Path;

use super::WakeError;
use safeswarm_os::sigbus::Guard;

/// Bytes `offset..offset + len` of the file, mapped shared and guarded
/// against SIGBUS (a truncated file reads as zero pages).
pub(super) struct Window {
    ptr: *mut u8,
    /// Where the mapping starts in the file [bytes, page-aligned].
    offset: usize,
    len: usize,
    guard: Option<Guard>,
}

/// The page size [bytes] (4 096 here).
fn page() -> usize {
    // SAFETY: sysconf takes no pointer; a failure (-1) falls back below.
    let p = unsafe { libc::sysconf(libc::_SC_PAGESIZE) };
    usize::try_from(p).ok().filter(|&p| p.is_power_of_two()).unwrap_or(4096)
}

impl Window {
    /// Maps the pages of `file` that hold bytes `start..end`.
    pub(super) fn new(file: &File, path: &Path, start: usize, end: usize) -> Result<Self, WakeError> {
        let offset = start & !(page() - 1);
        let len = end - offset;
        let at = libc::off_t::try_from(offset).map_err(|_| WakeError::Invalid {
            path: path.to_owned(),
            rule: format!("offset {offset} past what mmap takes"),
        })?;
        // SAFETY: a fresh shared mapping of `len` bytes of an open file at a
        // page-aligned offset; the pointer is checked below. A later
        // truncation is caught (Guard).
        let ptr = unsafe {
            libc::mmap(
                std::ptr::null_mut(),
                len,
                libc::PROT_READ | libc::PROT_WRITE,
                libc::MAP_SHARED,
                file.as_raw_fd(),
                at,
            )
        };
        if ptr == libc::MAP_FAILED {
            let source = std::io::Error::last_os_error();
            return Err(WakeError::File { path: path.to_owned(), what: "mapping it", source });
        }
        // Unmapped again on drop if the guard cannot be had.
        let mut w = Self { ptr: ptr.cast(), offset, len, guard: None };
        let guard = Guard::register(ptr, len).map_err(|source| WakeError::Guard { path: path.to_owned(), source })?;
        w.guard = Some(guard);
        Ok(w)
    }

    /// The first mapped byte (byte `offset` of the file).
    pub(super) fn base(&self) -> *mut u8 {
        self.ptr
    }

    /// Where byte `at..at + len` of the file is in this mapping, if it is.
    pub(super) fn at(&self, at: usize, len: usize) -> Option<*mut u8> {
        let inside = at >= self.offset && at + len <= self.offset + self.len;
        // SAFETY: in bounds of the mapping, checked just above.
        inside.then(|| unsafe { self.ptr.add(at - self.offset) })
    }

    /// Whether a SIGBUS replaced the mapping by zero pages.
    pub(super) fn faulted(&self) -> bool {
        self.guard.as_ref().is_some_and(Guard::faulted)
    }
}

impl Drop for Window {
    fn drop(&mut self) {
        // Unguarded first: the range is no longer ours once unmapped.
        drop(self.guard.take());
        // SAFETY: the mapping made in `new`, unmapped once.
        unsafe { libc::munmap(self.ptr.cast(), self.len) };
    }
}
