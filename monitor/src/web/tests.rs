//! The server against real sockets: many browsers at once, one of them
//! never reading, and the monitor's side never waits for any of them.

use std::io::{BufRead, BufReader, Write};
use std::net::{SocketAddr, TcpStream};
use std::sync::{Arc, OnceLock};

use super::http::{Content, serve};
use super::hub::Hub;

fn server() -> (SocketAddr, Arc<Hub>) {
    let hub = Arc::new(Hub::default());
    let static_json = Arc::new(OnceLock::new());
    let _ = static_json.set("{\"mode\":\"live\"}".to_owned());
    let content = Content { static_json, recording_json: None, hub: Some(Arc::clone(&hub)) };
    let addr = serve("127.0.0.1:0".parse().expect("an address"), content).expect("bound");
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
