//! Offline plots of a recorded run, in the style of Figs. 1–5 of Wang, Dong,
//! Hong and Johansson, "Distributed safety-critical control of nonlinear
//! multi-agent systems" (Automatica).
//!
//! [`plot_recording`] reads a recording (a CSV and its `<csv>.meta.json`
//! sidecar, or an MCAP file, by its extension `.mcap`)
//! and writes five figures, each as PNG and SVG: constraint values `c_i(t)`,
//! distances `d_ij(t)`, trajectory snapshots, control norms `‖u_i(t)‖` and the
//! certificate `ln H`. Subscripts are typeset as subscripts (`_{…}` in the
//! labels).

mod bounds;
mod distances;
pub(crate) mod meta;
pub(crate) mod recording;
mod recording_mcap;
mod series;
mod style;
mod time_charts;
mod trajectories;
mod typeset;

#[cfg(test)]
mod reader_tests;
#[cfg(test)]
mod tests;

use std::path::{Path, PathBuf};

use meta::Meta;
use recording::Recording;

/// Options for [`plot_recording`].
#[derive(Debug, Clone, Default)]
pub struct PlotOptions {
    /// Times (seconds) of the trajectory snapshots, one panel each.
    /// `None` selects 4 evenly spaced times including the first and last tick.
    pub snapshot_times: Option<Vec<f64>>,
    /// Draw each agent's sensing circle of radius R in the trajectory panels
    /// (default off: they clutter the panels).
    pub r_circles: bool,
}

/// Everything that can go wrong while plotting a recording.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// A file or directory could not be read, created or written.
    #[error("I/O error on {}: {source}", path.display())]
    Io {
        /// The file or directory concerned.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// The recording's sidecar is missing: the CSV exists but was not
    /// written by `--record` (which writes both), or the sidecar was moved.
    #[error("{}: no sidecar {} beside it (`world run --record FILE.csv` writes both)", csv.display(), meta.display())]
    NoMeta {
        /// The CSV the user named.
        csv: PathBuf,
        /// The sidecar looked for.
        meta: PathBuf,
    },
    /// The CSV is malformed (missing column, unparsable number, bad agent id, ...).
    #[error("{}:{line}: {message}", path.display())]
    Csv {
        /// The CSV file.
        path: PathBuf,
        /// 1-based line number (the header is line 1).
        line: usize,
        /// What is wrong, naming the column.
        message: String,
    },
    /// The sidecar JSON is malformed or inconsistent with the CSV.
    #[error("{}: {message}", path.display())]
    Meta {
        /// The sidecar file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// The CSV has no agent rows to plot.
    #[error("{}: recording contains no agent rows", path.display())]
    Empty {
        /// The CSV file.
        path: PathBuf,
    },
    /// A `--times` snapshot time is not finite or lies outside the recording.
    #[error("--times: {time} s is not a time of the recording {} (it covers {first} … {last} s)", csv.display())]
    Time {
        /// The recording.
        csv: PathBuf,
        /// The time asked for [s].
        time: f64,
        /// Its first frame's time [s].
        first: f64,
        /// Its last frame's time [s].
        last: f64,
    },
    /// Drawing or encoding a figure failed.
    #[error("cannot draw {}: {message}", file.display())]
    Draw {
        /// The figure being written.
        file: PathBuf,
        /// The backend's message.
        message: String,
    },
}

/// Result type of the internal drawing functions.
type DrawResult = Result<(), Box<dyn std::error::Error>>;

/// The five figures.
#[derive(Debug, Clone, Copy)]
enum Figure {
    Constraints,
    Distances,
    Trajectories,
    ControlNorm,
    Certificate,
}

impl Figure {
    const ALL: [Figure; 5] =
        [Figure::Constraints, Figure::Distances, Figure::Trajectories, Figure::ControlNorm, Figure::Certificate];

    /// The file name without extension.
    fn name(self) -> &'static str {
        match self {
            Figure::Constraints => "constraints",
            Figure::Distances => "distances",
            Figure::Trajectories => "trajectories",
            Figure::ControlNorm => "control_norm",
            Figure::Certificate => "certificate",
        }
    }

    fn draw<C: typeset::Canvas>(self, input: &Input, canvas: &C) -> DrawResult {
        match self {
            Figure::Constraints => time_charts::constraints(input, canvas),
            Figure::Distances => distances::draw(input, canvas),
            Figure::Trajectories => trajectories::draw(input, canvas),
            Figure::ControlNorm => time_charts::control_norm(input, canvas),
            Figure::Certificate => time_charts::certificate(input, canvas),
        }
    }
}

