//! The iceoryx2 side of a bridge: the ports it holds on one host's services
//! of a run, one set per thread (a port stays in the thread that made it).

use iceoryx2::node::Node;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::ipc;
use safeswarm_wire::RunName;
use safeswarm_wire::messages::{Command, Sensing, TruthEntry, TruthHeader};
use safeswarm_wire::naming::create_node;
use safeswarm_wire::services::{self, Access, ServiceError};

use crate::BridgeError;

/// A new node of the run named `name`.
///
/// # Errors
/// iceoryx2 or the run's directory fails.
pub fn node(run: &RunName, name: &str) -> Result<Node<ipc::Service>, BridgeError> {
    let config = run.config().map_err(|e| BridgeError::Ipc(e.to_string()))?;
    let n = name.try_into().map_err(|e| BridgeError::Ipc(format!("node name {name}: {e:?}")))?;
    create_node(run, &config, &n).map_err(|e| BridgeError::Ipc(e.to_string()))
}

fn port<E: std::fmt::Debug>(what: String) -> impl FnOnce(E) -> BridgeError {
    move |e| BridgeError::Ipc(format!("{what}: creating a port: {e:?}"))
}

fn svc(e: ServiceError) -> BridgeError {
    BridgeError::Ipc(e.to_string())
}

/// Reading agent i's sensing: what the world (host A) or the agent (host B) reads.
pub struct SensingIn {
    /// The samples.
    pub sub: Subscriber<ipc::Service, Sensing, ()>,
    /// Their wake-ups.
    pub wake: Listener<ipc::Service>,
}

/// Writing agent i's sensing (host B: in the world's place).
pub struct SensingOut {
    /// The samples.
    pub publisher: Publisher<ipc::Service, Sensing, ()>,
    /// Wakes the agent.
    pub wake: Notifier<ipc::Service>,
}

/// Reading agent i's commands (host B: in the world's place).
pub struct CommandIn {
    /// The commands.
    pub sub: Subscriber<ipc::Service, Command, ()>,
    /// Woken by the agent.
    pub done: Listener<ipc::Service>,
}

/// Writing agent i's commands (host A: in the agent's place).
pub struct CommandOut {
    /// The commands.
    pub publisher: Publisher<ipc::Service, Command, ()>,
    /// Wakes the world.
    pub done: Notifier<ipc::Service>,
}

/// Agent i's sensing, read.
///
/// # Errors
/// The services do not exist, or iceoryx2 fails.
pub fn sensing_in(node: &Node<ipc::Service>, run: &RunName, i: usize) -> Result<SensingIn, BridgeError> {
    let s = services::sensing(node, run, i, Access::Open).map_err(svc)?;
    let w = services::event(node, run, &services::sensing_event(i), services::SENSING_LISTENERS, Access::Open)
        .map_err(svc)?;
    Ok(SensingIn {
        sub: s.subscriber_builder().create().map_err(port(format!("sensing/{i}")))?,
        wake: w.listener_builder().create().map_err(port(format!("sensing/{i} event")))?,
    })
}

/// Agent i's sensing, written.
///
/// # Errors
/// The services do not exist, or iceoryx2 fails.
pub fn sensing_out(node: &Node<ipc::Service>, run: &RunName, i: usize) -> Result<SensingOut, BridgeError> {
    let s = services::sensing(node, run, i, Access::Open).map_err(svc)?;
    let w = services::event(node, run, &services::sensing_event(i), services::SENSING_LISTENERS, Access::Open)
        .map_err(svc)?;
    Ok(SensingOut {
        publisher: s.publisher_builder().create().map_err(port(format!("sensing/{i}")))?,
        wake: w.notifier_builder().create().map_err(port(format!("sensing/{i} event")))?,
    })
}

/// Agent i's commands, read.
///
/// # Errors
/// The services do not exist, or iceoryx2 fails.
pub fn command_in(node: &Node<ipc::Service>, run: &RunName, i: usize) -> Result<CommandIn, BridgeError> {
    let c = services::command(node, run, i, Access::Open).map_err(svc)?;
    let d = services::event(node, run, &services::command_event(i), services::COMMAND_LISTENERS, Access::Open)
        .map_err(svc)?;
    Ok(CommandIn {
        sub: c.subscriber_builder().create().map_err(port(format!("command/{i}")))?,
        done: d.listener_builder().create().map_err(port(format!("command/{i} event")))?,
    })
}

/// Agent i's commands, written.
///
/// # Errors
/// The services do not exist, or iceoryx2 fails.
pub fn command_out(node: &Node<ipc::Service>, run: &RunName, i: usize) -> Result<CommandOut, BridgeError> {
    let c = services::command(node, run, i, Access::Open).map_err(svc)?;
    let d = services::event(node, run, &services::command_event(i), services::COMMAND_LISTENERS, Access::Open)
        .map_err(svc)?;
    Ok(CommandOut {
        publisher: c.publisher_builder().create().map_err(port(format!("command/{i}")))?,
        done: d.notifier_builder().create().map_err(port(format!("command/{i} event")))?,
    })
}

/// The truth samples, read (host A: as a monitor does).
pub struct TruthIn {
    /// The samples.
    pub sub: Subscriber<ipc::Service, [TruthEntry], TruthHeader>,
    /// Their wake-ups.
    pub wake: Listener<ipc::Service>,
}

/// The truth samples, written (host B: for its monitors).
pub struct TruthOut {
    /// The samples.
    pub publisher: Publisher<ipc::Service, [TruthEntry], TruthHeader>,
    /// Wakes the monitors.
    pub wake: Notifier<ipc::Service>,
}

/// The truth, read.
///
/// # Errors
/// The services do not exist, or iceoryx2 fails.
pub fn truth_in(node: &Node<ipc::Service>, run: &RunName) -> Result<TruthIn, BridgeError> {
    let t = services::truth(node, run, Access::Open).map_err(svc)?;
    let e = services::event(node, run, services::TRUTH_EVENT, services::TRUTH_LISTENERS, Access::Open).map_err(svc)?;
    Ok(TruthIn {
        sub: t.subscriber_builder().create().map_err(port("truth".into()))?,
        wake: e.listener_builder().create().map_err(port("truth event".into()))?,
    })
}

/// The truth, written with up to `entries` entries a sample.
///
/// # Errors
/// The services do not exist, or iceoryx2 fails.
pub fn truth_out(node: &Node<ipc::Service>, run: &RunName, entries: usize) -> Result<TruthOut, BridgeError> {
    let t = services::truth(node, run, Access::Open).map_err(svc)?;
    let e = services::event(node, run, services::TRUTH_EVENT, services::TRUTH_LISTENERS, Access::Open).map_err(svc)?;
    Ok(TruthOut {
        publisher: t
            .publisher_builder()
            .initial_max_slice_len(entries.max(1))
            .create()
            .map_err(port("truth".into()))?,
        wake: e.notifier_builder().create().map_err(port("truth event".into()))?,
    })
}
