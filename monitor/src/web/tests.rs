//! The server against real sockets: many browsers at once, one of them
//! never reading, and the monitor's side never waits for any of them.

use std::io::{BufRead, BufReader, Write};
use std::net::{SocketAddr, TcpStream};
use std::sync::{Arc, OnceLock};
use std::time::Duration;

use super::http::{Content, serve};
use super::hub::{self, Hub};
use super::limits::Limits;

fn server() -> (SocketAddr, Arc<Hub>) {
    server_with(Limits::default())
}

fn server_with(limits: Limits) -> (SocketAddr, Arc<Hub>) {
    let hub = Arc::new(Hub::default());
    let static_json = Arc::new(OnceLock::new());
    let _ = static_json.set("{\"mode\":\"live\"}".to_owned());
    let content = Content { static_json, recording_json: None, hub: Some(Arc::clone(&hub)) };
    let addr = serve("127.0.0.1:0".parse().expect("an address"), content, limits).expect("bound");
    (addr, hub)
}

fn get(addr: SocketAddr, path: &str) -> BufReader<TcpStream> {
    let mut s = TcpStream::connect(addr).expect("connects");
    s.set_read_timeout(Some(std::time::Duration::from_secs(10))).expect("timeout");
    write!(s, "GET {path} HTTP/1.1\r\nHost: x\r\n\r\n").expect("request");
    BufReader::new(s)
}

/// The first `data:` line of an event stream.
fn next_data(r: &mut BufReader<TcpStream>) -> String {
    let mut line = String::new();
    loop {
        line.clear();
        assert!(r.read_line(&mut line).expect("a line within 10 s") > 0, "the stream is open");
        if let Some(d) = line.strip_prefix("data: ") {
            return d.trim_end().to_owned();
        }
    }
}

#[test]
fn a_browser_that_never_reads_does_not_hold_up_the_frames_or_the_other_browsers() {
    let (addr, hub) = server();
    let mut stuck = get(addr, "/stream");
    let mut status = String::new();
    stuck.read_line(&mut status).expect("a status line");
    assert!(status.starts_with("HTTP/1.1 200"), "{status}");
    // 4000 frames of 64 KiB: far more than the socket buffers of the
    // browser that never reads; publishing writes to no socket, so it ends.
    let big = "x".repeat(64 << 10);
    for k in 0..4000 {
        hub.publish(format!("{k}{big}"));
    }
    hub.publish("newest".into());
    let mut readers: Vec<_> = (0..3).map(|_| get(addr, "/stream")).collect();
    for r in &mut readers {
        assert_eq!(next_data(r), "newest", "every browser gets the newest frame");
    }
    hub.publish("after".into());
    for r in &mut readers {
        assert_eq!(next_data(r), "after");
    }
    drop(stuck);
}

#[test]
fn the_page_its_script_and_the_static_data_are_served_and_other_paths_are_not() {
    let (addr, _hub) = server();
    let status = |path: &str| {
        let mut r = get(addr, path);
        let mut line = String::new();
        r.read_line(&mut line).expect("a status line");
        line
    };
    assert!(status("/").starts_with("HTTP/1.1 200"));
    assert!(status("/map.js").starts_with("HTTP/1.1 200"));
    assert!(status("/static.json").starts_with("HTTP/1.1 200"));
    assert!(status("/recording.json").starts_with("HTTP/1.1 404"), "a live server has no recording");
    assert!(status("/../etc/passwd").starts_with("HTTP/1.1 404"));
}

/// The status line of a response, or "" when the server closed without one.
fn status_of(r: &mut BufReader<TcpStream>) -> String {
    let mut line = String::new();
    let _ = r.read_line(&mut line);
    line
}

/// Whether the server has answered (or closed) `s`, without waiting.
fn answered(s: &TcpStream) -> bool {
    s.set_nonblocking(true).expect("nonblocking");
    let got = s.peek(&mut [0u8; 1]);
    s.set_nonblocking(false).expect("blocking");
    got.is_ok()
}

/// A connection that has sent `sent` of a request head and no more.
fn trickle(addr: SocketAddr, sent: &str) -> BufReader<TcpStream> {
    let mut s = TcpStream::connect(addr).expect("connects");
    s.set_read_timeout(Some(Duration::from_secs(10))).expect("timeout");
    s.write_all(sent.as_bytes()).expect("a first byte");
    BufReader::new(s)
}

