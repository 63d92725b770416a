//! Why the monitor stopped short, and the exit code of each reason: printed
//! once, by `main`.

use std::path::PathBuf;

use safeswarm_monitor::attach::AttachError;
use safeswarm_monitor::plot::PlotError;
use safeswarm_monitor::web::{ReplayError, WebError};
use safeswarm_os::stdout::StdoutClosed;
use safeswarm_wire::exit::{self, HasExitCode};
use safeswarm_wire::naming::RunNameError;

use super::connect::ConnectError;

/// Why a `monitor` command failed; its exit code is [`HasExitCode::exit_code`].
#[derive(Debug, thiserror::Error)]
pub enum MonitorError {
    /// A bad `--run-name` (exit 2).
    #[error(transparent)]
    Name(#[from] RunNameError),
    /// A flag out of its bounds, or an output file that cannot be written (exit 2).
    #[error("{0}")]
    Usage(String),
    /// The signal handlers could not be installed (exit 1).
    #[error("installing the signal handlers: {0}")]
    Signals(std::io::Error),
    /// `--connect` could not start watching (exit 2 for bad input, else 1).
    #[error(transparent)]
    Connect(#[from] ConnectError),
    /// A bad `--web` address, or one that cannot be served (exit 2).
    #[error(transparent)]
    Web(#[from] WebError),
    /// Attaching to the run failed (exit 2 for bad input, else 1).
    #[error(transparent)]
    Attach(#[from] AttachError),
    /// `monitor plot`: the recording cannot be plotted (exit 2).
    #[error(transparent)]
    Plot(#[from] PlotError),
    /// `monitor view`: the recording or the address (exit 2).
    #[error(transparent)]
    Replay(#[from] ReplayError),
    /// The summary file could not be written (exit 1).
    #[error("writing the summary {}: {source}", path.display())]
    Summary {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// Stdout is closed (exit 1).
    #[error(transparent)]
    Stdout(#[from] StdoutClosed),
}

impl HasExitCode for MonitorError {
    fn exit_code(&self) -> u8 {
        match self {
            Self::Name(_) | Self::Usage(_) | Self::Plot(_) => exit::USAGE,
            Self::Connect(e) => e.exit_code(),
            Self::Web(e) => e.exit_code(),
            Self::Attach(e) => e.exit_code(),
            Self::Replay(e) => e.exit_code(),
            Self::Stdout(e) => e.exit_code(),
            Self::Signals(_) | Self::Summary { .. } => exit::RUNTIME,
        }
    }
}
