//! The agent's errors, one enum per operation (connecting, receiving,
//! replying), each wrapping the iceoryx2 error it came from; [`AgentError`]
//! is the top level, with the exit code of the README's table.

use iceoryx2::port::listener::ListenerCreateError;
use iceoryx2::port::notifier::{NotifierCreateError, NotifierNotifyError};
use iceoryx2::port::publisher::PublisherCreateError;
use iceoryx2::port::subscriber::SubscriberCreateError;
use iceoryx2::port::{ReceiveError, SendError};
use iceoryx2::prelude::SemanticStringError;
use safeswarm_os::user_root::RootError;
use safeswarm_wire::auth::KeyError;
pub use safeswarm_wire::exit::HasExitCode;
use safeswarm_wire::naming::{NodeError, RunNameError};
use safeswarm_wire::run_info::RunInfoError;
use safeswarm_wire::services::ServiceError;

/// Exit code 1: the world is gone, no world runs the run, or a runtime failure.
pub const EXIT_RUNTIME: u8 = safeswarm_wire::exit::RUNTIME;
/// Exit code 2: a bad command line, no credentials, an unusable run directory.
pub const EXIT_USAGE: u8 = safeswarm_wire::exit::USAGE;

/// Joining the run failed.
#[derive(Debug, thiserror::Error)]
pub enum ConnectError {
    /// Bad run name.
    #[error(transparent)]
    Name(#[from] RunNameError),
    /// No key on stdin: not started by a world.
    #[error(transparent)]
    Key(#[from] KeyError),
    /// The run's directory or names cannot be used.
    #[error(transparent)]
    Root(#[from] RootError),
    /// The agent's node could not be created.
    #[error("creating the agent's node: {0}")]
    Node(#[from] NodeError),
    /// The run's shared-memory files, looked through by an agent its world
    /// did not spawn, or spawned after its own look (a file of another user).
    #[error("the run's shared memory: {0}")]
    Files(NodeError),
    /// The node's name.
    #[error("naming the agent's node: {0:?}")]
    NodeName(SemanticStringError),
    /// An iceoryx2 service of the run.
    #[error(transparent)]
    Service(#[from] ServiceError),
    /// The sensing (or static data) subscriber.
    #[error("subscribing: {0}")]
    Subscriber(#[from] SubscriberCreateError),
    /// The sensing listener.
    #[error("creating the sensing listener: {0}")]
    Listener(#[from] ListenerCreateError),
    /// The command publisher.
    #[error("creating the command publisher: {0}")]
    Publisher(#[from] PublisherCreateError),
    /// The command notifier.
    #[error("creating the command notifier: {0}")]
    Notifier(#[from] NotifierCreateError),
    /// Reading the run's static data.
    #[error("receiving the run's static data: {0}")]
    Receive(#[from] ReceiveError),
    /// Saying hello.
    #[error("greeting the world: {0}")]
    Hello(#[from] ReplyError),
    /// No world published the run's static data.
    #[error("no world is running run {run:?} ({why}, after {:.1} s)", waited.as_secs_f64())]
    NoWorld {
        /// The run.
        run: String,
        /// What showed it.
        why: &'static str,
        /// How long it waited.
        waited: std::time::Duration,
    },
    /// The scenario could not be rebuilt from the static data.
    #[error(transparent)]
    Scenario(#[from] RunInfoError),
    /// The id is not an agent of the run.
    #[error("the run has agents 0..{n} only")]
    NoSuchAgent {
        /// N.
        n: usize,
    },
    /// The sensing log (tests) could not be created.
    #[error("creating the sensing log: {0}")]
    Log(std::io::Error),
}

/// Waiting for or reading a sensing sample failed.
#[derive(Debug, thiserror::Error)]
pub enum RecvError {
    /// Sleeping on the sensing listener's descriptor.
    #[error("waiting for sensing: {0}")]
    Wait(std::io::Error),
    /// Taking a sample.
    #[error("receiving sensing: {0}")]
    Receive(#[from] ReceiveError),
    /// Answering a sample that needs no control (hello, echo, rejected).
    #[error(transparent)]
    Answer(#[from] ReplyError),
    /// Writing the sensing log (tests).
    #[error("writing the sensing log: {0}")]
    Log(#[from] std::io::Error),
}

/// Sending a command failed.
#[derive(Debug, thiserror::Error)]
pub enum ReplyError {
    /// Publishing it.
    #[error("sending a command: {0}")]
    Send(#[from] SendError),
    /// Waking the world.
    #[error("notifying the world: {0}")]
    Notify(#[from] NotifierNotifyError),
}

/// Why an agent failed.
#[derive(Debug, thiserror::Error)]
pub enum AgentError {
    /// Joining the run.
    #[error(transparent)]
    Connect(#[from] ConnectError),
    /// Receiving.
    #[error(transparent)]
    Recv(#[from] RecvError),
    /// Replying.
    #[error(transparent)]
    Reply(#[from] ReplyError),
}

impl HasExitCode for ConnectError {
    /// 2 for what the user must fix (the command line, no credentials, the
    /// run directory, another user's files), else 1.
    fn exit_code(&self) -> u8 {
        match self {
            Self::Name(_)
            | Self::Key(_)
            | Self::Root(_)
            | Self::Node(NodeError::Root(_) | NodeError::Foreign { .. })
            | Self::Files(NodeError::Root(_) | NodeError::Foreign { .. }) => EXIT_USAGE,
            _ => EXIT_RUNTIME,
        }
    }
}

impl HasExitCode for AgentError {
    /// The process's exit code (the README's table): see
    /// [`ConnectError`]'s; a failure mid-run is 1.
    fn exit_code(&self) -> u8 {
        match self {
            Self::Connect(e) => e.exit_code(),
            Self::Recv(_) | Self::Reply(_) => EXIT_RUNTIME,
        }
    }
}
