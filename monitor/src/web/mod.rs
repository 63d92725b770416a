//! The map in the browser: `monitor --web ADDR` serves a live map of the run
//! beside (or instead of) the terminal view, `monitor view RECORDING` the
//! same page over a recording with a time slider. Everything is served from
//! the binary (one HTML page, one script, no build step, nothing fetched
//! from elsewhere). The monitor's loop only builds a frame (at most every
//! [`FRAME_INTERVAL`]) and hands it over ([`hub::Hub`]); the server's
//! threads do the network I/O.

mod conn;
mod frame;
mod http;
mod hub;
mod limits;
mod refuse;
mod replay;

use std::net::{IpAddr, Ipv4Addr, SocketAddr};
use std::sync::{Arc, OnceLock};
use std::time::{Duration, Instant};

pub use frame::{MapFrame, StaticInfo};
pub use limits::Limits;
pub use replay::{ReplayError, serve_replay};

use crate::attach::{Display, End, Snapshot};
use hub::{ChartPoint, Hub};
use safeswarm_verify::Summary;

/// Shortest interval between two live frames (20 per second).
pub const FRAME_INTERVAL: Duration = Duration::from_millis(50);

/// A bad `--web` address or a failure to serve it.
#[derive(Debug, thiserror::Error)]
pub enum WebError {
    /// Not `HOST:PORT` or `PORT`.
    #[error("--web: {given:?} is not an address (give PORT, or IP:PORT such as 127.0.0.1:8765)")]
    Address {
        /// What was given.
        given: String,
    },
    /// Binding failed.
    #[error("--web: cannot listen on {addr}: {source}")]
    Bind {
        /// The address.
        addr: SocketAddr,
        /// Why.
        source: std::io::Error,
    },
}

impl safeswarm_wire::exit::HasExitCode for WebError {
    /// The exit code: 2, bad input (the address is the user's).
    fn exit_code(&self) -> u8 {
        safeswarm_wire::exit::USAGE
    }
}

/// Parses `--web`: `PORT` (on loopback) or `IP:PORT`.
///
/// # Errors
/// Neither form.
pub fn parse_address(given: &str) -> Result<SocketAddr, WebError> {
    if let Ok(port) = given.parse::<u16>() {
        return Ok(SocketAddr::new(IpAddr::V4(Ipv4Addr::LOCALHOST), port));
    }
    given.parse::<SocketAddr>().map_err(|_| WebError::Address { given: given.to_owned() })
}

/// The warning for an address other hosts can reach, if it is one.
#[must_use]
pub fn exposure_warning(addr: SocketAddr) -> Option<String> {
    (!addr.ip().is_loopback()).then(|| {
        format!(
            "monitor: warning: the map on {addr} is reachable from other hosts (no authentication); use 127.0.0.1 to keep it local"
        )
    })
}

/// A display that serves the live map and passes every call on to `inner`.
pub struct WebDisplay<D> {
    inner: D,
    hub: Arc<Hub>,
    last: Option<Instant>,
    static_json: Arc<OnceLock<String>>,
    /// The address served.
    pub addr: SocketAddr,
}

impl<D: Display> WebDisplay<D> {
    /// Serves the live map on `addr` and shows everything on `inner` too.
    ///
    /// # Errors
    /// The address cannot be bound.
    pub fn new(addr: SocketAddr, inner: D) -> Result<Self, WebError> {
        let hub = Arc::new(Hub::default());
        let static_json = Arc::new(OnceLock::new());
        let content =
            http::Content { static_json: Arc::clone(&static_json), recording_json: None, hub: Some(Arc::clone(&hub)) };
        let bound = http::serve(addr, content, Limits::default()).map_err(|source| WebError::Bind { addr, source })?;
        Ok(Self { inner, hub, last: None, static_json, addr: bound })
    }

    fn publish(&mut self, s: &Snapshot<'_>) {
        self.static_json.get_or_init(|| serde_json::to_string(&StaticInfo::of(s.scenario)).unwrap_or_default());
        let frame = MapFrame::live(s);
        let point = ChartPoint { t: frame.t, min_d: frame.min_d, ln_h: frame.ln_h, margin: frame.margin };
        self.hub.publish_point(serde_json::json!({ "frame": frame }).to_string(), point);
    }
}

impl<D: Display> Display for WebDisplay<D> {
    fn tick(&mut self, s: &Snapshot<'_>) {
        let now = Instant::now();
        if self.last.is_none_or(|l| now.duration_since(l) >= FRAME_INTERVAL) {
            self.publish(s);
            self.last = Some(now);
        }
        self.inner.tick(s);
    }

    fn waiting(&mut self, run: &str, wait: Duration) {
        self.inner.waiting(run, wait);
    }

    fn wants_stop(&mut self) -> bool {
        self.inner.wants_stop()
    }

    fn finish(&mut self, end: End, summary: &Summary) {
        let how = match end {
            End::RunEnded => "the run ended",
            End::WorldGone => "the world is gone",
            End::Interrupted => "detached",
        };
        self.hub.publish(serde_json::json!({ "end": how, "verdict": summary.verdict }).to_string());
        self.inner.finish(end, summary);
    }
}

#[cfg(test)]
mod tests;
