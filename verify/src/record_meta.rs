//! The recording's metadata (r, R, E(0), obstacles' tracks, the constraint
//! discs, the targets): the CSV's sidecar `<file>.meta.json`, and the
//! `safeswarm` metadata record of an MCAP file (the same JSON).

use safeswarm_control::Vec3;
use safeswarm_control::constraint::Constraint;
use safeswarm_interfaces::Scenario;
use serde::Serialize;

use crate::verify::Frame;

#[derive(Serialize)]
struct Track {
    track: Vec<Vec<f64>>,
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
    obstacles: Vec<Track>,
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
pub(crate) fn meta_json(s: &Scenario, tracks: &mut Tracks) -> Result<String, serde_json::Error> {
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
        obstacles: tracks.tracks.drain(..).map(|track| Track { track }).collect(),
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
