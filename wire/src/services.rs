//! The services of a run and their limits (docs/runtime.md §3). Every limit is set from
//! the documented capacities, because iceoryx2's defaults (2 publishers, 8
//! subscribers, 20 nodes, buffer 2) are too small for a swarm and an opener
//! treats the creator's limits as requirements. The
//! world creates every service; agents and monitors open them.
//!
//! | service | pattern | payload | writer → readers |
//! |---|---|---|---|
//! | `info` | pub-sub, history 1 | [`RunInfo`] | world → agents, monitors |
//! | `sensing/<i>` | pub-sub | [`Sensing`] | world → agent i |
//! | `sensing/<i>` | event | | world wakes agent i |
//! | `command/<i>` | pub-sub | [`Command`] | agent i → world |
//! | `command/<i>` | event | | agent i wakes the world |
//! | `truth` | pub-sub, slice | [`TruthHeader`] + [`TruthEntry`]s | world → monitors |
//! | `truth` | event | | world wakes the monitors |
//!
//! Each event service has one notifier, so no wake-up is lost to the race of
//! several notifiers on one listener (iceoryx2 0.10 can lose one then).

use iceoryx2::node::Node;
use iceoryx2::port::listener::ListenerCreateError;
use iceoryx2::port::notifier::NotifierCreateError;
use iceoryx2::port::publisher::PublisherCreateError;
use iceoryx2::port::subscriber::SubscriberCreateError;
use iceoryx2::prelude::ipc;
use iceoryx2::service::builder::event::{EventCreateError, EventOpenError};
use iceoryx2::service::builder::publish_subscribe::{PublishSubscribeCreateError, PublishSubscribeOpenError};
use iceoryx2::service::port_factory::{event, publish_subscribe};
use iceoryx2::service::service_name::{ServiceName, ServiceNameError};

use crate::messages::{Command, RunInfo, Sensing, TruthEntry, TruthHeader};
use crate::naming::RunName;
use safeswarm_scenario::capacity::{MAX_AGENTS, MAX_OBSTACLES};

/// Most monitors attached to one run at once.
pub const MAX_MONITORS: usize = 16;
/// Buffer of an agent's sensing subscriber [samples]; older samples are
/// overwritten, the agent uses the newest.
pub const SENSING_BUFFER: usize = 2;
/// Buffer of the world's command subscriber per agent [samples]: on the
/// futex path the world looks at it every `COMMAND_BUFFER − 1` ticks
/// (docs/runtime.md §18, "The service is still read").
pub const COMMAND_BUFFER: usize = 16;
/// Buffer of a monitor's truth subscriber [samples] (a monitor that falls
/// further behind loses the oldest and counts them).
pub const TRUTH_BUFFER: usize = 64;
/// Ports per per-agent service side: the running agent and a restarted one
/// that overlaps it for a moment (`--restart-dead`).
const AGENT_PORTS: usize = 2;

/// A pub-sub service of the run.
pub type PubSub<T> = publish_subscribe::PortFactory<ipc::Service, T, ()>;
/// The truth service.
pub type TruthService = publish_subscribe::PortFactory<ipc::Service, [TruthEntry], TruthHeader>;
/// An event service of the run.
pub type Event = event::PortFactory<ipc::Service>;

/// A service or port could not be created or opened.
#[derive(Debug, Clone, thiserror::Error)]
#[error("iceoryx2 service {service}: {failure}")]
pub struct ServiceError {
    /// The service name.
    pub service: String,
    /// What iceoryx2 said.
    #[source]
    pub failure: ServiceFailure,
}

