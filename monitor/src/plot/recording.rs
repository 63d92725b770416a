//! Parsing of a recording (CSV, or MCAP: [`super::recording_mcap`]) into
//! per-tick frames.

use std::io::{BufRead, BufReader};
use std::path::Path;

use super::PlotError;
use super::bounds;

/// State of all agents at one tick; missing or non-numeric values are NaN.
#[derive(Debug, Clone)]
pub(crate) struct Frame {
    pub tick: i64,
    pub t: f64,
    pub pos: Vec<[f64; 3]>,
    /// Velocities q_i [m/s].
    pub vel: Vec<[f64; 3]>,
    pub c: Vec<f64>,
    pub h0: Vec<f64>,
    pub barrier: Vec<f64>,
    pub delta_norm: Vec<f64>,
    /// Closest agent or obstacle within R (∞ if none) [m].
    pub min_d: Vec<f64>,
    pub u_norm: Vec<f64>,
    pub ln_h: f64,
    pub margin: f64,
}

impl Frame {
    /// A frame of `n` agents with every value NaN.
    pub fn blank(tick: i64, n: usize) -> Self {
        let nan = vec![f64::NAN; n];
        Frame {
            tick,
            t: f64::NAN,
            pos: vec![[f64::NAN; 3]; n],
            vel: vec![[f64::NAN; 3]; n],
            c: nan.clone(),
            h0: nan.clone(),
            barrier: nan.clone(),
            delta_norm: nan.clone(),
            min_d: nan.clone(),
            u_norm: nan,
            ln_h: f64::NAN,
            margin: f64::NAN,
        }
    }
}

/// One agent's row of a tick.
#[derive(Debug, Clone, Copy)]
pub(crate) struct AgentRow {
    pub p: [f64; 3],
    pub q: [f64; 3],
    pub u_norm: f64,
    /// c, h⁰, B, ‖δ‖, closest d.
    pub figures: [f64; 5],
}

impl AgentRow {
    /// Stores the row as agent `a` of `frame`.
    pub fn store(&self, frame: &mut Frame, a: usize) {
        frame.pos[a] = self.p;
        frame.vel[a] = self.q;
        frame.u_norm[a] = self.u_norm;
        let [c, h0, b, delta, d] = self.figures;
        (frame.c[a], frame.h0[a], frame.barrier[a], frame.delta_norm[a], frame.min_d[a]) = (c, h0, b, delta, d);
    }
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
    names: Vec<String>,
    dim: usize,
    tick: usize,
    t: usize,
    agent: usize,
    p: Vec<usize>,
    q: Vec<usize>,
    u: Vec<usize>,
    /// c, h0, B, delta_norm, min_d.
    figures: [usize; 5],
    ln_h: usize,
    margin: usize,
}

impl Columns {
    fn of(header: &str, path: &Path) -> Result<Self, PlotError> {
        let names: Vec<String> = header.trim_end().split(',').map(|s| s.trim().to_owned()).collect();
        let find = |name: &str| {
            names.iter().position(|n| n == name).ok_or_else(|| PlotError::Csv {
                path: path.to_path_buf(),
                line: 1,
                message: format!("missing column `{name}` in header"),
            })
        };
        let dim = if names.iter().any(|n| n == "pz") { 3 } else { 2 };
        let axes = &["x", "y", "z"][..dim];
        let vector = |v: &str| axes.iter().map(|a| find(&format!("{v}{a}"))).collect::<Result<Vec<_>, _>>();
        let figures = ["c", "h0", "B", "delta_norm", "min_d"];
        let figures = [find(figures[0])?, find(figures[1])?, find(figures[2])?, find(figures[3])?, find(figures[4])?];
        Ok(Self {
            dim,
            tick: find("tick")?,
            t: find("t")?,
            agent: find("agent")?,
            p: vector("p")?,
            q: vector("q")?,
            u: vector("u")?,
            figures,
            ln_h: find("ln_H")?,
            margin: find("certificate_margin")?,
            names,
        })
    }
}

