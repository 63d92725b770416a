//! A minimal HTTP/1.1 server on `std::net` for the map page: `GET` only,
//! one thread per connection, bounded request heads. What a client may
//! hold and how long it may stall is in [`super::limits`]; every read and
//! write runs under its deadline ([`super::conn`]). The live frames go out
//! as Server-Sent Events (`/stream`), each connection writing from its own
//! thread: the monitor's loop does no network I/O.

use std::net::{SocketAddr, TcpListener, TcpStream};
use std::sync::{Arc, OnceLock};
use std::time::{Duration, Instant};

use super::conn::{Conn, timed_out};
use super::hub::Hub;
use super::limits::{Limits, Registry, set_stall};
use super::refuse::Refusals;

/// Longest request head [bytes].
const MAX_HEAD: usize = 8192;
/// The accept loop's pause after a failed accept (10 ms).
const ACCEPT_PAUSE: Duration = Duration::from_millis(10);
/// A stream with no new frame sends a comment this often (a gone browser is noticed).
const KEEPALIVE: Duration = Duration::from_secs(2);

/// What the server serves.
#[derive(Debug)]
pub struct Content {
    /// `/static.json` (503 until it is known: a live monitor learns it
    /// from the run's first sample).
    pub static_json: Arc<OnceLock<String>>,
    /// `/recording.json` (a replay), if any.
    pub recording_json: Option<String>,
    /// `/stream`'s frames (live), if any.
    pub hub: Option<Arc<Hub>>,
}

const PAGE: &str = include_str!("page.html");
const SCRIPT: &str = include_str!("map.js");

/// Binds `addr` and serves `content` under `limits` from a background
/// thread; returns the bound address (port 0 picks a free one).
///
/// # Errors
/// The address cannot be bound.
pub fn serve(addr: SocketAddr, content: Content, limits: Limits) -> std::io::Result<SocketAddr> {
    let listener = TcpListener::bind(addr)?;
    let bound = listener.local_addr()?;
    let content = Arc::new(content);
    let registry = Registry::new(limits);
    let refusals = Refusals::start()?;
    std::thread::Builder::new().name("web-accept".into()).spawn(move || {
        loop {
            let Some(stream) = accept_or_pause(&listener) else { continue };
            let accepted = Instant::now();
            let Some(slot) = registry.admit(&stream) else {
                refusals.refuse(stream);
                continue;
            };
            let content = Arc::clone(&content);
            let spawned = std::thread::Builder::new().name("web-conn".into()).spawn(move || {
                let conn = Conn { stream: &stream, slot: &slot, limits: &limits, accepted };
                let _ = handle(&conn, &content);
            });
            drop(spawned);
        }
    })?;
    Ok(bound)
}

/// The next connection, or `None` after a failed accept and a pause of
/// [`ACCEPT_PAUSE`]: out of file descriptors (EMFILE) the pending
/// connection stays queued and every accept fails at once, so retrying
/// without the pause would spin a CPU until a descriptor is free.
fn accept_or_pause(listener: &TcpListener) -> Option<TcpStream> {
    match listener.accept() {
        Ok((stream, _)) => Some(stream),
        Err(_) => {
            std::thread::sleep(ACCEPT_PAUSE);
            None
        }
    }
}

/// Why a request head was not read.
enum Head {
    /// Method and path.
    Got(String, String),
    /// Closed, too long or not HTTP.
    Bad,
    /// Not complete by the head's deadline.
    Late,
}

/// Reads the request head, by its deadline.
fn request(conn: &Conn<'_>) -> std::io::Result<Head> {
    let mut head = Vec::with_capacity(512);
    let mut buf = [0u8; 1024];
    while !head.windows(4).any(|w| w == b"\r\n\r\n") {
        let n = match conn.read_head(&mut buf) {
            Ok(n) => n,
            Err(e) if timed_out(&e) => return Ok(Head::Late),
            Err(e) => return Err(e),
        };
        if n == 0 || head.len() + n > MAX_HEAD {
            return Ok(Head::Bad);
        }
        head.extend_from_slice(&buf[..n]);
    }
    let text = String::from_utf8_lossy(&head);
    let mut words = text.lines().next().unwrap_or_default().split_whitespace();
    Ok(match (words.next(), words.next()) {
        (Some(m), Some(p)) => Head::Got(m.to_owned(), p.split('?').next().unwrap_or(p).to_owned()),
        _ => Head::Bad,
    })
}

