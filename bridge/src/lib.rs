//! Agents on other hosts (docs/runtime.md §19): a
//! bridge that mirrors a run's iceoryx2 services over Zenoh, so neither the
//! world's tick loop nor the agents change. Host A's bridge (`serve`) stands
//! in for the remote agents on the world's services; host B's (`join`)
//! stands in for the world on a namespace of host B's own and starts the
//! agents there; a monitor's (`watch`) mirrors the truth alone. Only this
//! crate links Zenoh.

pub mod batch;
pub mod certs;
pub mod claims;
pub mod clock;
pub mod door;
pub mod gather;
pub mod join;
pub mod link;
pub mod ports;
pub mod probe;
pub mod refused;
mod scenario_copy;
pub mod serve;
mod serve_batches;
pub mod tls;
pub mod watch;
pub mod wire;

use std::path::PathBuf;
use std::time::Duration;

/// Longest single wait of a bridge's loops: signals, the world's liveness
/// and the stop flag are checked at least this often.
pub const POLL: Duration = Duration::from_millis(50);

/// Exit code of a bad command line or a refused id.
pub const EXIT_USAGE: u8 = 2;
/// Exit code of a runtime failure (link lost, iceoryx2, the world gone).
pub const EXIT_RUNTIME: u8 = 1;
/// Exit code of `join` when an agent ended with a failure.
pub const EXIT_DEGRADED: u8 = 4;

/// Why a bridge stopped.
#[derive(Debug, thiserror::Error)]
pub enum BridgeError {
    /// The link could not be set up.
    #[error(transparent)]
    Link(#[from] link::LinkError),
    /// The keys on stdin.
    #[error("reading the remote agents' keys on stdin: {0}")]
    Keys(String),
    /// iceoryx2 or the run's files.
    #[error("{0}")]
    Ipc(String),
    /// Host B's namespace could not be taken.
    #[error("{0}")]
    Namespace(String),
    /// `--ids` names an agent host A does not run remotely.
    #[error("--ids: agent {0} is not remote on host A (its world runs --remote {1:?})")]
    NotRemote(usize, Vec<usize>),
    /// The TLS folder.
    #[error(transparent)]
    Tls(#[from] tls::TlsError),
    /// Host A refused this join.
    #[error("host A refused this join: {0}")]
    Refused(String),
    /// Nobody answered.
    #[error("no bridge answered on {0} within {1:?} (is `world run --listen … --remote …` running there?)")]
    NoPeer(String, Duration),
    /// Host A's bridge vanished for too long.
    #[error("host A's bridge has been gone for more than {0:?}; the agents here are stopped")]
    LinkLost(Duration),
    /// The world of the run is gone.
    #[error("the world of run {0} is gone")]
    WorldGone(String),
    /// SIGINT, SIGTERM or SIGHUP.
    #[error("interrupted")]
    Interrupted,
    /// The stats file.
    #[error("writing {}: {source}", path.display())]
    Stats {
        /// The file.
        path: PathBuf,
        /// What failed.
        source: std::io::Error,
    },
}

impl BridgeError {
    /// This host's namespace (`--local-name`, default the run's name) could
    /// not be taken; a name in use says the fix: on the world's own host (a
    /// two-host example tried on one machine) the world holds the run's
    /// name, so this side needs its own.
    #[must_use]
    pub fn local_namespace(e: safeswarm_host::NamespaceError) -> Self {
        let hint = if e.in_use() { "; give this host's side its own name with --local-name" } else { "" };
        Self::Namespace(format!("{e}{hint}"))
    }

    /// The exit code it stands for.
    #[must_use]
    pub fn exit_code(&self) -> u8 {
        match self {
            Self::Link(link::LinkError::Endpoint(_)) | Self::NotRemote(..) => EXIT_USAGE,
            Self::Namespace(_) | Self::Tls(_) | Self::Refused(_) => EXIT_USAGE,
            _ => EXIT_RUNTIME,
        }
    }
}
