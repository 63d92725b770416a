//! The CSV recording: one row per agent per tick and one row per tick with
//! `agent = -1` carrying ln H and the certificate margin; the metadata goes
//! to the sidecar `<file>.meta.json`, written when the recording is created
//! (the obstacles at their start positions: a killed writer leaves a CSV the
//! readers take) and rewritten at the end with the obstacles' tracks, each
//! time atomically. Every line ends in a newline, so a last line without
//! one is a line the writer did not finish.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use safeswarm_control::Vec3;
use safeswarm_scenario::Scenario;

use crate::record::RecordError;
use crate::record_meta::{Tracks, meta_json, write_atomic};
use crate::verify::{Frame, TickRecord};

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

/// Writes the CSV as the run goes.
pub(crate) struct CsvRecorder {
    out: BufWriter<File>,
    path: PathBuf,
    dim: usize,
    line: String,
    tracks: Tracks,
    meta_written: bool,
    scenario: Scenario,
}

fn opt(v: Option<f64>) -> String {
    v.map_or_else(String::new, |x| x.to_string())
}

impl CsvRecorder {
    pub(crate) fn create(path: &Path, scenario: &Scenario) -> Result<Self, RecordError> {
        let err = |source| RecordError::Io { path: path.to_path_buf(), source };
        let file = File::create(path).map_err(err)?;
        let mut out = BufWriter::with_capacity(1 << 20, file);
        writeln!(out, "{}", header(scenario.dim())).map_err(err)?;
        write_meta(&meta_path(path), scenario, &Tracks::at_start(scenario))?;
        Ok(Self {
            out,
            path: path.to_path_buf(),
            dim: scenario.dim(),
            line: String::with_capacity(256),
            tracks: Tracks::new(scenario),
            meta_written: false,
            scenario: scenario.clone(),
        })
    }

    fn io(&self) -> impl FnOnce(std::io::Error) -> RecordError + use<> {
        let path = self.path.clone();
        move |source| RecordError::Io { path, source }
    }

    fn push_vec(&mut self, v: &Vec3) {
        use std::fmt::Write as _;
        for k in 0..self.dim {
            let _ = write!(self.line, ",{}", v[k]);
        }
    }

    pub(crate) fn write_tick(&mut self, frame: &Frame<'_>, record: &TickRecord) -> Result<(), RecordError> {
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
            self.out.write_all(self.line.as_bytes()).map_err(self.io())?;
        }
        let empty = ",".repeat(4 * self.dim + 5);
        writeln!(self.out, "{tick},{t},-1{empty},{},{}", opt(record.ln_h), opt(record.margin)).map_err(self.io())?;
        self.tracks.sample(frame);
        Ok(())
    }

    pub(crate) fn finish(&mut self) -> Result<PathBuf, RecordError> {
        self.out.flush().map_err(self.io())?;
        let meta = meta_path(&self.path);
        if !self.meta_written {
            write_meta(&meta, &self.scenario, &self.tracks)?;
            self.meta_written = true;
        }
        Ok(meta)
    }
}

/// The sidecar of the CSV at `csv`: `<csv>.meta.json`.
fn meta_path(csv: &Path) -> PathBuf {
    let mut s = csv.as_os_str().to_owned();
    s.push(".meta.json");
    PathBuf::from(s)
}

/// Writes the sidecar `meta` (atomically) with the tracks seen.
fn write_meta(meta: &Path, scenario: &Scenario, tracks: &Tracks) -> Result<(), RecordError> {
    let text =
        meta_json(scenario, tracks).map_err(|e| RecordError::Io { path: meta.to_path_buf(), source: e.into() })?;
    write_atomic(meta, &text)
}