fn respond(conn: &Conn<'_>, status: &str, kind: &str, body: &[u8]) -> std::io::Result<()> {
    let head = format!(
        "HTTP/1.1 {status}\r\nContent-Type: {kind}\r\nContent-Length: {}\r\nCache-Control: no-store\r\nConnection: close\r\n\r\n",
        body.len()
    );
    conn.send(&[head.as_bytes(), body])
}

fn handle(conn: &Conn<'_>, content: &Content) -> std::io::Result<()> {
    let (method, path) = match request(conn)? {
        Head::Got(method, path) => (method, path),
        Head::Bad => return respond(conn, "400 Bad Request", "text/plain", b"bad request\n"),
        Head::Late => return respond(conn, "408 Request Timeout", "text/plain", b"request head too slow\n"),
    };
    set_stall(&conn.slot.stall, None);
    if method != "GET" {
        return respond(conn, "405 Method Not Allowed", "text/plain", b"GET only\n");
    }
    match (path.as_str(), &content.recording_json, &content.hub) {
        ("/", ..) => respond(conn, "200 OK", "text/html; charset=utf-8", PAGE.as_bytes()),
        ("/map.js", ..) => respond(conn, "200 OK", "text/javascript; charset=utf-8", SCRIPT.as_bytes()),
        ("/static.json", ..) => match content.static_json.get() {
            Some(s) => respond(conn, "200 OK", "application/json", s.as_bytes()),
            None => respond(conn, "503 Service Unavailable", "text/plain", b"the run has not started\n"),
        },
        ("/recording.json", Some(r), _) => respond(conn, "200 OK", "application/json", r.as_bytes()),
        ("/stream", _, Some(hub)) => stream_frames(conn, hub),
        _ => respond(conn, "404 Not Found", "text/plain", b"not found\n"),
    }
}

/// Sends the newest frame whenever there is a new one, until the browser
/// goes or does not take a frame within the write deadline.
fn stream_frames(conn: &Conn<'_>, hub: &Hub) -> std::io::Result<()> {
    conn.limit_send_buffer(conn.limits.stream_send_buffer)?;
    conn.send(&[
        b"HTTP/1.1 200 OK\r\nContent-Type: text/event-stream\r\nCache-Control: no-store\r\nConnection: keep-alive\r\n\r\n",
    ])?;
    if let Some(history) = hub.history_json() {
        conn.send(&[b"data: ", history.as_bytes(), b"\n\n"])?;
    }
    let mut seen = 0;
    loop {
        match hub.next(seen, KEEPALIVE) {
            Some((generation, frame)) => {
                seen = generation;
                conn.send(&[b"data: ", frame.as_bytes(), b"\n\n"])?;
            }
            None => conn.send(&[b": keepalive\n\n"])?,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_failing_accept_pauses_and_a_pending_connection_is_taken() {
        let listener = TcpListener::bind("127.0.0.1:0").expect("bound");
        // Non-blocking with nothing pending: every accept fails at once, as
        // out of descriptors; each failure costs the loop a pause, not a spin.
        listener.set_nonblocking(true).expect("non-blocking");
        let start = Instant::now();
        for _ in 0..5 {
            assert!(accept_or_pause(&listener).is_none());
        }
        assert!(start.elapsed() >= 5 * ACCEPT_PAUSE, "five failures, five pauses: {:?}", start.elapsed());
        let _client = TcpStream::connect(listener.local_addr().expect("addr")).expect("connects");
        let taken = (0..1000).find_map(|_| accept_or_pause(&listener));
        assert!(taken.is_some(), "the pending connection is accepted");
    }
}