#[test]
fn a_request_head_that_trickles_in_is_cut_at_the_heads_deadline_not_per_read() {
    let limits = Limits { head_deadline: Duration::from_millis(300), ..Limits::default() };
    let (addr, _hub) = server_with(limits);
    let mut slow = trickle(addr, "G");
    // One byte every 50 ms (at most 400): each read succeeds well within
    // any per-read timeout, the head never ends.
    let head = b"ET / HTTP/1.1\r\nX: ".iter().chain(std::iter::repeat(&b'x'));
    for &b in head.take(400) {
        std::thread::sleep(Duration::from_millis(50));
        if answered(slow.get_ref()) || slow.get_mut().write_all(&[b]).is_err() {
            break;
        }
    }
    let answer = status_of(&mut slow);
    assert!(answer.starts_with("HTTP/1.1 408"), "the trickling head is answered 408: {answer:?}");
}

#[test]
fn an_address_at_its_cap_gives_its_oldest_waiting_head_to_a_newcomer_at_once() {
    let limits = Limits { max_per_address: 2, ..Limits::default() };
    let (addr, _hub) = server_with(limits);
    let mut oldest = trickle(addr, "GET / HT");
    let _younger = trickle(addr, "GET / HT");
    // No wait: a slot waiting for its head gives way at any age.
    assert!(status_of(&mut get(addr, "/")).starts_with("HTTP/1.1 200"), "a complete request is served");
    assert_eq!(status_of(&mut oldest), "", "the oldest waiting head was closed for it, unanswered");
}

#[test]
fn an_address_whose_slots_all_read_their_streams_gets_503() {
    let limits = Limits { max_per_address: 2, ..Limits::default() };
    let (addr, hub) = server_with(limits);
    hub.publish("frame".into());
    let mut readers: Vec<_> = (0..2).map(|_| get(addr, "/stream")).collect();
    for r in &mut readers {
        assert_eq!(next_data(r), "frame");
    }
    assert!(status_of(&mut get(addr, "/")).starts_with("HTTP/1.1 503"), "no slot waits on its client: 503");
    hub.publish("after".into());
    for r in &mut readers {
        assert_eq!(next_data(r), "after", "the browsers that read keep their streams");
    }
}

#[test]
fn a_stream_that_does_not_take_a_frame_within_the_write_deadline_is_closed() {
    let limits = Limits { write_deadline: Duration::from_millis(300), ..Limits::default() };
    let (addr, hub) = server_with(limits);
    let mut stuck = get(addr, "/stream");
    assert!(status_of(&mut stuck).starts_with("HTTP/1.1 200"));
    let big = "x".repeat(256 << 10);
    for k in 0..40 {
        hub.publish(format!("{k}{big}"));
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_millis(600));
    // Drain what the buffers hold: the end comes, the server closed it.
    let mut sink = Vec::new();
    let end = std::io::Read::read_to_end(&mut stuck, &mut sink);
    assert!(end.is_ok(), "the stream ends (no 10 s read timeout): {end:?}, {} bytes", sink.len());
}

#[test]
fn a_full_server_gives_a_waiting_head_to_a_newcomer_never_a_reading_stream() {
    let limits = Limits { max_connections: 2, ..Limits::default() };
    let (addr, hub) = server_with(limits);
    hub.publish("frame".into());
    let mut reader = get(addr, "/stream");
    assert_eq!(next_data(&mut reader), "frame");
    let mut slow = trickle(addr, "GET / HT");
    assert!(status_of(&mut get(addr, "/")).starts_with("HTTP/1.1 200"), "the waiting head gives way at once");
    assert_eq!(status_of(&mut slow), "", "closed for the newcomer, unanswered");
    hub.publish("after".into());
    assert_eq!(next_data(&mut reader), "after", "the browser that reads keeps its stream");
}

/// A page opened mid-run first gets the charts' points so far, then frames.
#[test]
fn a_stream_opened_mid_run_starts_with_the_charts_history() {
    let (addr, hub) = server();
    for k in 0..3 {
        let t = f64::from(k);
        hub.publish_point(format!("frame {k}"), hub::ChartPoint { t, min_d: Some(1.0), ln_h: Some(t), margin: None });
    }
    let mut r = get(addr, "/stream");
    let first: serde_json::Value = serde_json::from_str(&next_data(&mut r)).expect("JSON");
    let t: Vec<_> = first["history"].as_array().expect("history first").iter().map(|p| p["t"].as_f64()).collect();
    assert_eq!(t, [Some(0.0), Some(1.0), Some(2.0)]);
    assert_eq!(next_data(&mut r), "frame 2", "then the newest frame");
}
