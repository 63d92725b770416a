//! The recording: plain CSV, one row per agent per tick and one row
//! per tick with `agent = -1` carrying ln H and the certificate margin, plus a
//! sidecar `<file>.meta.json` with what plots need (r, R, E(0), obstacles).

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use safeswarm_control::Vec3;
use safeswarm_control::constraint::Constraint;
use safeswarm_interfaces::Scenario;
use serde::Serialize;

use crate::verify::{Frame, TickRecord};

/// Why the recording failed.
#[derive(Debug, thiserror::Error)]
#[error("recording {}: {source}", path.display())]
pub struct RecordError {
    /// The file.
    pub path: PathBuf,
    /// The I/O error.
    pub source: std::io::Error,
}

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
}

/// The CSV header for a dimension.
#[must_use]
pub fn header(dim: usize) -> String {
    let axes: &[&str] = if dim == 3 { &["x", "y", "z"] } else { &["x", "y"] };
    let mut cols = vec!["tick".to_string(), "t".into(), "agent".into()];
    for v in ["p", "q", "u", "un"] {
        cols.extend(axes.iter().map(|a| format!("{v}{a}")));
    }
    cols.extend(["c", "h0", "B", "delta_norm", "min_d", "ln_H", "certificate_margin"].map(String::from));
    cols.join(",")
}

/// Writes the recording as the run goes.
pub struct Recorder {
    out: BufWriter<File>,
    path: PathBuf,
    dim: usize,
    line: String,
    tracks: Vec<Vec<Vec<f64>>>,
    meta_written: bool,
    scenario: Scenario,
}

fn opt(v: Option<f64>) -> String {
    v.map_or_else(String::new, |x| x.to_string())
}

impl Recorder {
    /// Creates `path` (and its meta file at the end) for a scenario.
    pub fn create(path: &Path, scenario: &Scenario) -> Result<Self, RecordError> {
        let err = |source| RecordError { path: path.to_path_buf(), source };
        let file = File::create(path).map_err(err)?;
        let mut out = BufWriter::with_capacity(1 << 20, file);
        writeln!(out, "{}", header(scenario.dim())).map_err(err)?;
        Ok(Self {
            out,
            path: path.to_path_buf(),
            dim: scenario.dim(),
            line: String::with_capacity(256),
            tracks: vec![Vec::new(); scenario.obstacles.len()],
            meta_written: false,
            scenario: scenario.clone(),
        })
    }

    fn push_vec(&mut self, v: &Vec3) {
        use std::fmt::Write as _;
        for k in 0..self.dim {
            let _ = write!(self.line, ",{}", v[k]);
        }
    }

    /// Appends one tick.
    pub fn write_tick(&mut self, frame: &Frame<'_>, record: &TickRecord) -> Result<(), RecordError> {
        use std::fmt::Write as _;
        let (tick, t, controls, nominal) = (frame.tick, frame.t, frame.controls, frame.nominal);
        for (i, x) in frame.agents.iter().enumerate() {
            self.line.clear();
            let _ = write!(self.line, "{tick},{t},{i}");
            self.push_vec(&x.p);
            self.push_vec(&x.q);
            self.push_vec(&controls[i]);
            self.push_vec(&nominal[i]);
            let a = &record.agents[i];
            let _ = writeln!(self.line, ",{},{},{},{},{},,", a.c, a.h0, a.barrier, a.delta_norm, a.min_d);
            self.out
                .write_all(self.line.as_bytes())
                .map_err(|source| RecordError { path: self.path.clone(), source })?;
        }
        let empty = ",".repeat(4 * self.dim + 5);
        writeln!(self.out, "{tick},{t},-1{empty},{},{}", opt(record.ln_h), opt(record.margin))
            .map_err(|source| RecordError { path: self.path.clone(), source })?;
        // Obstacle tracks for plots: every 10th tick is plenty.
        if tick.is_multiple_of(10) {
            for (k, o) in frame.obstacles.iter().enumerate() {
                let moving = o.q != Vec3::zeros();
                if moving || self.tracks[k].is_empty() {
                    let mut s = vec![t];
                    s.extend(o.p.iter().take(self.dim));
                    self.tracks[k].push(s);
                }
            }
        }
        Ok(())
    }

    /// Flushes the CSV and writes `<path>.meta.json`.
    pub fn finish(&mut self) -> Result<PathBuf, RecordError> {
        self.out.flush().map_err(|source| RecordError { path: self.path.clone(), source })?;
        let meta_path = PathBuf::from(format!("{}.meta.json", self.path.display()));
        if !self.meta_written {
            let s = &self.scenario;
            let p = &s.system.params;
            let meta = Meta {
                scenario: &s.name,
                dim: self.dim,
                n_agents: s.initial.len(),
                r: p.r,
                r0: p.r0,
                sensing_range: p.sensing_range,
                dt: s.dt,
                kappa: p.kappa,
                edges: s.system.links.iter().map(|&(i, j)| [i, j]).collect(),
                obstacles: self.tracks.drain(..).map(|track| Track { track }).collect(),
                constraint_discs: s
                    .system
                    .agents
                    .iter()
                    .enumerate()
                    .filter_map(|(i, a)| match a.constraint {
                        Constraint::Disc { radius } => Some(Disc { agent: i, center: vec![0.0; self.dim], radius }),
                        _ => None,
                    })
                    .collect(),
            };
            let text = serde_json::to_string_pretty(&meta)
                .map_err(|e| RecordError { path: meta_path.clone(), source: e.into() })?;
            std::fs::write(&meta_path, text).map_err(|source| RecordError { path: meta_path.clone(), source })?;
            self.meta_written = true;
        }
        Ok(meta_path)
    }
}
