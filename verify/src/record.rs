//! The recording of a run, chosen by the file's extension: `.mcap` writes
//! MCAP (the log format Foxglove, Lichtblick and ROS 2 bags read: JSON
//! messages on one channel per kind, their JSON schemas in the file, see
//! [`crate::record_mcap`]); any other name writes the CSV of
//! [`crate::record_csv`] and its sidecar `<file>.meta.json`. Either is
//! readable when its writer is killed mid-run (docs/runtime.md §12).

use std::path::{Path, PathBuf};

use safeswarm_scenario::Scenario;

use crate::record_csv::CsvRecorder;
pub use crate::record_csv::header;
use crate::record_mcap::McapRecorder;
use crate::record_run::RunMeta;
use crate::summary::Summary;
use crate::verify::{Frame, TickRecord};

/// Why the recording failed.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// Creating or writing a file.
    #[error("recording {}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The MCAP writer refused a record.
    #[error("recording {}: MCAP: {source}", path.display())]
    Mcap {
        /// The file.
        path: PathBuf,
        /// The writer's error.
        source: mcap::McapError,
    },
}

/// True when `path` names an MCAP recording (extension `.mcap`, any case).
#[must_use]
pub fn is_mcap(path: &Path) -> bool {
    path.extension().is_some_and(|e| e.eq_ignore_ascii_case("mcap"))
}

enum Format {
    Csv(Box<CsvRecorder>),
    Mcap(Box<McapRecorder>),
}

/// Writes the recording as the run goes.
pub struct Recorder {
    format: Format,
}

impl Recorder {
    /// Creates `path` for a scenario: MCAP when it ends in `.mcap` (its
    /// schemas, channels and start metadata written at once), else CSV (and
    /// its sidecar, written now and rewritten at the end).
    ///
    /// # Errors
    /// The file cannot be created.
    pub fn create(path: &Path, scenario: &Scenario) -> Result<Self, RecordError> {
        Self::create_with(path, scenario, None)
    }

    /// [`Recorder::create`], an MCAP carrying `run` (what made the run: the
    /// scenario's text, the options, the versions) as its
    /// [`crate::record_run::RUN_RECORD`] metadata record, written at once. A
    /// CSV does not carry it (the CSV and its sidecar are unchanged).
    ///
    /// # Errors
    /// The file cannot be created.
    pub fn create_with(path: &Path, scenario: &Scenario, run: Option<&RunMeta>) -> Result<Self, RecordError> {
        let format = if is_mcap(path) {
            Format::Mcap(Box::new(McapRecorder::create(path, scenario, run)?))
        } else {
            Format::Csv(Box::new(CsvRecorder::create(path, scenario)?))
        };
        Ok(Self { format })
    }

    /// Appends one tick.
    ///
    /// # Errors
    /// Writing fails.
    pub fn write_tick(&mut self, frame: &Frame<'_>, record: &TickRecord) -> Result<(), RecordError> {
        match &mut self.format {
            Format::Csv(r) => r.write_tick(frame, record),
            Format::Mcap(r) => r.write_tick(frame, record),
        }
    }

    /// Appends the summary's events (violations, then faults) not written
    /// yet; call it as often as wanted. MCAP only: the CSV has no events.
    ///
    /// # Errors
    /// Writing fails.
    pub fn write_events(&mut self, summary: &Summary) -> Result<(), RecordError> {
        match &mut self.format {
            Format::Csv(_) => Ok(()),
            Format::Mcap(r) => r.write_events(summary),
        }
    }

    /// Ends the recording: flushes the CSV and rewrites `<path>.meta.json`
    /// with the obstacles' tracks (atomically), or
    /// writes the MCAP's metadata and summary section. Returns the file
    /// holding the metadata.
    ///
    /// # Errors
    /// Writing fails.
    pub fn finish(&mut self) -> Result<PathBuf, RecordError> {
        match &mut self.format {
            Format::Csv(r) => r.finish(),
            Format::Mcap(r) => r.finish(),
        }
    }
}