/// One line's fields, with errors naming the file, line and column.
struct Line<'a> {
    fields: Vec<&'a str>,
    cols: &'a Columns,
    path: &'a Path,
    line_no: usize,
}

impl Line<'_> {
    fn bad(&self, col: usize, what: &str) -> PlotError {
        let text = self.fields[col].trim();
        let message = format!("column {} (`{}`): cannot parse {text:?} as {what}", col + 1, self.cols.names[col]);
        PlotError::Csv { path: self.path.to_path_buf(), line: self.line_no, message }
    }

    fn int(&self, col: usize) -> Result<i64, PlotError> {
        self.fields[col].trim().parse::<i64>().map_err(|_| self.bad(col, "an integer"))
    }

    fn num(&self, col: usize) -> Result<f64, PlotError> {
        match self.fields[col].trim() {
            "" => Ok(f64::NAN),
            s => s.parse::<f64>().map_err(|_| self.bad(col, "a number")),
        }
    }

    fn vector(&self, cols: &[usize]) -> Result<[f64; 3], PlotError> {
        let mut v = [0.0; 3];
        for (d, &col) in cols.iter().enumerate() {
            v[d] = self.num(col)?;
        }
        Ok(v)
    }

    /// Column `col`'s value beyond `bound`, named with the bound.
    fn beyond(&self, col: usize, bound: String) -> PlotError {
        let (name, text) = (&self.cols.names[col], self.fields[col].trim());
        let message =
            format!("column {} (`{name}`): {text} is beyond the plot bound {bound} (docs/runtime.md §12)", col + 1);
        PlotError::Csv { path: self.path.to_path_buf(), line: self.line_no, message }
    }

    /// A position: every coordinate within the plot bound (or missing).
    fn position(&self, cols: &[usize]) -> Result<[f64; 3], PlotError> {
        let v = self.vector(cols)?;
        match cols.iter().zip(v).find(|(_, x)| !bounds::coordinate(*x)) {
            Some((&col, _)) => Err(self.beyond(col, format!("±{:e} m", bounds::MAX_EXTENT))),
            None => Ok(v),
        }
    }

    /// A figure: within the plot bound (or missing or infinite).
    fn figure(&self, col: usize) -> Result<f64, PlotError> {
        let v = self.num(col)?;
        if !bounds::figure(v) {
            return Err(self.beyond(col, format!("±{:e}", bounds::MAX_FIGURE)));
        }
        Ok(v)
    }

    /// The time: within the plot bound (or missing).
    fn time(&self, col: usize) -> Result<f64, PlotError> {
        let t = self.num(col)?;
        if !bounds::time(t) {
            return Err(self.beyond(col, format!("±{:e} s", bounds::MAX_TIME)));
        }
        Ok(t)
    }

    fn agent_row(&self) -> Result<AgentRow, PlotError> {
        let mut u = [0.0; 3];
        for (d, &col) in self.cols.u.iter().enumerate() {
            u[d] = self.figure(col)?;
        }
        let mut figures = [0.0; 5];
        for (k, &col) in self.cols.figures.iter().enumerate() {
            figures[k] = self.figure(col)?;
        }
        Ok(AgentRow {
            p: self.position(&self.cols.p)?,
            q: self.vector(&self.cols.q)?,
            u_norm: u.iter().map(|x| x * x).sum::<f64>().sqrt(),
            figures,
        })
    }
}

/// Frames in tick order as rows arrive: a row of a new tick starts a frame.
pub(crate) struct Frames {
    pub frames: Vec<Frame>,
    n_agents: usize,
    pub agent_rows: usize,
}

impl Frames {
    pub fn new(n_agents: usize) -> Self {
        Self { frames: Vec::new(), n_agents, agent_rows: 0 }
    }

