//! Issue 26: slow clients took every slot of the live map's server (64
//! slowloris heads, or `/stream` clients that never read) and every browser
//! got 503. Now a real browser loads the map and sees it move during such a
//! flood, plain GETs are served (at once: slots held by heads still coming
//! in give way to a complete request at any age), and each loopback address
//! is capped on its own.

mod common;
// Shared with tests/web.rs, which uses the rest of them.
#[allow(dead_code)]
#[path = "web/cdp.rs"]
mod cdp;
#[path = "web/flood.rs"]
mod flood;
#[path = "web/live.rs"]
mod live;
#[allow(dead_code)]
#[path = "web/tools.rs"]
mod tools;

use std::io::{Read, Write};
use std::net::{Ipv4Addr, SocketAddr, TcpStream};
use std::time::Duration;

use common::{Scratch, leftovers, run_name};
use flood::Tally;
use safeswarm_monitor::web::Limits;
use serde_json::Value;

/// Stream clients that never read, from 127.0.0.1.
const NEVER_READERS: usize = 8;
/// Slowloris connections from 127.0.0.1.
const SLOWLORIS: usize = 64;
/// The most one never-reading stream may take before its writes stall
/// [bytes]: its send buffer (`Limits::stream_send_buffer`, doubled by
/// Linux) and the receive window it never opens (128 KiB here). Left to
/// the kernel, the send buffer grew to 4 MiB.
const ABSORBED_AT_MOST: usize = 1 << 20;
/// Connections beyond its cap each other address (127.0.0.2, 127.0.0.3) opens.
const BEYOND_CAP: usize = 8;

/// The status line of `GET path` from 127.0.0.1 (empty if none in 10 s).
fn status(server: SocketAddr, path: &str) -> String {
    let Ok(mut s) = TcpStream::connect(server) else { return String::new() };
    let _ = s.set_read_timeout(Some(Duration::from_secs(10)));
    let _ = write!(s, "GET {path} HTTP/1.1\r\nHost: x\r\n\r\n");
    let mut head = [0u8; 64];
    let n = s.read(&mut head).unwrap_or(0);
    String::from_utf8_lossy(&head[..n]).lines().next().unwrap_or_default().to_owned()
}

/// What the flood left to everyone else.
#[derive(Debug, Default)]
struct Figures {
    gets: Vec<String>,
    /// The first tick drawn and a later one, if the page loaded.
    browser: Option<(Option<u64>, Option<u64>)>,
    others: Vec<Tally>,
    slowloris: Tally,
    never_readers_queued: Vec<usize>,
    never_readers_ended: usize,
    never_readers_drained_bytes: usize,
    /// Rounds of leaving them unread until the server closed them (1 unless
    /// the machine was too busy for the server to get to them in time).
    never_readers_rounds: usize,
}

fn drawn_tick(b: &mut cdp::Browser, wait: Duration, after: u64) -> Option<u64> {
    let moved = |v: &Value| {
        v["ready"] == true && v["agents"].as_array().is_some_and(|a| a.len() == 8) && v["tick"].as_u64() > Some(after)
    };
    let (state, ok) = b.wait_for(live::STATE, wait, moved);
    ok.then(|| state["tick"].as_u64()).flatten()
}

#[test]
fn a_browser_loads_the_live_map_while_slow_clients_flood_the_server() {
    let dir = Scratch::new("web-flood");
    let run = run_name("web-flood");
    let (monitor, url) = live::web_monitor(&run, &dir.path("monitor.csv"));
    let world = common::spawn_realtime(&run, "150", &[]);
    let server: SocketAddr = url.trim_start_matches("http://").parse().expect("the served address");
    let limits = Limits::default();
    let live = common::wait_for(Duration::from_secs(60), || status(server, "/static.json").contains("200"));
    assert!(live, "the run's first frame reaches the monitor within 60 s");

    let one = Ipv4Addr::LOCALHOST;
    let mut never_readers = flood::open(NEVER_READERS, one, server, "GET /stream HTTP/1.1\r\nHost: x\r\n\r\n");
    // Streaming before the flood comes (a head not read yet is the oldest
    // slot still waiting for its head: the flood's first newcomer takes it).
    let streaming = common::wait_for(Duration::from_secs(30), || never_readers.iter().all(flood::answered));
    assert!(streaming, "the never-readers' streams start within 30 s");
    let mut slowloris = flood::open(SLOWLORIS, one, server, "GET / HTTP/1.1\r\n");
    let stop_trickle = flood::trickle(&slowloris);
    let mut others: Vec<Vec<TcpStream>> = [2, 3]
        .map(|k| flood::open(limits.max_per_address + BEYOND_CAP, Ipv4Addr::new(127, 0, 0, k), server, "GET / H"))
        .into();
    // At once, however long the server took to accept the flood: a
    // complete request takes the slot of the oldest head still coming in.
    let mut f =
        Figures { gets: ["/", "/map.js", "/static.json"].map(|p| status(server, p)).into(), ..Figures::default() };
    if let Some(mut b) = live::browser(&dir, &url) {
        let first = drawn_tick(&mut b, Duration::from_secs(60), 0);
        let later = first.and_then(|t| drawn_tick(&mut b, Duration::from_secs(30), t));
        f.browser = Some((first, later));
    }
    f.others = others.iter_mut().map(|c| flood::tally(c, Duration::from_secs(30))).collect();
    f.slowloris = flood::tally(&mut slowloris, Duration::from_secs(30));
    drop(stop_trickle);
    f.never_readers_queued = flood::until_full(&never_readers, Duration::from_secs(60));
    // Past the write deadline since their writes stalled, the server has let them go.
    let unread = limits.write_deadline + Duration::from_secs(1);
    let (ended, rounds) =
        flood::closed_while_unread(&mut never_readers, unread, ABSORBED_AT_MOST, Duration::from_secs(90));
    f.never_readers_ended = ended.iter().flatten().count();
    f.never_readers_drained_bytes = ended.iter().flatten().sum();
    f.never_readers_rounds = rounds;
    eprintln!("web flood: {f:#?}");
    // Stopped, not killed: a killed world would leave its run's files.
    world.terminate();
    monitor.terminate();

    assert!(f.gets.iter().all(|s| s.starts_with("HTTP/1.1 200")), "plain GETs are served during the flood: {f:?}");
    if let Some((first, later)) = f.browser {
        assert!(first.is_some(), "the browser draws the map within 60 s during the flood: {f:?}");
        assert!(later.is_some(), "and sees it move within 30 s more: {f:?}");
    }
    for t in &f.others {
        assert_eq!(t.cut, limits.max_per_address, "another address holds its own cap, to the head's deadline: {f:?}");
        assert_eq!(
            (t.refused, t.closed, t.held),
            (0, BEYOND_CAP, 0),
            "each beyond it took an older head's slot: {f:?}"
        );
    }
    assert_eq!(f.slowloris.refused, 0, "while heads wait, a newcomer is never refused: {f:?}");
    assert_eq!(f.slowloris.held, 0, "no slowloris holds a slot past the head's deadline: {f:?}");
    assert_eq!(f.never_readers_ended, NEVER_READERS, "every never-reading stream is closed: {f:?}");
    let absorbed = f.never_readers_drained_bytes;
    assert!(absorbed <= NEVER_READERS * ABSORBED_AT_MOST, "{absorbed} bytes: each stalled within its buffers: {f:?}");
    assert!(common::wait_for(Duration::from_secs(10), || leftovers(&run).is_empty()), "{:?}", leftovers(&run));
}
