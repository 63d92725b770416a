//! The live map opened mid-run (issue 30's newcomer): the page's three
//! charts start with the run's history (the monitor keeps the last points
//! and sends them first), not empty, and each says the time span it draws.

// Shared with the other browser tests; this one uses a part of each.
#[allow(dead_code)]
#[path = "web/cdp.rs"]
mod cdp;
mod common;
#[allow(dead_code)]
#[path = "web/live.rs"]
mod live;
#[allow(dead_code)]
#[path = "web/tools.rs"]
mod tools;

use std::io::{BufRead, BufReader, Write};
use std::net::TcpStream;
use std::process::Stdio;
use std::time::Duration;

use common::{Killed, Scratch, leftovers, run_name, scenario, wait_for, world};
use live::{STATE, browser, web_monitor};
use serde_json::Value;

/// Points in the history a new `/stream` reader of `url` gets first (0 when
/// the first event is not a history or does not come within 5 s).
fn history_points(url: &str) -> usize {
    let addr = url.trim_start_matches("http://");
    let Ok(mut s) = TcpStream::connect(addr) else { return 0 };
    let _ = s.set_read_timeout(Some(Duration::from_secs(5)));
    if s.write_all(b"GET /stream HTTP/1.1\r\nHost: x\r\n\r\n").is_err() {
        return 0;
    }
    let mut first = String::new();
    for line in BufReader::new(s).lines().map_while(Result::ok) {
        if let Some(data) = line.strip_prefix("data: ") {
            first = data.to_owned();
            break;
        }
    }
    let v: Value = serde_json::from_str(&first).unwrap_or(Value::Null);
    v["history"].as_array().map_or(0, Vec::len)
}

#[test]
fn a_page_opened_mid_run_draws_the_runs_history_with_its_time_span() {
    let dir = Scratch::new("web-history");
    let run = run_name("web-history");
    let (monitor, url) = web_monitor(&run, &dir.path("m.csv"));
    let mut w = world()
        .arg("run")
        .arg(scenario("swap.toml"))
        .args(["--run-name", &run, "--mode", "realtime", "--duration", "6"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .map(Killed)
        .expect("world starts");
    // Mid-run: the monitor has published 20 frames (1 s at one per 50 ms) before the page opens.
    assert!(wait_for(Duration::from_secs(60), || history_points(&url) >= 20), "the monitor keeps the charts' points");
    let Some(mut b) = browser(&dir, &url) else { return };
    let ready = |v: &Value| v["ready"] == true;
    let (state, ok) = b.wait_for(STATE, Duration::from_secs(30), ready);
    assert!(ok, "the page draws a frame: {state}");
    assert!(state["history"].as_u64().is_some_and(|n| n >= 20), "the first frame drawn has the history: {state}");
    let axis = [state["axis"][0].as_f64(), state["axis"][1].as_f64()];
    let [Some(t0), Some(t1)] = axis else { panic!("the charts draw a time span: {state}") };
    assert!(t1 - t0 >= 0.9, "the span covers the second before the page opened: {t0} – {t1}");
    drop(b);
    let status = w.0.wait().expect("the world ends");
    assert_eq!(status.code(), Some(0));
    drop(monitor);
    assert!(wait_for(Duration::from_secs(10), || leftovers(&run).is_empty()), "{:?}", leftovers(&run));
}
