//! A connection's socket under its deadlines: every read and write is
//! given the time left, so a client that trickles bytes (or takes them one
//! at a time) gets no more than the deadline in all, not per call.

use std::io::{self, Read, Write};
use std::net::TcpStream;
use std::os::fd::AsRawFd;
use std::time::{Duration, Instant};

use super::limits::{Limits, Slot, Wait, set_stall};

/// An admitted connection: its socket, its slot and the limits.
pub struct Conn<'a> {
    /// The socket.
    pub stream: &'a TcpStream,
    /// Its slot (stalled while it waits on the client).
    pub slot: &'a Slot,
    /// The server's limits.
    pub limits: &'a Limits,
    /// When it was accepted (the head's deadline counts from here).
    pub accepted: Instant,
}

/// The time left before `deadline`; `TimedOut` when none is.
fn left(deadline: Instant) -> io::Result<Duration> {
    let d = deadline.saturating_duration_since(Instant::now());
    if d.is_zero() { Err(io::ErrorKind::TimedOut.into()) } else { Ok(d) }
}

/// Whether `e` is a socket timeout (Linux says `WouldBlock`).
pub fn timed_out(e: &io::Error) -> bool {
    matches!(e.kind(), io::ErrorKind::TimedOut | io::ErrorKind::WouldBlock)
}

impl Conn<'_> {
    /// Reads into `buf` before the head's deadline.
    ///
    /// # Errors
    /// The deadline passed (a timeout, see [`timed_out`]) or the socket failed.
    pub fn read_head(&self, buf: &mut [u8]) -> io::Result<usize> {
        self.stream.set_read_timeout(Some(left(self.accepted + self.limits.head_deadline)?))?;
        (&mut &*self.stream).read(buf)
    }

    /// Writes `parts` completely within the write deadline (renewed after
    /// every `write_renewal` bytes); the slot is stalled meanwhile.
    ///
    /// # Errors
    /// The deadline passed or the socket failed: the caller closes.
    pub fn send(&self, parts: &[&[u8]]) -> io::Result<()> {
        set_stall(&self.slot.stall, Some(Wait::Write));
        let (mut deadline, mut taken) = (Instant::now() + self.limits.write_deadline, 0);
        for part in parts {
            let mut rest = *part;
            while !rest.is_empty() {
                self.stream.set_write_timeout(Some(left(deadline)?))?;
                match (&mut &*self.stream).write(rest) {
                    Ok(0) => return Err(io::ErrorKind::WriteZero.into()),
                    Ok(n) => {
                        rest = &rest[n..];
                        taken += n;
                        if taken >= self.limits.write_renewal {
                            (deadline, taken) = (Instant::now() + self.limits.write_deadline, 0);
                        }
                    }
                    Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
                    Err(e) => return Err(e),
                }
            }
        }
        set_stall(&self.slot.stall, None);
        Ok(())
    }

    /// Caps the socket's kernel send buffer at `bytes` (a stream's: see
    /// [`Limits::stream_send_buffer`]).
    ///
    /// # Errors
    /// The kernel refused.
    pub fn limit_send_buffer(&self, bytes: usize) -> io::Result<()> {
        let size = libc::c_int::try_from(bytes).unwrap_or(libc::c_int::MAX);
        let len = libc::socklen_t::try_from(size_of::<libc::c_int>()).unwrap_or(4);
        // SAFETY: the descriptor is the socket `self.stream` holds open for
        // the call; the option value is a c_int that outlives the call and
        // `len` is its size.
        let r = unsafe {
            libc::setsockopt(self.stream.as_raw_fd(), libc::SOL_SOCKET, libc::SO_SNDBUF, (&raw const size).cast(), len)
        };
        if r == 0 { Ok(()) } else { Err(io::Error::last_os_error()) }
    }
}
