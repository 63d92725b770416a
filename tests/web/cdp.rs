//! Headless Chromium driven over the DevTools protocol (a WebSocket): open a
//! page, evaluate the page's debug hook until a condition holds (bounded
//! waits), take a screenshot. The browser and its profile folder go when
//! the [`Browser`] is dropped.

use std::io::{BufRead, BufReader};
use std::net::TcpStream;
use std::path::Path;
use std::process::{Child, Stdio};
use std::time::{Duration, Instant};

use serde_json::{Value, json};
use tungstenite::stream::MaybeTlsStream;
use tungstenite::{Message, WebSocket};

/// A headless Chromium with one page.
pub struct Browser {
    child: Child,
    ws: WebSocket<MaybeTlsStream<TcpStream>>,
    session: String,
    next_id: u64,
    profile: std::path::PathBuf,
}

impl Drop for Browser {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
        let _ = std::fs::remove_dir_all(&self.profile);
    }
}

/// The `ws://` address Chromium prints on stderr, within 30 s.
fn devtools_url(child: &mut Child) -> String {
    let stderr = child.stderr.take().expect("stderr piped");
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stderr).lines().map_while(Result::ok) {
            if let Some(at) = line.find("ws://") {
                let _ = tx.send(line[at..].trim().to_owned());
            }
        }
    });
    rx.recv_timeout(Duration::from_secs(30)).expect("Chromium prints its DevTools address within 30 s")
}

impl Browser {
    /// Starts Chromium (1200×800) and opens `url` in a page.
    pub fn open(chromium: &Path, profile: std::path::PathBuf, url: &str) -> Self {
        let mut child = crate::common::binary(chromium)
            .args(["--headless", "--no-sandbox", "--disable-gpu", "--no-first-run", "--window-size=1200,800"])
            .arg("--remote-debugging-port=0")
            .arg(format!("--user-data-dir={}", profile.display()))
            .arg("about:blank")
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .expect("chromium starts");
        let ws_url = devtools_url(&mut child);
        let (ws, _) = tungstenite::connect(ws_url.as_str()).expect("DevTools WebSocket");
        if let MaybeTlsStream::Plain(s) = ws.get_ref() {
            s.set_read_timeout(Some(Duration::from_secs(30))).expect("read timeout");
        }
        let mut b = Browser { child, ws, session: String::new(), next_id: 0, profile };
        let target = b.call(None, "Target.createTarget", json!({ "url": url }));
        let target_id = target["targetId"].as_str().expect("a target id").to_owned();
        let attached = b.call(None, "Target.attachToTarget", json!({ "targetId": target_id, "flatten": true }));
        b.session = attached["sessionId"].as_str().expect("a session id").to_owned();
        b
    }

    /// Sends one command and returns its result (events in between are skipped).
    fn call(&mut self, session: Option<&str>, method: &str, params: Value) -> Value {
        self.next_id += 1;
        let id = self.next_id;
        let mut msg = json!({ "id": id, "method": method, "params": params });
        if let Some(s) = session {
            msg["sessionId"] = json!(s);
        }
        self.ws.send(Message::text(msg.to_string())).expect("send to DevTools");
        loop {
            let m = self.ws.read().expect("a DevTools message within 30 s");
            let Ok(text) = m.to_text() else { continue };
            let v: Value = serde_json::from_str(text).unwrap_or_default();
            if v["id"] == id {
                assert!(v.get("error").is_none(), "{method}: {v}");
                return v["result"].clone();
            }
        }
    }

    /// Evaluates `expr` in the page and returns its value (JSON).
    pub fn eval(&mut self, expr: &str) -> Value {
        let session = self.session.clone();
        let r = self.call(Some(&session), "Runtime.evaluate", json!({ "expression": expr, "returnByValue": true }));
        r["result"]["value"].clone()
    }

    /// Evaluates `expr` every 100 ms until `ok` holds of its value, for at
    /// most `timeout`; returns the last value and whether it held.
    pub fn wait_for(&mut self, expr: &str, timeout: Duration, ok: impl Fn(&Value) -> bool) -> (Value, bool) {
        let start = Instant::now();
        loop {
            let v = self.eval(expr);
            if ok(&v) {
                return (v, true);
            }
            if start.elapsed() > timeout {
                return (v, false);
            }
            std::thread::sleep(Duration::from_millis(100));
        }
    }

    /// A left click at (x, y) CSS pixels of the viewport.
    pub fn click(&mut self, x: f64, y: f64) {
        let session = self.session.clone();
        for kind in ["mousePressed", "mouseReleased"] {
            let e = json!({ "type": kind, "x": x, "y": y, "button": "left", "clickCount": 1 });
            self.call(Some(&session), "Input.dispatchMouseEvent", e);
        }
    }

    /// A PNG of the page.
    pub fn screenshot(&mut self) -> Vec<u8> {
        let session = self.session.clone();
        let r = self.call(Some(&session), "Page.captureScreenshot", json!({ "format": "png" }));
        base64_decode(r["data"].as_str().expect("base64 PNG data"))
    }
}

/// Standard base64 (with padding), as DevTools sends images.
fn base64_decode(s: &str) -> Vec<u8> {
    let value = |c: u8| match c {
        b'A'..=b'Z' => c - b'A',
        b'a'..=b'z' => c - b'a' + 26,
        b'0'..=b'9' => c - b'0' + 52,
        b'+' => 62,
        b'/' => 63,
        _ => panic!("not base64: {c}"),
    };
    let bytes: Vec<u8> = s.bytes().filter(|&c| c != b'=').collect();
    let mut out = Vec::with_capacity(bytes.len() * 3 / 4);
    for chunk in bytes.chunks(4) {
        let v: Vec<u32> = chunk.iter().map(|&c| u32::from(value(c))).collect();
        let n = v.iter().enumerate().fold(0u32, |n, (k, x)| n | (x << (18 - 6 * k)));
        let take = chunk.len() - 1;
        out.extend(n.to_be_bytes()[1..=take].iter());
    }
    out
}
