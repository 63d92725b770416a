//! Sleeping until one iceoryx2 listener has a notification: one `ppoll(2)`
//! on the listener's file descriptor.
//!
//! A process that waits on a single listener needs no WaitSet. Attaching a
//! listener to an iceoryx2 0.10 WaitSet costs six system calls (it opens
//! and reads /proc/sys/fs/epoll/max_user_watches, then `epoll_ctl` in and
//! out), so an agent that attached for each wait paid them every tick.
//! The wait is not a spin: the process sleeps in the
//! kernel until the descriptor is readable, the time-out passes or a
//! signal arrives.

use std::io;
use std::time::Duration;

use iceoryx2::prelude::FileDescriptorBased;

/// How a wait ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Readable {
    /// A notification is waiting (read it with the listener's `try_wait`).
    Ready,
    /// The time-out passed first.
    TimedOut,
    /// A signal arrived (see `signals::requested`).
    Interrupted,
}

/// Sleeps until `source` is readable, at most `timeout`.
///
/// # Errors
/// `ppoll` failed other than by a signal, or reported the descriptor
/// closed or invalid.
pub fn wait_readable(source: &impl FileDescriptorBased, timeout: Duration) -> io::Result<Readable> {
    // SAFETY: the descriptor is borrowed for the call only; `source` owns
    // it and outlives the call, and ppoll neither closes nor keeps it.
    let fd = unsafe { source.file_descriptor().native_handle() };
    let mut poll = libc::pollfd { fd, events: libc::POLLIN, revents: 0 };
    let spec = libc::timespec {
        tv_sec: libc::time_t::try_from(timeout.as_secs()).unwrap_or(libc::time_t::MAX),
        tv_nsec: libc::c_long::from(timeout.subsec_nanos()),
    };
    // SAFETY: one valid pollfd, a valid timespec, no signal mask change.
    let n = unsafe { libc::ppoll(&mut poll, 1, &spec, std::ptr::null()) };
    if n < 0 {
        let e = io::Error::last_os_error();
        return if e.kind() == io::ErrorKind::Interrupted { Ok(Readable::Interrupted) } else { Err(e) };
    }
    if n == 0 {
        return Ok(Readable::TimedOut);
    }
    if poll.revents & (libc::POLLERR | libc::POLLHUP | libc::POLLNVAL) != 0 && poll.revents & libc::POLLIN == 0 {
        return Err(io::Error::other(format!("the listener's descriptor {fd} reported {:#x}", poll.revents)));
    }
    Ok(Readable::Ready)
}

#[cfg(test)]
mod tests {
    use std::os::fd::AsRawFd;
    use std::os::unix::net::UnixDatagram;

    use iceoryx2::prelude::FileDescriptor;

    use super::*;

    /// A datagram socket pair standing in for a listener's socket.
    struct Wrapped(FileDescriptor);

    impl FileDescriptorBased for Wrapped {
        fn file_descriptor(&self) -> &FileDescriptor {
            &self.0
        }
    }

    fn pair() -> (UnixDatagram, Wrapped, UnixDatagram) {
        let (a, b) = UnixDatagram::pair().expect("socket pair");
        let fd = FileDescriptor::non_owning_new(b.as_raw_fd()).expect("a valid descriptor");
        (a, Wrapped(fd), b)
    }

    #[test]
    fn an_empty_listener_times_out_and_a_notified_one_is_ready() {
        let (tx, rx, _keep) = pair();
        assert_eq!(wait_readable(&rx, Duration::from_millis(20)).expect("poll"), Readable::TimedOut);
        tx.send(&[1]).expect("send");
        assert_eq!(wait_readable(&rx, Duration::from_secs(5)).expect("poll"), Readable::Ready);
    }
}
