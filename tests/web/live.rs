//! A monitor serving the live map and a browser on it, for the tests of
//! the live map (`tests/web.rs`, `tests/web_flood.rs`).

use std::io::{BufRead, BufReader};
use std::process::{Child, Stdio};
use std::time::Duration;

use crate::common::{Killed, Scratch};
use crate::{cdp, tools};

/// The page's debug hook: what the map draws (JSON).
pub const STATE: &str = "window.safeswarm ? window.safeswarm.state() : null";

/// The address a monitor prints (`… at http://IP:PORT/`), within 60 s; its
/// other stderr lines are drained.
pub fn served_url(child: &mut Child) -> String {
    let stderr = child.stderr.take().expect("stderr piped");
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stderr).lines().map_while(Result::ok) {
            if let Some(at) = line.find("http://") {
                let _ =
                    tx.send(line[at..].split_whitespace().next().unwrap_or_default().trim_end_matches('/').to_owned());
            }
        }
    });
    rx.recv_timeout(Duration::from_secs(60)).expect("the monitor says where it serves the map")
}

/// A monitor of `run` serving the live map on a free loopback port (and
/// recording to `record`).
pub fn web_monitor(run: &str, record: &std::path::Path) -> (Killed, String) {
    let mut child = crate::common::monitor()
        .args(["--run-name", run, "--headless", "--web", "127.0.0.1:0", "--wait-s", "60", "--record"])
        .arg(record)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("monitor starts");
    let url = served_url(&mut child);
    (Killed(child), url)
}

/// The browser, or why the test is skipped.
pub fn browser(dir: &Scratch, url: &str) -> Option<cdp::Browser> {
    match tools::chromium() {
        Ok(c) => Some(cdp::Browser::open(&c, dir.path("chromium-profile"), url)),
        Err(why) => {
            tools::skip("the browser test", &why);
            None
        }
    }
}
