//! The recording's metadata (r, R, E(0), obstacles' tracks, the constraint
//! discs, the targets): the CSV's sidecar `<file>.meta.json`, and the
//! `safeswarm` metadata record of an MCAP file (the same JSON). A recording
//! carries it from its start (the obstacles at their start positions) so
//! that a killed writer leaves a readable file; the end rewrites it with the
//! tracks seen (docs/runtime.md §12).

use std::path::Path;

use safeswarm_control::Vec3;
use safeswarm_control::constraint::Constraint;
use safeswarm_scenario::Scenario;
use serde::Serialize;

use crate::verify::Frame;

#[derive(Serialize)]
struct Track<'a> {
    track: &'a [Vec<f64>],
}

#[derive(Serialize)]
struct Disc {
    agent: usize,
    center: Vec<f64>,
    radius: f64,
}

#[derive(Serialize)]
struct Meta<'a> {
    scenario: &'a str,
    dim: usize,
    n_agents: usize,
    r: f64,
    r0: f64,
    #[serde(rename = "R")]
    sensing_range: f64,
    dt: f64,
    kappa: f64,
    edges: Vec<[usize; 2]>,
    obstacles: Vec<Track<'a>>,
    constraint_discs: Vec<Disc>,
    /// Per agent: its target position, or null.
    targets: Vec<Option<Vec<f64>>>,
}

/// The obstacles' tracks kept for the metadata: every 10th tick of a moving
/// obstacle, the first of a still one.
#[derive(Debug, Clone)]
pub(crate) struct Tracks {
    dim: usize,
    tracks: Vec<Vec<Vec<f64>>>,
}

impl Tracks {
    pub(crate) fn new(scenario: &Scenario) -> Self {
        Self { dim: scenario.dim(), tracks: vec![Vec::new(); scenario.obstacles.len()] }
    }

    /// The tracks of a run not started yet: each obstacle at its start
    /// position at t = 0 (what the metadata written at the start holds).
    pub(crate) fn at_start(scenario: &Scenario) -> Self {
        let dim = scenario.dim();
        let tracks = scenario
            .obstacles
            .iter()
            .map(|o| vec![std::iter::once(0.0).chain(o.state_at(0.0).p.iter().take(dim).copied()).collect()])
            .collect();
        Self { dim, tracks }
    }

    /// Samples the obstacles of a tick (every 10th tick is plenty for plots).
    pub(crate) fn sample(&mut self, frame: &Frame<'_>) {
        if !frame.tick.is_multiple_of(10) {
            return;
        }
        for (k, o) in frame.obstacles.iter().enumerate().take(self.tracks.len()) {
            let moving = o.q != Vec3::zeros();
            if moving || self.tracks[k].is_empty() {
                let mut s = vec![frame.t];
                s.extend(o.p.iter().take(self.dim));
                self.tracks[k].push(s);
            }
        }
    }
}

/// The metadata JSON of a scenario and the tracks seen.
pub(crate) fn meta_json(s: &Scenario, tracks: &Tracks) -> Result<String, serde_json::Error> {
    let p = &s.system.params;
    let dim = s.dim();
    let meta = Meta {
        scenario: &s.name,
        dim,
        n_agents: s.initial.len(),
        r: p.r,
        r0: p.r0,
        sensing_range: p.sensing_range,
        dt: s.dt,
        kappa: p.kappa,
        edges: s.system.links.iter().map(|&(i, j)| [i, j]).collect(),
        obstacles: tracks.tracks.iter().map(|track| Track { track }).collect(),
        constraint_discs: s
            .system
            .agents
            .iter()
            .enumerate()
            .filter_map(|(i, a)| match a.constraint {
                Constraint::Disc { radius } => Some(Disc { agent: i, center: vec![0.0; dim], radius }),
                _ => None,
            })
            .collect(),
        targets: s.targets.iter().map(|t| t.map(|t| t.iter().take(dim).copied().collect())).collect(),
    };
    serde_json::to_string_pretty(&meta)
}

/// Writes `text` to `path` atomically: into `<path>.tmp` first, then
/// renamed over `path`, so a reader (or a writer killed meanwhile) sees the
/// old file or the new one, never half of one.
///
/// # Errors
/// Writing or renaming fails (the error names `path`).
pub(crate) fn write_atomic(path: &Path, text: &str) -> Result<(), crate::record::RecordError> {
    let err = |source| crate::record::RecordError::Io { path: path.to_path_buf(), source };
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    std::fs::write(&tmp, text).map_err(err)?;
    std::fs::rename(&tmp, path).map_err(err)
}
