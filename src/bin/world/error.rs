//! Why a `world` command failed, and the exit code of each reason
//! (docs/runtime.md §12): printed once, by `main`.

use std::path::PathBuf;

use safeswarm_os::stdout::StdoutClosed;
use safeswarm_scenario::LoadError;
use safeswarm_scenario::state_file::StateFileError;
use safeswarm_verify::record::RecordError;
use safeswarm_wire::exit::{self, HasExitCode};
use safeswarm_world::runtime::RunError;
use safeswarm_world::{inprocess, stress};

use super::{bounds, hosts};

/// A bad command line that clap cannot see (exit 2).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct UsageError(pub String);

/// Why a `world` command failed; its exit code is [`HasExitCode::exit_code`].
#[derive(Debug, thiserror::Error)]
pub enum WorldError {
    /// A bad command line (exit 2).
    #[error(transparent)]
    Usage(#[from] UsageError),
    /// A flag out of its bounds (exit 2).
    #[error(transparent)]
    Bound(#[from] bounds::BoundError),
    /// A bad scenario file (exit 2).
    #[error(transparent)]
    Load(#[from] LoadError),
    /// A bad state file (exit 2).
    #[error(transparent)]
    State(#[from] StateFileError),
    /// A multi-process run failed (exit 2 for a run name in use).
    #[error(transparent)]
    Run(#[from] RunError),
    /// `world join` could not start the bridge.
    #[error(transparent)]
    Join(#[from] hosts::JoinError),
    /// A stress test failed.
    #[error(transparent)]
    Stress(#[from] stress::StressError),
    /// A u_max sweep failed.
    #[error(transparent)]
    Sweep(#[from] safeswarm_world::sweep::SweepError),
    /// `world falsify` failed.
    #[error(transparent)]
    Falsify(#[from] safeswarm_world::falsify::FalsifyError),
    /// The recording could not be written.
    #[error(transparent)]
    Record(#[from] RecordError),
    /// An in-process run failed (exit 2 for a thread count out of bounds).
    #[error(transparent)]
    InProcess(#[from] inprocess::InProcessError),
    /// `world replay` could not replay (exit 2 for bad input).
    #[error(transparent)]
    Replay(#[from] safeswarm_world::replay::ReplayError),
    /// Stdout is closed.
    #[error(transparent)]
    Stdout(#[from] StdoutClosed),
    /// A report could not be encoded.
    #[error("encoding {what} as JSON: {source}")]
    Json {
        /// Which report.
        what: &'static str,
        /// serde's reason.
        source: serde_json::Error,
    },
    /// The summary file could not be written.
    #[error("writing the summary {}: {source}", path.display())]
    Summary {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
}

impl HasExitCode for WorldError {
    fn exit_code(&self) -> u8 {
        match self {
            WorldError::Usage(_) | WorldError::Bound(_) => exit::USAGE,
            WorldError::Load(e) => e.exit_code(),
            WorldError::State(e) => e.exit_code(),
            WorldError::Run(e) => e.exit_code(),
            WorldError::InProcess(e) => e.exit_code(),
            WorldError::Stress(e) => e.exit_code(),
            WorldError::Sweep(e) => e.exit_code(),
            WorldError::Falsify(e) => e.exit_code(),
            WorldError::Stdout(e) => e.exit_code(),
            WorldError::Replay(e) => e.exit_code(),
            WorldError::Record(_) | WorldError::Join(_) | WorldError::Json { .. } | WorldError::Summary { .. } => {
                exit::RUNTIME
            }
        }
    }
}

/// The error of encoding `what` as JSON.
pub fn json_error(what: &'static str) -> impl FnOnce(serde_json::Error) -> WorldError {
    move |source| WorldError::Json { what, source }
}
