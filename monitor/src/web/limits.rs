//! What the map's server lets one client hold, and who gives way when it
//! is full. Every connection has a slot in the [`Registry`] from accept to
//! close. A slot is *stalled* while the server waits on the client: for its
//! request head ([`Wait::Head`], from accept), or for a response or frame
//! to be taken ([`Wait::Write`]). A browser does either in milliseconds, a
//! slowloris or a reader that never reads does not.
//!
//! Admission, for a connection from address A:
//! 1. A holds fewer than [`Limits::max_per_address`] slots and the server
//!    fewer than [`Limits::max_connections`]: admitted.
//! 2. Otherwise the newcomer takes a slot of that scope (A's slots when A
//!    is at its cap, all slots when the server is full): of those waiting
//!    for their head (at any age) or stalled on a write for at least
//!    [`Limits::evict_after`], the one stalled longest is closed (its socket
//!    shut down, its thread ends at once).
//! 3. Otherwise (every slot of the scope is busy with a client that reads,
//!    or has stalled on a write only briefly) the newcomer gets 503.
//!
//! So a newcomer is refused only by slots that are being served: while
//! slots are held by heads that have not come in, a new connection always
//! gets one, and the oldest head gives way (a browser's head, in within
//! milliseconds, goes only after every older one has). A client that
//! stalls holds its slots only until someone needs them, and one that makes
//! no progress at most [`Limits::head_deadline`] or [`Limits::write_deadline`]
//! in any case; a client that reads fine is never closed for a newcomer. A
//! shut-down slot's thread may take a moment to end: the threads can
//! briefly outnumber the caps by those.

use std::net::{IpAddr, Shutdown, TcpStream};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex, PoisonError};
use std::time::{Duration, Instant};

/// The server's limits; [`Limits::default`] holds the documented figures.
#[derive(Debug, Clone, Copy)]
pub struct Limits {
    /// Connections served at once, all addresses together (default 64).
    pub max_connections: usize,
    /// Connections served at once from one IP address (default 16: a few
    /// tabs of a browser, which opens up to 6 per server while loading).
    pub max_per_address: usize,
    /// Time from accept to the end of the request head (default 5 s): the
    /// whole head, however slowly its bytes trickle in. Then 408.
    pub head_deadline: Duration,
    /// Time for one response, or one frame of a stream, to be written
    /// completely, renewed after every [`Limits::write_renewal`] bytes
    /// (default 5 s). Then the connection is closed.
    pub write_deadline: Duration,
    /// Bytes taken that renew the write deadline (default 64 KiB: a frame
    /// is one deadline, a large `/recording.json` needs at least 64 KiB
    /// per 5 s, 13 KB/s).
    pub write_renewal: usize,
    /// How long a slot must have stalled on a write before a newcomer may
    /// take it when a cap is reached (default 1 s: a browser that reads
    /// takes a frame far sooner). A slot still waiting for its request head
    /// may be taken at any age.
    pub evict_after: Duration,
    /// The kernel send buffer of a stream [bytes] (default 64 KiB; Linux
    /// doubles it): how much a reader that never reads absorbs before its
    /// writes stall. Left to the kernel, it grew to 4 MiB here.
    pub stream_send_buffer: usize,
}

impl Default for Limits {
    fn default() -> Self {
        Self {
            max_connections: 64,
            max_per_address: 16,
            head_deadline: Duration::from_secs(5),
            write_deadline: Duration::from_secs(5),
            write_renewal: 64 << 10,
            evict_after: Duration::from_secs(1),
            stream_send_buffer: 64 << 10,
        }
    }
}

/// What a stalled connection waits on its client for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Wait {
    /// The rest of its request head (from accept).
    Head,
    /// To take a response or a frame.
    Write,
}

/// What a connection waits on its client for, and since when; `None` while
/// it waits for nothing from it (a stream between two frames).
pub type Stall = Arc<Mutex<Option<(Wait, Instant)>>>;

/// Marks `stall` as waiting for `wait` from now, or (`None`) not stalled.
pub fn set_stall(stall: &Stall, wait: Option<Wait>) {
    *stall.lock().unwrap_or_else(PoisonError::into_inner) = wait.map(|w| (w, Instant::now()));
}

/// One connection as the registry sees it.
#[derive(Debug)]
struct Entry {
    id: u64,
    ip: IpAddr,
    stall: Stall,
    /// A handle on the socket, to close it for a newcomer.
    socket: TcpStream,
}

impl Entry {
    /// How long it has stalled, if a newcomer may take its slot: waiting
    /// for its head, or stalled on a write for at least `write_min`.
    fn evictable_for(&self, now: Instant, write_min: Duration) -> Option<Duration> {
        let (wait, since) = (*self.stall.lock().unwrap_or_else(PoisonError::into_inner))?;
        let stalled = now.duration_since(since);
        (wait == Wait::Head || stalled >= write_min).then_some(stalled)
    }
}

/// The slots of the server's connections.
#[derive(Debug)]
pub struct Registry {
    /// The caps.
    pub limits: Limits,
    entries: Mutex<Vec<Entry>>,
    next_id: AtomicU64,
}

/// An admitted connection's slot; dropping it frees the slot.
#[derive(Debug)]
pub struct Slot {
    registry: Arc<Registry>,
    id: u64,
    /// Waiting for its head from accept until the head is in.
    pub stall: Stall,
}

impl Drop for Slot {
    fn drop(&mut self) {
        let mut entries = self.registry.entries.lock().unwrap_or_else(PoisonError::into_inner);
        entries.retain(|e| e.id != self.id);
    }
}

impl Registry {
    /// An empty registry with these limits.
    #[must_use]
    pub fn new(limits: Limits) -> Arc<Self> {
        Arc::new(Self { limits, entries: Mutex::new(Vec::new()), next_id: AtomicU64::new(0) })
    }

    /// A slot for `socket` (see the module's rules), or `None`: 503.
    pub fn admit(self: &Arc<Self>, socket: &TcpStream) -> Option<Slot> {
        let ip = socket.peer_addr().ok()?.ip();
        let handle = socket.try_clone().ok()?;
        let mut entries = self.entries.lock().unwrap_or_else(PoisonError::into_inner);
        let mine = entries.iter().filter(|e| e.ip == ip).count();
        if mine >= self.limits.max_per_address {
            self.evict(&mut entries, Some(ip))?;
        } else if entries.len() >= self.limits.max_connections {
            self.evict(&mut entries, None)?;
        }
        let id = self.next_id.fetch_add(1, Ordering::Relaxed);
        let stall = Arc::new(Mutex::new(Some((Wait::Head, Instant::now()))));
        entries.push(Entry { id, ip, stall: Arc::clone(&stall), socket: handle });
        Some(Slot { registry: Arc::clone(self), id, stall })
    }

    /// Closes the slot stalled longest among those of `ip` (all, if `None`)
    /// that a newcomer may take (see [`Entry::evictable_for`]); `None` when
    /// there is none.
    fn evict(&self, entries: &mut Vec<Entry>, ip: Option<IpAddr>) -> Option<()> {
        let now = Instant::now();
        let (victim, _) = entries
            .iter()
            .enumerate()
            .filter(|(_, e)| ip.is_none_or(|ip| e.ip == ip))
            .filter_map(|(k, e)| e.evictable_for(now, self.limits.evict_after).map(|d| (k, d)))
            .max_by_key(|(_, d)| *d)?;
        let _ = entries.swap_remove(victim).socket.shutdown(Shutdown::Both);
        Some(())
    }
}