    /// The frame of `tick` (the last one, or a new one), its time set; a
    /// new one only while the frames stay within what the rows can fill
    /// ([`bounds::another_tick`]).
    pub fn at(&mut self, tick: i64, t: f64) -> Result<&mut Frame, String> {
        if self.frames.last().is_none_or(|f| f.tick != tick) {
            bounds::another_tick(self.frames.len(), self.agent_rows, self.n_agents)?;
            self.frames.push(Frame::blank(tick, self.n_agents));
        }
        let last = self.frames.len() - 1;
        let frame = &mut self.frames[last];
        if frame.t.is_nan() {
            frame.t = t;
        }
        Ok(frame)
    }

    /// The agent index of an id, if it is one of the recording's.
    pub fn agent(&self, id: i64) -> Option<usize> {
        usize::try_from(id).ok().filter(|a| *a < self.n_agents)
    }

    /// The recording, or [`PlotError::Empty`] without agent rows; `meta`
    /// (the file that gave `n_agents`) is named when there are fewer agent
    /// rows than agents.
    pub fn done(mut self, dim: usize, path: &Path, meta: &Path) -> Result<Recording, PlotError> {
        self.frames.retain(|f| f.t.is_finite());
        if self.agent_rows == 0 || self.frames.is_empty() {
            return Err(PlotError::Empty { path: path.into() });
        }
        bounds::enough_rows(self.agent_rows, self.n_agents)
            .map_err(|message| PlotError::Meta { path: meta.to_path_buf(), message })?;
        Ok(Recording { dim, frames: self.frames })
    }
}

impl Recording {
    /// Reads the CSV at `path`; agent ids must be in `0..n_agents` (from
    /// the sidecar `meta`) or `-1`. A last line without its newline (a
    /// writer killed mid-line) is left out, with a warning on stderr naming
    /// the file and the line.
    pub fn load(path: &Path, n_agents: usize, meta: &Path) -> Result<Self, PlotError> {
        let io = |source| PlotError::Io { path: path.to_path_buf(), source };
        let file = std::fs::File::open(path).map_err(io)?;
        let mut reader = BufReader::new(file);
        let mut text = String::new();
        if reader.read_line(&mut text).map_err(io)? == 0 {
            return Err(PlotError::Empty { path: path.into() });
        }
        let cols = Columns::of(&text, path)?;
        let mut frames = Frames::new(n_agents);
        for line_no in 2.. {
            text.clear();
            if reader.read_line(&mut text).map_err(io)? == 0 {
                break;
            }
            if !text.ends_with('\n') {
                eprintln!(
                    "monitor: warning: {}: line {line_no} is cut (no newline at its end: its writer stopped \
                     mid-line); reading the lines before it",
                    path.display()
                );
                break;
            }
            let line = text.trim_end();
            if !line.is_empty() {
                read_line(&mut frames, Line { fields: line.split(',').collect(), cols: &cols, path, line_no })?;
            }
        }
        frames.done(cols.dim, path, meta)
    }
}

/// Adds one CSV line to the frames.
fn read_line(frames: &mut Frames, line: Line<'_>) -> Result<(), PlotError> {
    let cols = line.cols;
    let fail = |message: String| PlotError::Csv { path: line.path.to_path_buf(), line: line.line_no, message };
    if line.fields.len() != cols.names.len() {
        return Err(fail(format!("expected {} fields, found {}", cols.names.len(), line.fields.len())));
    }
    let (tick, t, agent) = (line.int(cols.tick)?, line.time(cols.t)?, line.int(cols.agent)?);
    if agent == -1 {
        let (ln_h, margin) = (line.figure(cols.ln_h)?, line.figure(cols.margin)?);
        let frame = frames.at(tick, t).map_err(fail)?;
        (frame.ln_h, frame.margin) = (ln_h, margin);
        return Ok(());
    }
    let n = frames.n_agents;
    let a = frames.agent(agent).ok_or_else(|| fail(format!("agent id {agent} outside 0..{n} (n_agents in meta)")))?;
    let row = line.agent_row()?;
    row.store(frames.at(tick, t).map_err(fail)?, a);
    frames.agent_rows += 1;
    Ok(())
}
