//! An absolute-deadline timer a WaitSet can wait on: a Linux timerfd on
//! CLOCK_MONOTONIC. The WaitSet's own timeouts are rounded up to whole
//! milliseconds (epoll); a timerfd wakes it at the
//! deadline itself, so the world blocks precisely without spinning.

use iceoryx2::prelude::{FileDescriptor, FileDescriptorBased, SynchronousMultiplexing};

/// A one-shot timer armed to absolute CLOCK_MONOTONIC deadlines.
#[derive(Debug)]
pub struct DeadlineTimer {
    fd: FileDescriptor,
}

impl DeadlineTimer {
    /// A disarmed timer.
    ///
    /// # Errors
    /// The kernel refused a timerfd.
    pub fn new() -> std::io::Result<Self> {
        // SAFETY: plain syscall with constant flags.
        let raw = unsafe { libc::timerfd_create(libc::CLOCK_MONOTONIC, libc::TFD_NONBLOCK | libc::TFD_CLOEXEC) };
        let fd = FileDescriptor::new(raw).ok_or_else(std::io::Error::last_os_error)?;
        Ok(Self { fd })
    }

    fn raw(&self) -> i32 {
        // SAFETY: the descriptor is owned by self and open.
        unsafe { self.fd.native_handle() }
    }

    /// Arms the timer to fire at `deadline_ns` (CLOCK_MONOTONIC); a deadline in
    /// the past fires at once.
    ///
    /// # Errors
    /// The kernel refused the setting.
    pub fn arm(&self, deadline_ns: u64) -> std::io::Result<()> {
        self.clear();
        let ns = deadline_ns.max(1);
        let spec = libc::itimerspec {
            it_interval: libc::timespec { tv_sec: 0, tv_nsec: 0 },
            it_value: libc::timespec {
                tv_sec: (ns / 1_000_000_000) as libc::time_t,
                tv_nsec: (ns % 1_000_000_000) as libc::c_long,
            },
        };
        // SAFETY: valid fd and itimerspec; the old value is not requested.
        let rc = unsafe {
            libc::timerfd_settime(self.raw(), libc::TFD_TIMER_ABSTIME, &raw const spec, std::ptr::null_mut())
        };
        if rc == 0 { Ok(()) } else { Err(std::io::Error::last_os_error()) }
    }

    /// Consumes an expiry, if any (the descriptor is readable until then).
    pub fn clear(&self) {
        let mut buf = [0u8; 8];
        // SAFETY: reads at most 8 bytes into a valid buffer; non-blocking.
        let _ = unsafe { libc::read(self.raw(), buf.as_mut_ptr().cast(), buf.len()) };
    }
}

impl FileDescriptorBased for DeadlineTimer {
    fn file_descriptor(&self) -> &FileDescriptor {
        &self.fd
    }
}

impl SynchronousMultiplexing for DeadlineTimer {}

#[cfg(test)]
mod tests {
    use super::*;
    use iceoryx2::prelude::{CallbackProgression, WaitSetBuilder, ipc};
    use safeswarm_os::clock::now_ns;

    #[test]
    fn wakes_a_waitset_at_a_sub_millisecond_deadline() {
        let timer = DeadlineTimer::new().unwrap();
        let waitset = WaitSetBuilder::new().create::<ipc::Service>().unwrap();
        let _guard = waitset.attach_notification(&timer).unwrap();
        let start = now_ns();
        timer.arm(start + 300_000).unwrap();
        let mut fired = false;
        while !fired {
            waitset
                .wait_and_process_once_with_timeout(
                    |_| {
                        fired = true;
                        CallbackProgression::Continue
                    },
                    std::time::Duration::from_secs(5),
                )
                .unwrap();
        }
        assert!(now_ns() >= start + 300_000, "fired before its deadline");
        timer.clear();
    }
}