/// Everything a chart needs: the recording, its metadata and the options.
struct Input<'a> {
    rec: &'a Recording,
    meta: &'a Meta,
    options: &'a PlotOptions,
}

/// Path of the sidecar metadata file: `<csv path>.meta.json`.
fn meta_path(csv: &Path) -> PathBuf {
    let mut s = csv.as_os_str().to_owned();
    s.push(".meta.json");
    PathBuf::from(s)
}

/// Reads a recording, MCAP by its extension `.mcap`, else a CSV and its
/// sidecar `<csv>.meta.json`.
pub(crate) fn load(path: &Path) -> Result<(Meta, Recording), PlotError> {
    if safeswarm_verify::record::is_mcap(path) {
        return recording_mcap::load(path);
    }
    let meta_file = meta_path(path);
    if !meta_file.exists() {
        return Err(PlotError::NoMeta { csv: path.to_path_buf(), meta: meta_file });
    }
    let meta = Meta::load(&meta_file)?;
    let rec = Recording::load(path, meta.n_agents, &meta_file)?;
    if rec.dim != meta.dim {
        return Err(PlotError::Meta {
            path: meta_file,
            message: format!("dim is {} but the CSV has dim {}", meta.dim, rec.dim),
        });
    }
    Ok((meta, rec))
}

/// Reads the recording at `path` as `monitor plot` and `monitor view` do
/// (a regular file, then [`load`]) without drawing it; returns its number of
/// frames. Lets tests reach the readers through their public entry point.
///
/// # Errors
/// The same as [`plot_recording`]'s before it draws: every one names `path`
/// or its sidecar `<path>.meta.json`.
pub fn read_recording(path: &Path) -> Result<usize, PlotError> {
    safeswarm_scenario::input_file::regular_file(path)
        .map_err(|source| PlotError::Io { path: path.to_path_buf(), source })?;
    let (_, rec) = load(path)?;
    Ok(rec.frames.len())
}

/// Every snapshot time must be finite and within the recording (1 ns of
/// slack): a time beyond it would silently show the nearest frame instead.
fn check_times(csv: &Path, rec: &Recording, options: &PlotOptions) -> Result<(), PlotError> {
    let (Some(first), Some(last)) = (rec.frames.first().map(|f| f.t), rec.frames.last().map(|f| f.t)) else {
        return Err(PlotError::Empty { path: csv.to_path_buf() });
    };
    let within = |s: f64| s >= first - 1e-9 && s <= last + 1e-9;
    match options.snapshot_times.iter().flatten().find(|&&s| !within(s)) {
        Some(&time) => Err(PlotError::Time { csv: csv.to_path_buf(), time, first, last }),
        None => Ok(()),
    }
}

/// Reads `csv` and its sidecar `<csv>.meta.json`, writes `constraints`,
/// `distances`, `trajectories`, `control_norm` and `certificate`, each as
/// `.png` and `.svg`, into `out_dir` (created if missing) and returns their
/// paths in that order (PNG before SVG).
pub fn plot_recording(csv: &Path, out_dir: &Path, options: &PlotOptions) -> Result<Vec<PathBuf>, PlotError> {
    // The CSV the user named is checked first: a missing recording is
    // reported as such, not as its missing sidecar.
    // Only regular files: a FIFO would block in open(), /dev/zero never ends.
    safeswarm_scenario::input_file::regular_file(csv)
        .map_err(|source| PlotError::Io { path: csv.to_path_buf(), source })?;
    let (meta, rec) = load(csv)?;
    check_times(csv, &rec, options)?;
    std::fs::create_dir_all(out_dir).map_err(|source| PlotError::Io { path: out_dir.to_path_buf(), source })?;
    style::register_font().map_err(|message| PlotError::Draw { file: out_dir.to_path_buf(), message })?;
    let input = Input { rec: &rec, meta: &meta, options };
    let mut written = Vec::with_capacity(2 * Figure::ALL.len());
    for fig in Figure::ALL {
        let png = out_dir.join(format!("{}.png", fig.name()));
        let svg = out_dir.join(format!("{}.svg", fig.name()));
        fig.draw(&input, &typeset::Png(&png))
            .map_err(|e| PlotError::Draw { file: png.clone(), message: e.to_string() })?;
        fig.draw(&input, &typeset::Svg(&svg))
            .map_err(|e| PlotError::Draw { file: svg.clone(), message: e.to_string() })?;
        written.extend([png, svg]);
    }
    Ok(written)
}
