//! Clients that try to take the map's server from everyone else, each from
//! a loopback address of its choice (the socket is bound to it before it
//! connects): slowloris connections, that send a request head one byte at a
//! time and never end it, and `/stream` clients that never read.

use std::io::{self, Read, Write};
use std::net::{Ipv4Addr, SocketAddr, TcpStream};
use std::os::fd::{AsRawFd, FromRawFd, OwnedFd};
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// A slowloris sends its next byte this often [s]: well within the old
/// server's 5 s per-read timeout.
pub const TRICKLE: Duration = Duration::from_secs(2);

fn sockaddr(ip: Ipv4Addr, port: u16) -> libc::sockaddr_in {
    libc::sockaddr_in {
        sin_family: libc::sa_family_t::try_from(libc::AF_INET).expect("AF_INET"),
        sin_port: port.to_be(),
        sin_addr: libc::in_addr { s_addr: u32::from(ip).to_be() },
        sin_zero: [0; 8],
    }
}

/// A TCP connection from `local` (any port) to `server`.
pub fn connect_from(local: Ipv4Addr, server: SocketAddr) -> io::Result<TcpStream> {
    let SocketAddr::V4(server) = server else { return Err(io::ErrorKind::Unsupported.into()) };
    let len = libc::socklen_t::try_from(size_of::<libc::sockaddr_in>()).expect("sockaddr_in size");
    // SAFETY: plain socket(2); the result is checked before use.
    let fd = unsafe { libc::socket(libc::AF_INET, libc::SOCK_STREAM | libc::SOCK_CLOEXEC, 0) };
    if fd < 0 {
        return Err(io::Error::last_os_error());
    }
    // SAFETY: `fd` is a descriptor just opened and owned by nothing else.
    let fd = unsafe { OwnedFd::from_raw_fd(fd) };
    let (from, to) = (sockaddr(local, 0), sockaddr(*server.ip(), server.port()));
    // SAFETY: `fd` is open; each address is a sockaddr_in that outlives its call, `len` its size.
    if unsafe { libc::bind(fd.as_raw_fd(), (&raw const from).cast(), len) } != 0 {
        return Err(io::Error::last_os_error());
    }
    // SAFETY: `fd` is open; `to` is a sockaddr_in that outlives the call, `len` its size.
    if unsafe { libc::connect(fd.as_raw_fd(), (&raw const to).cast(), len) } != 0 {
        return Err(io::Error::last_os_error());
    }
    Ok(TcpStream::from(fd))
}

/// Whether the server has answered (or closed) `s`, without waiting.
pub fn answered(s: &TcpStream) -> bool {
    s.set_nonblocking(true).expect("nonblocking");
    let got = s.peek(&mut [0u8; 1]);
    s.set_nonblocking(false).expect("blocking");
    got.is_ok()
}

/// `n` connections from `local` that each send `first` of a request head.
pub fn open(n: usize, local: Ipv4Addr, server: SocketAddr, first: &str) -> Vec<TcpStream> {
    let mut v = Vec::with_capacity(n);
    for _ in 0..n {
        let mut s = connect_from(local, server).expect("connects");
        // A refused one may be closed already: its answer is read later.
        let _ = s.write_all(first.as_bytes());
        v.push(s);
    }
    v
}

/// Sends one more byte of a never-ending header on every connection not
/// yet answered, every [`TRICKLE`], until the returned sender is dropped.
pub fn trickle(conns: &[TcpStream]) -> mpsc::Sender<()> {
    let clones: Vec<TcpStream> = conns.iter().map(|s| s.try_clone().expect("a clone")).collect();
    let (stop, stopped) = mpsc::channel::<()>();
    std::thread::spawn(move || {
        while let Err(mpsc::RecvTimeoutError::Timeout) = stopped.recv_timeout(TRICKLE) {
            for mut s in clones.iter().filter(|s| !answered(s)) {
                let _ = s.write_all(b"x");
            }
        }
    });
    stop
}

/// How the server treated one connection.
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq)]
pub struct Tally {
    /// Answered 503: refused at once.
    pub refused: usize,
    /// Answered 408: cut at the head's deadline.
    pub cut: usize,
    /// Closed without an answer (its slot given to a newcomer), or reset.
    pub closed: usize,
    /// Still open, no answer within the wait.
    pub held: usize,
}