/// iceoryx2's reason, per operation.
#[derive(Debug, Clone, Copy, thiserror::Error)]
pub enum ServiceFailure {
    /// The name is not a valid service name.
    #[error("not a valid service name: {0}")]
    Name(#[from] ServiceNameError),
    /// Creating a pub-sub service.
    #[error("creating it: {0}")]
    CreatePubSub(#[from] PublishSubscribeCreateError),
    /// Opening a pub-sub service.
    #[error("opening it: {0}")]
    OpenPubSub(#[from] PublishSubscribeOpenError),
    /// Creating an event service.
    #[error("creating it: {0}")]
    CreateEvent(#[from] EventCreateError),
    /// Opening an event service.
    #[error("opening it: {0}")]
    OpenEvent(#[from] EventOpenError),
    /// Creating a publisher.
    #[error("creating a publisher: {0}")]
    Publisher(#[from] PublisherCreateError),
    /// Creating a subscriber.
    #[error("creating a subscriber: {0}")]
    Subscriber(#[from] SubscriberCreateError),
    /// Creating a notifier.
    #[error("creating a notifier: {0}")]
    Notifier(#[from] NotifierCreateError),
    /// Creating a listener.
    #[error("creating a listener: {0}")]
    Listener(#[from] ListenerCreateError),
}

impl ServiceError {
    /// The error of service `service` of `run`.
    pub fn of(run: &RunName, service: &str) -> impl FnOnce(ServiceFailure) -> Self {
        let service = run.service(service);
        move |failure| Self { service, failure }
    }

    /// Whether creating failed because the service exists (left by a dead
    /// world whose processes are still attached).
    #[must_use]
    pub fn exists(&self) -> bool {
        matches!(self.failure, ServiceFailure::CreatePubSub(PublishSubscribeCreateError::AlreadyExists))
            || matches!(self.failure, ServiceFailure::CreateEvent(EventCreateError::AlreadyExists))
    }
}

/// Create (the world) or open (everyone else).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Access {
    /// Create; fails if it exists.
    Create,
    /// Open; fails if it does not exist.
    Open,
}

fn name(run: &RunName, service: &str) -> Result<ServiceName, ServiceError> {
    let full = run.service(service);
    ServiceName::new(&full).map_err(|e| ServiceError { service: full, failure: e.into() })
}

fn failed<E: Into<ServiceFailure>>(run: &RunName, service: &str) -> impl FnOnce(E) -> ServiceError {
    let of = ServiceError::of(run, service);
    move |e| of(e.into())
}

/// The run's static data, with history 1 for late joiners.
///
/// # Errors
/// iceoryx2 could not create or open it.
pub fn info(node: &Node<ipc::Service>, run: &RunName, access: Access) -> Result<PubSub<RunInfo>, ServiceError> {
    let s = "info";
    let b = node
        .service_builder(&name(run, s)?)
        .publish_subscribe::<RunInfo>()
        .history_size(1)
        .subscriber_max_buffer_size(1)
        .max_publishers(1)
        .max_subscribers(MAX_AGENTS * AGENT_PORTS + MAX_MONITORS)
        .max_nodes(MAX_AGENTS * AGENT_PORTS + MAX_MONITORS + 1);
    match access {
        Access::Create => b.create().map_err(failed(run, s)),
        Access::Open => b.open().map_err(failed(run, s)),
    }
}

/// Agent i's sensing samples.
///
/// # Errors
/// iceoryx2 could not create or open it.
pub fn sensing(
    node: &Node<ipc::Service>,
    run: &RunName,
    i: usize,
    access: Access,
) -> Result<PubSub<Sensing>, ServiceError> {
    let s = format!("sensing/{i}");
    let b = node
        .service_builder(&name(run, &s)?)
        .publish_subscribe::<Sensing>()
        .history_size(0)
        .subscriber_max_buffer_size(SENSING_BUFFER)
        .max_publishers(1)
        .max_subscribers(AGENT_PORTS)
        .max_nodes(AGENT_PORTS + 1);
    match access {
        Access::Create => b.create().map_err(failed(run, &s)),
        Access::Open => b.open().map_err(failed(run, &s)),
    }
}

/// Agent i's commands.
///
/// # Errors
/// iceoryx2 could not create or open it.
pub fn command(
    node: &Node<ipc::Service>,
    run: &RunName,
    i: usize,
    access: Access,
) -> Result<PubSub<Command>, ServiceError> {
    let s = format!("command/{i}");
    let b = node
        .service_builder(&name(run, &s)?)
        .publish_subscribe::<Command>()
        .history_size(0)
        .subscriber_max_buffer_size(COMMAND_BUFFER)
        .max_publishers(AGENT_PORTS)
        .max_subscribers(1)
        .max_nodes(AGENT_PORTS + 1);
    match access {
        Access::Create => b.create().map_err(failed(run, &s)),
        Access::Open => b.open().map_err(failed(run, &s)),
    }
}

/// The truth samples: at most [`MAX_AGENTS`] + [`MAX_OBSTACLES`] entries.
///
/// # Errors
/// iceoryx2 could not create or open it.
pub fn truth(node: &Node<ipc::Service>, run: &RunName, access: Access) -> Result<TruthService, ServiceError> {
    let s = "truth";
    let b = node
        .service_builder(&name(run, s)?)
        .publish_subscribe::<[TruthEntry]>()
        .user_header::<TruthHeader>()
        .history_size(0)
        .subscriber_max_buffer_size(TRUTH_BUFFER)
        .max_publishers(1)
        .max_subscribers(MAX_MONITORS)
        .max_nodes(MAX_MONITORS + 1);
    match access {
        Access::Create => b.create().map_err(failed(run, s)),
        Access::Open => b.open().map_err(failed(run, s)),
    }
}

/// Most entries of a truth sample.
pub const TRUTH_CAPACITY: usize = MAX_AGENTS + MAX_OBSTACLES;

/// An event service with one notifier and `listeners` listeners.
///
/// # Errors
/// iceoryx2 could not create or open it.
pub fn event(
    node: &Node<ipc::Service>,
    run: &RunName,
    service: &str,
    listeners: usize,
    access: Access,
) -> Result<Event, ServiceError> {
    let b = node
        .service_builder(&name(run, service)?)
        .event()
        .max_notifiers(AGENT_PORTS)
        .max_listeners(listeners)
        .max_nodes(listeners + AGENT_PORTS + 1);
    match access {
        Access::Create => b.create().map_err(failed(run, service)),
        Access::Open => b.open().map_err(failed(run, service)),
    }
}

/// Name of agent i's sensing event service.
#[must_use]
pub fn sensing_event(i: usize) -> String {
    format!("sensing/{i}")
}

/// Name of agent i's command event service.
#[must_use]
pub fn command_event(i: usize) -> String {
    format!("command/{i}")
}

/// Name of the truth event service; its listeners are the monitors.
pub const TRUTH_EVENT: &str = "truth";
/// Listeners of the truth event.
pub const TRUTH_LISTENERS: usize = MAX_MONITORS;
/// Listeners of an agent's sensing event (the agent and a restarted one).
pub const SENSING_LISTENERS: usize = AGENT_PORTS;
/// Listeners of an agent's command event (the world).
pub const COMMAND_LISTENERS: usize = 1;
