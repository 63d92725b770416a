//! Parsing of the recording CSV into per-tick frames.

use std::io::{BufRead, BufReader};
use std::path::Path;

use super::PlotError;

/// State of all agents at one tick; missing or non-numeric values are NaN.
#[derive(Debug, Clone)]
pub(crate) struct Frame {
    pub tick: i64,
    pub t: f64,
    pub pos: Vec<[f64; 3]>,
    pub c: Vec<f64>,
    pub u_norm: Vec<f64>,
    pub ln_h: f64,
    pub margin: f64,
}

/// A whole recording.
#[derive(Debug, Clone)]
pub(crate) struct Recording {
    pub dim: usize,
    pub frames: Vec<Frame>,
}

impl Recording {
    /// Time stamps of all frames.
    pub fn times(&self) -> Vec<f64> {
        self.frames.iter().map(|f| f.t).collect()
    }
}

/// Column indices located by header name.
struct Columns {
    tick: usize,
    t: usize,
    agent: usize,
    p: Vec<usize>,
    u: Vec<usize>,
    c: usize,
    ln_h: usize,
    margin: usize,
}

impl Recording {
    /// Reads the CSV at `path`; agent ids must be in `0..n_agents` or `-1`.
    pub fn load(path: &Path, n_agents: usize) -> Result<Self, PlotError> {
        let io = |source| PlotError::Io { path: path.to_path_buf(), source };
        let csv_err = |line: usize, message: String| PlotError::Csv { path: path.to_path_buf(), line, message };
        let file = std::fs::File::open(path).map_err(io)?;
        let mut lines = BufReader::new(file).lines();
        let header = match lines.next() {
            Some(h) => h.map_err(io)?,
            None => return Err(PlotError::Empty { path: path.into() }),
        };
        let names: Vec<&str> = header.trim_end().split(',').map(str::trim).collect();
        let find = |name: &str| {
            names
                .iter()
                .position(|n| *n == name)
                .ok_or_else(|| csv_err(1, format!("missing column `{name}` in header")))
        };
        let dim = if names.contains(&"pz") { 3 } else { 2 };
        let axes = &["x", "y", "z"][..dim];
        let cols = Columns {
            tick: find("tick")?,
            t: find("t")?,
            agent: find("agent")?,
            p: axes.iter().map(|a| find(&format!("p{a}"))).collect::<Result<_, _>>()?,
            u: axes.iter().map(|a| find(&format!("u{a}"))).collect::<Result<_, _>>()?,
            c: find("c")?,
            ln_h: find("ln_H")?,
            margin: find("certificate_margin")?,
        };
        let blank = Frame {
            tick: i64::MIN,
            t: f64::NAN,
            pos: vec![[f64::NAN; 3]; n_agents],
            c: vec![f64::NAN; n_agents],
            u_norm: vec![f64::NAN; n_agents],
            ln_h: f64::NAN,
            margin: f64::NAN,
        };
        let mut frames: Vec<Frame> = Vec::new();
        let mut agent_rows = 0usize;
        for (idx, line) in lines.enumerate() {
            let line_no = idx + 2;
            let line = line.map_err(io)?;
            let line = line.trim_end();
            if line.is_empty() {
                continue;
            }
            let fields: Vec<&str> = line.split(',').collect();
            if fields.len() != names.len() {
                return Err(csv_err(line_no, format!("expected {} fields, found {}", names.len(), fields.len())));
            }
            let text = |col: usize| fields[col].trim();
            let bad = |col: usize, what: &str| {
                let msg = format!("column {} (`{}`): cannot parse {:?} as {what}", col + 1, names[col], text(col));
                csv_err(line_no, msg)
            };
            let int = |col: usize| text(col).parse::<i64>().map_err(|_| bad(col, "an integer"));
            let num = |col: usize| match text(col) {
                "" => Ok(f64::NAN),
                s => s.parse::<f64>().map_err(|_| bad(col, "a number")),
            };
            let tick = int(cols.tick)?;
            let t = num(cols.t)?;
            let agent = int(cols.agent)?;
            if frames.last().is_none_or(|f| f.tick != tick) {
                frames.push(Frame { tick, ..blank.clone() });
            }
            let Some(frame) = frames.last_mut() else {
                continue;
            };
            if frame.t.is_nan() {
                frame.t = t;
            }
            if agent == -1 {
                frame.ln_h = num(cols.ln_h)?;
                frame.margin = num(cols.margin)?;
                continue;
            }
            let a = usize::try_from(agent).ok().filter(|a| *a < n_agents).ok_or_else(|| {
                let msg = format!("agent id {agent} outside 0..{n_agents} (n_agents in meta)");
                csv_err(line_no, msg)
            })?;
            let mut p = [0.0; 3];
            for (d, &col) in cols.p.iter().enumerate() {
                p[d] = num(col)?;
            }
            frame.pos[a] = p;
            let mut u2 = 0.0;
            for &col in &cols.u {
                u2 += num(col)?.powi(2);
            }
            frame.u_norm[a] = u2.sqrt();
            frame.c[a] = num(cols.c)?;
            agent_rows += 1;
        }
        frames.retain(|f| f.t.is_finite());
        if agent_rows == 0 || frames.is_empty() {
            return Err(PlotError::Empty { path: path.into() });
        }
        Ok(Recording { dim, frames })
    }
}
