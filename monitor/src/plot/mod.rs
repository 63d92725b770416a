//! Offline plots of a recorded run, in the style of Figs. 1–5 of Wang, Dong,
//! Hong and Johansson, "Distributed safety-critical control of nonlinear
//! multi-agent systems" (Automatica).
//!
//! [`plot_recording`] reads a recording CSV and its `<csv>.meta.json` sidecar
//! and writes five PNG files: constraint values `c_i(t)`, distances `d_ij(t)`,
//! trajectory snapshots, control norms `‖u_i(t)‖` and the certificate `ln H`.

mod distances;
mod meta;
mod recording;
mod series;
mod style;
mod time_charts;
mod trajectories;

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
    /// Drawing or encoding a PNG failed.
    #[error("cannot draw {}: {message}", file.display())]
    Draw {
        /// The PNG being written.
        file: PathBuf,
        /// The backend's message.
        message: String,
    },
}

/// Result type of the internal drawing functions.
type DrawResult = Result<(), Box<dyn std::error::Error>>;

/// Signature of one figure's drawing function.
type DrawFn = fn(&Input, &Path) -> DrawResult;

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

/// Reads `csv` and its sidecar `<csv>.meta.json`, writes `constraints.png`,
/// `distances.png`, `trajectories.png`, `control_norm.png` and
/// `certificate.png` into `out_dir` (created if missing) and returns their
/// paths in that order.
pub fn plot_recording(csv: &Path, out_dir: &Path, options: &PlotOptions) -> Result<Vec<PathBuf>, PlotError> {
    // The CSV the user named is checked first: a missing recording is
    // reported as such, not as its missing sidecar.
    std::fs::File::open(csv).map_err(|source| PlotError::Io { path: csv.to_path_buf(), source })?;
    let meta_file = meta_path(csv);
    if !meta_file.exists() {
        return Err(PlotError::NoMeta { csv: csv.to_path_buf(), meta: meta_file });
    }
    let meta = Meta::load(&meta_file)?;
    let rec = Recording::load(csv, meta.n_agents)?;
    if rec.dim != meta.dim {
        return Err(PlotError::Meta {
            path: meta_file,
            message: format!("dim is {} but the CSV has dim {}", meta.dim, rec.dim),
        });
    }
    std::fs::create_dir_all(out_dir).map_err(|source| PlotError::Io { path: out_dir.to_path_buf(), source })?;
    style::register_font().map_err(|message| PlotError::Draw { file: out_dir.to_path_buf(), message })?;
    let input = Input { rec: &rec, meta: &meta, options };
    let charts: [(&str, DrawFn); 5] = [
        ("constraints.png", time_charts::constraints),
        ("distances.png", distances::draw),
        ("trajectories.png", trajectories::draw),
        ("control_norm.png", time_charts::control_norm),
        ("certificate.png", time_charts::certificate),
    ];
    let mut written = Vec::with_capacity(charts.len());
    for (name, draw) in charts {
        let file = out_dir.join(name);
        draw(&input, &file).map_err(|e| PlotError::Draw { file: file.clone(), message: e.to_string() })?;
        written.push(file);
    }
    Ok(written)
}
