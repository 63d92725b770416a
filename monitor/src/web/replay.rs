//! `monitor view RECORDING`: the map page over a finished recording (CSV or
//! MCAP), with a time slider and play/pause. The frames are sent once, at
//! most [`MAX_FRAMES`] of them, evenly spaced (first and last included).

use std::net::SocketAddr;
use std::path::Path;
use std::sync::{Arc, OnceLock};

use super::frame::{ConstraintShape, MapAgent, MapFrame, StaticInfo};
use super::http;
use crate::plot::meta::Meta;
use crate::plot::recording::{Frame, Recording};
use crate::plot::{PlotError, load};

/// Most frames a replay page gets.
pub const MAX_FRAMES: usize = 3000;

/// Why a replay cannot be served.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    /// The recording cannot be read (exit 2).
    #[error(transparent)]
    Recording(#[from] PlotError),
    /// The address (exit 2).
    #[error(transparent)]
    Web(#[from] super::WebError),
}

impl safeswarm_wire::exit::HasExitCode for ReplayError {
    /// The exit code: 2 (a bad recording or address).
    fn exit_code(&self) -> u8 {
        safeswarm_wire::exit::USAGE
    }
}

fn static_of(meta: &Meta) -> StaticInfo {
    StaticInfo {
        mode: "replay",
        scenario: meta.scenario.clone(),
        n_agents: meta.n_agents,
        r: meta.r,
        sensing_range: meta.big_r,
        edges: meta.edges.clone(),
        constraint_sets: meta.discs.iter().map(|&(_, radius)| ConstraintShape::Disc { radius }).collect(),
        targets: meta.targets.clone(),
    }
}

/// The violations so far: ticks with c ≤ 0 or d ≤ r, and with the
/// certificate margin ≤ 0.
#[derive(Debug, Default)]
struct Tally {
    safety: u64,
    certificate: u64,
}

impl Tally {
    fn add(&mut self, f: &Frame, r: f64) {
        let unsafe_now = f.c.iter().any(|c| *c <= 0.0) || f.min_d.iter().any(|d| *d <= r);
        self.safety += u64::from(unsafe_now);
        self.certificate += u64::from(f.margin <= 0.0);
    }

    fn verdict(&self) -> &'static str {
        if self.safety + self.certificate > 0 { "violated" } else { "safe" }
    }
}

fn finite(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}

fn map_frame(f: &Frame, meta: &Meta, tally: &Tally) -> MapFrame {
    let agents = (0..meta.n_agents)
        .map(|a| MapAgent {
            p: [f.pos[a][0], f.pos[a][1]],
            q: [f.vel[a][0], f.vel[a][1]],
            c: f.c[a],
            h0: f.h0[a],
            barrier: f.barrier[a],
            delta: f.delta_norm[a],
            min_d: f.min_d[a],
            misses: 0,
            state: "-",
            near_assumption1: None,
            near_since: None,
        })
        .collect();
    let min_d = f.min_d.iter().copied().fold(f64::INFINITY, f64::min);
    MapFrame {
        tick: u64::try_from(f.tick).unwrap_or(0),
        t: f.t,
        agents,
        obstacles: meta.obstacles.iter().map(|o| o.at(f.t)).map(|p| [p[0], p[1]]).collect(),
        leader: None,
        ln_h: finite(f.ln_h),
        margin: finite(f.margin),
        min_d: finite(min_d),
        verdict: tally.verdict().to_owned(),
        violations: [tally.safety, tally.certificate],
        rate_hz: None,
        round_trip_us: None,
        deadline_misses: 0,
        near_assumption1_agents: None,
    }
}

/// The frames of the page: every frame is tallied, at most [`MAX_FRAMES`] kept.
fn frames_of(rec: &Recording, meta: &Meta) -> Vec<MapFrame> {
    let n = rec.frames.len();
    let stride = n.div_ceil(MAX_FRAMES).max(1);
    let mut tally = Tally::default();
    let mut out = Vec::with_capacity(n / stride + 1);
    for (k, f) in rec.frames.iter().enumerate() {
        tally.add(f, meta.r);
        if k % stride == 0 || k + 1 == n {
            out.push(map_frame(f, meta, &tally));
        }
    }
    out
}

/// Reads `recording` and serves its replay page on `addr`; returns the
/// bound address (the server runs in the background).
///
/// # Errors
/// The recording cannot be read, or the address cannot be bound.
pub fn serve_replay(recording: &Path, addr: SocketAddr) -> Result<SocketAddr, ReplayError> {
    safeswarm_scenario::input_file::regular_file(recording)
        .map_err(|source| PlotError::Io { path: recording.to_path_buf(), source })?;
    let (meta, rec) = load(recording)?;
    let frames = frames_of(&rec, &meta);
    let static_json = Arc::new(OnceLock::new());
    let _ = static_json.set(serde_json::to_string(&static_of(&meta)).unwrap_or_default());
    let recording_json = Some(serde_json::to_string(&frames).unwrap_or_default());
    let content = http::Content { static_json, recording_json, hub: None };
    http::serve(addr, content, super::Limits::default()).map_err(|source| super::WebError::Bind { addr, source }.into())
}
