//! A minimal HTTP/1.1 server on `std::net` for the map page: `GET` only,
//! one thread per connection (at most [`MAX_CONNECTIONS`]), bounded request
//! heads and timeouts. The live frames go out as Server-Sent Events
//! (`/stream`), each connection writing from its own thread: the monitor's
//! loop does no network I/O.

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, OnceLock};
use std::time::Duration;

use super::hub::Hub;

/// Most browsers (connections) served at once; more get 503.
pub const MAX_CONNECTIONS: usize = 64;
/// Longest request head [bytes].
const MAX_HEAD: usize = 8192;
/// A browser that does not send its request, or takes a frame, this long is dropped.
const IO_TIMEOUT: Duration = Duration::from_secs(5);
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

/// Binds `addr` and serves `content` from a background thread; returns the
/// bound address (port 0 picks a free one).
///
/// # Errors
/// The address cannot be bound.
pub fn serve(addr: SocketAddr, content: Content) -> std::io::Result<SocketAddr> {
    let listener = TcpListener::bind(addr)?;
    let bound = listener.local_addr()?;
    let content = Arc::new(content);
    let open = Arc::new(AtomicUsize::new(0));
    std::thread::Builder::new().name("web-accept".into()).spawn(move || {
        for stream in listener.incoming().flatten() {
            let (content, open) = (Arc::clone(&content), Arc::clone(&open));
            if open.fetch_add(1, Ordering::SeqCst) >= MAX_CONNECTIONS {
                open.fetch_sub(1, Ordering::SeqCst);
                let _ = respond(&stream, "503 Service Unavailable", "text/plain", b"too many browsers\n");
                continue;
            }
            let spawned = std::thread::Builder::new().name("web-conn".into()).spawn(move || {
                let _ = handle(&stream, &content);
                open.fetch_sub(1, Ordering::SeqCst);
            });
            drop(spawned);
        }
    })?;
    Ok(bound)
}

/// Reads the request head; returns its method and path.
fn request(mut stream: &TcpStream) -> std::io::Result<Option<(String, String)>> {
    let mut head = Vec::with_capacity(512);
    let mut buf = [0u8; 1024];
    while !head.windows(4).any(|w| w == b"\r\n\r\n") {
        let n = stream.read(&mut buf)?;
        if n == 0 || head.len() + n > MAX_HEAD {
            return Ok(None);
        }
        head.extend_from_slice(&buf[..n]);
    }
    let text = String::from_utf8_lossy(&head);
    let mut words = text.lines().next().unwrap_or_default().split_whitespace();
    Ok(match (words.next(), words.next()) {
        (Some(m), Some(p)) => Some((m.to_owned(), p.split('?').next().unwrap_or(p).to_owned())),
        _ => None,
    })
}

fn respond(mut stream: &TcpStream, status: &str, kind: &str, body: &[u8]) -> std::io::Result<()> {
    let head = format!(
        "HTTP/1.1 {status}\r\nContent-Type: {kind}\r\nContent-Length: {}\r\nCache-Control: no-store\r\nConnection: close\r\n\r\n",
        body.len()
    );
    stream.write_all(head.as_bytes())?;
    stream.write_all(body)?;
    stream.flush()
}

fn handle(stream: &TcpStream, content: &Content) -> std::io::Result<()> {
    stream.set_read_timeout(Some(IO_TIMEOUT))?;
    stream.set_write_timeout(Some(IO_TIMEOUT))?;
    let Some((method, path)) = request(stream)? else {
        return respond(stream, "400 Bad Request", "text/plain", b"bad request\n");
    };
    if method != "GET" {
        return respond(stream, "405 Method Not Allowed", "text/plain", b"GET only\n");
    }
    match (path.as_str(), &content.recording_json, &content.hub) {
        ("/", ..) => respond(stream, "200 OK", "text/html; charset=utf-8", PAGE.as_bytes()),
        ("/map.js", ..) => respond(stream, "200 OK", "text/javascript; charset=utf-8", SCRIPT.as_bytes()),
        ("/static.json", ..) => match content.static_json.get() {
            Some(s) => respond(stream, "200 OK", "application/json", s.as_bytes()),
            None => respond(stream, "503 Service Unavailable", "text/plain", b"the run has not started\n"),
        },
        ("/recording.json", Some(r), _) => respond(stream, "200 OK", "application/json", r.as_bytes()),
        ("/stream", _, Some(hub)) => stream_frames(stream, hub),
        _ => respond(stream, "404 Not Found", "text/plain", b"not found\n"),
    }
}

/// Sends the newest frame whenever there is a new one, until the browser goes.
fn stream_frames(mut stream: &TcpStream, hub: &Hub) -> std::io::Result<()> {
    stream.write_all(
        b"HTTP/1.1 200 OK\r\nContent-Type: text/event-stream\r\nCache-Control: no-store\r\nConnection: keep-alive\r\n\r\n",
    )?;
    let mut seen = 0;
    loop {
        match hub.next(seen, KEEPALIVE) {
            Some((generation, frame)) => {
                seen = generation;
                stream.write_all(b"data: ")?;
                stream.write_all(frame.as_bytes())?;
                stream.write_all(b"\n\n")?;
            }
            None => stream.write_all(b": keepalive\n\n")?,
        }
        stream.flush()?;
    }
}