/// Reads each connection's answer, waiting at most `wait` in all.
pub fn tally(conns: &mut [TcpStream], wait: Duration) -> Tally {
    let deadline = Instant::now() + wait;
    let mut t = Tally::default();
    for s in conns {
        let left = deadline.saturating_duration_since(Instant::now()).max(Duration::from_millis(1));
        s.set_read_timeout(Some(left)).expect("timeout");
        let mut head = [0u8; 12];
        match s.read(&mut head) {
            Ok(n) if head[..n].starts_with(b"HTTP/1.1 503") => t.refused += 1,
            Ok(n) if head[..n].starts_with(b"HTTP/1.1 408") => t.cut += 1,
            Err(e) if matches!(e.kind(), io::ErrorKind::WouldBlock | io::ErrorKind::TimedOut) => t.held += 1,
            _ => t.closed += 1,
        }
    }
    t
}

/// The bytes queued unread in `s`'s receive buffer.
fn queued(s: &TcpStream) -> usize {
    let mut n: libc::c_int = 0;
    // SAFETY: FIONREAD writes one c_int to the pointer, which outlives the call.
    let r = unsafe { libc::ioctl(s.as_raw_fd(), libc::FIONREAD, &raw mut n) };
    if r == 0 { usize::try_from(n).unwrap_or(0) } else { 0 }
}

/// Waits (at most `wait`) until no never-reading stream's receive buffer
/// has grown for a second: the server's writes to them have stalled.
/// Returns the bytes they hold.
pub fn until_full(streams: &[TcpStream], wait: Duration) -> Vec<usize> {
    let start = Instant::now();
    let mut last = (Vec::new(), Instant::now());
    loop {
        let now: Vec<usize> = streams.iter().map(queued).collect();
        if now != last.0 {
            last = (now.clone(), Instant::now());
        } else if last.1.elapsed() >= Duration::from_secs(1) || start.elapsed() > wait {
            return now;
        }
        // A bounded poll (up to `wait`) of a condition over time: unchanged for 1 s.
        std::thread::sleep(Duration::from_millis(200));
    }
}

/// Reads `s` to its end: the bytes read, or `None` if it is still open
/// (no byte came for `quiet`, or more than `most` came: the server writes on).
fn read_out(s: &mut TcpStream, quiet: Duration, most: usize) -> Option<usize> {
    let mut buf = vec![0u8; 64 << 10];
    let mut bytes = 0;
    s.set_read_timeout(Some(quiet)).ok()?;
    while bytes <= most {
        match s.read(&mut buf) {
            Ok(0) => return Some(bytes),
            Ok(n) => bytes += n,
            Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
            Err(e) if matches!(e.kind(), io::ErrorKind::WouldBlock | io::ErrorKind::TimedOut) => return None,
            Err(_) => return Some(bytes),
        }
    }
    None
}

/// Once [`until_full`] has returned for the never-reading `streams`,
/// leaves them unread for `unread` more, then reads each out
/// ([`read_out`]); those still open (on a starved machine the server may
/// not have got to them yet) are left unread until full again and go round
/// again, until `wait` has passed. Per stream, the bytes it held in the
/// round it ended in (`None`: never closed); and the rounds taken.
pub fn closed_while_unread(
    streams: &mut [TcpStream],
    unread: Duration,
    most: usize,
    wait: Duration,
) -> (Vec<Option<usize>>, usize) {
    let start = Instant::now();
    let (mut ended, mut rounds) = (vec![None; streams.len()], 0);
    loop {
        rounds += 1;
        // The test's subject: the streams left unread for `unread`.
        std::thread::sleep(unread);
        for (s, e) in streams.iter_mut().zip(&mut ended).filter(|(_, e)| e.is_none()) {
            *e = read_out(s, Duration::from_secs(1), most);
        }
        if ended.iter().all(Option::is_some) || start.elapsed() >= wait {
            return (ended, rounds);
        }
        // An ended stream holds nothing and keeps holding nothing.
        until_full(streams, wait);
    }
}
