//! Why a multi-process run failed, one variant per operation; its exit code
//! follows the one rule of `safeswarm_wire::exit`.

use std::process::ExitStatus;

use iceoryx2::port::SendError;
use safeswarm_verify::record::RecordError;
use safeswarm_wire::exit::{self, HasExitCode};
use safeswarm_wire::run_info::RunInfoError;
use safeswarm_wire::services::ServiceError;

use super::waiter::WaiterError;
use safeswarm_host::NamespaceError;

/// A multi-process run could not start or go on.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The run's namespace could not be taken (a name in use: exit 2).
    #[error("{}{}", .0, if .0.in_use() { "; pick another with --run-name" } else { "" })]
    Namespace(#[from] NamespaceError),
    /// A service or port of the run failed.
    #[error(transparent)]
    Service(#[from] ServiceError),
    /// The run's static data could not be made.
    #[error(transparent)]
    RunInfo(#[from] RunInfoError),
    /// The run's static data could not be published.
    #[error("publishing the run's static data: {0}")]
    Publish(#[source] SendError),
    /// A child process could not be started.
    #[error("starting a process of the run: {0}")]
    Spawn(#[source] std::io::Error),
    /// The WaitSet could not be set up.
    #[error(transparent)]
    Waiter(#[from] WaiterError),
    /// `--wake futex` with an agent program that is not this world's agent.
    #[error("{0}")]
    WakeForeign(String),
    /// The deadline timer could not be created or armed.
    #[error("the deadline timer: {0}")]
    Timer(#[source] std::io::Error),
    /// Some agents did not say hello in time.
    #[error("agents {} did not connect: no agent said hello for {seconds:.1} s (run {run})", list(missing))]
    NotConnected {
        /// The silent agents.
        missing: Vec<usize>,
        /// The connect timeout [s]: the longest wait for one more hello.
        seconds: f64,
        /// The run.
        run: String,
    },
    /// An agent's process exited before its hello.
    #[error("agent {agent} exited with {status} before connecting (run {run})")]
    ExitedBeforeConnecting {
        /// The agent.
        agent: usize,
        /// Its exit status.
        status: ExitStatus,
        /// The run.
        run: String,
    },
    /// A shared-memory file of the run belongs to another user, found once
    /// the agents had connected (exit 2).
    #[error("run {run}: {source}")]
    Files {
        /// The run.
        run: String,
        /// The file and its owner.
        source: safeswarm_wire::naming::NodeError,
    },
    /// A terminating signal came before the ticks began.
    #[error("interrupted while {0}")]
    Interrupted(&'static str),
    /// The recording could not be written.
    #[error(transparent)]
    Record(#[from] RecordError),
    /// The bridge to the remote agents did not come up (its own exit code
    /// 2, a bad `--tls` folder or flag, is the run's too).
    #[error(transparent)]
    Bridge(#[from] super::hosts::BridgeFailed),
}

fn list(agents: &[usize]) -> String {
    agents.iter().map(ToString::to_string).collect::<Vec<_>>().join(", ")
}

impl HasExitCode for RunError {
    /// A run name in use, an unusable run directory or a scenario path
    /// that does not fit: exit 2; anything else is a runtime failure (exit 1).
    fn exit_code(&self) -> u8 {
        match self {
            RunError::Namespace(e) => e.exit_code(),
            RunError::RunInfo(e) => e.exit_code(),
            RunError::Files { source, .. } => source.exit_code(),
            RunError::WakeForeign(_) => exit::USAGE,
            RunError::Bridge(b) if b.code == Some(i32::from(exit::USAGE)) => exit::USAGE,
            _ => exit::RUNTIME,
        }
    }
}
