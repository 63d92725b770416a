//! The world's side of every service of a run.

use iceoryx2::node::Node;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::ipc;
use safeswarm_wire::RunName;
use safeswarm_wire::messages::{Command, RunInfo, Sensing, TruthEntry, TruthHeader};
use safeswarm_wire::services::{self, Access, ServiceError, ServiceFailure};

/// Agent i's ports on the world's side.
#[derive(Debug)]
pub struct AgentPorts {
    /// Sensing samples to the agent.
    pub sensing: Publisher<ipc::Service, Sensing, ()>,
    /// Wakes the agent.
    pub wake: Notifier<ipc::Service>,
    /// Commands from the agent.
    pub command: Subscriber<ipc::Service, Command, ()>,
    /// Woken by the agent.
    pub done: Listener<ipc::Service>,
}

/// Every port of the world.
#[derive(Debug)]
pub struct Ports {
    /// The run's static data (history 1).
    pub info: Publisher<ipc::Service, RunInfo, ()>,
    /// Per agent.
    pub agents: Vec<AgentPorts>,
    /// Truth samples to monitors.
    pub truth: Publisher<ipc::Service, [TruthEntry], TruthHeader>,
    /// Wakes the monitors.
    pub truth_wake: Notifier<ipc::Service>,
    /// The truth service (how many monitors subscribe).
    pub truth_service: services::TruthService,
}

fn port<E: Into<ServiceFailure>>(what: String) -> impl FnOnce(E) -> ServiceError {
    move |e| ServiceError { service: what, failure: e.into() }
}

impl Ports {
    /// Creates every service of the run with `n` agents and `entries` truth
    /// entries, and the world's ports on them.
    ///
    /// # Errors
    /// A service exists already (`exists`) or iceoryx2 fails.
    pub fn create(node: &Node<ipc::Service>, run: &RunName, n: usize, entries: usize) -> Result<Self, ServiceError> {
        let info_service = services::info(node, run, Access::Create)?;
        let info = info_service.publisher_builder().create().map_err(port(run.service("info")))?;
        let mut agents = Vec::with_capacity(n);
        for i in 0..n {
            let s = services::sensing(node, run, i, Access::Create)?;
            let c = services::command(node, run, i, Access::Create)?;
            let w =
                services::event(node, run, &services::sensing_event(i), services::SENSING_LISTENERS, Access::Create)?;
            let d =
                services::event(node, run, &services::command_event(i), services::COMMAND_LISTENERS, Access::Create)?;
            agents.push(AgentPorts {
                sensing: s.publisher_builder().create().map_err(port(run.service(&format!("sensing/{i}"))))?,
                wake: w.notifier_builder().create().map_err(port(run.service(&format!("sensing/{i} event"))))?,
                command: c.subscriber_builder().create().map_err(port(run.service(&format!("command/{i}"))))?,
                done: d.listener_builder().create().map_err(port(run.service(&format!("command/{i} event"))))?,
            });
        }
        let t = services::truth(node, run, Access::Create)?;
        let truth =
            t.publisher_builder().initial_max_slice_len(entries.max(1)).create().map_err(port(run.service("truth")))?;
        let te = services::event(node, run, services::TRUTH_EVENT, services::TRUTH_LISTENERS, Access::Create)?;
        let truth_wake = te.notifier_builder().create().map_err(port(run.service("truth event")))?;
        Ok(Self { info, agents, truth, truth_wake, truth_service: t })
    }
}

#[cfg(test)]
mod tests {
    use std::time::Duration;

    use safeswarm_wire::services::{self, Access};

    use super::*;
    use safeswarm_host::Namespace;

    #[test]
    fn no_other_process_can_publish_sensing_or_read_commands() {
        // The world holds the one sensing publisher and the one command
        // subscriber an agent's services allow: an impostor can neither
        // feed an agent fake sensing nor read the sealed commands.
        let run = RunName::new(&format!("ports{}", std::process::id())).expect("run name");
        let namespace = Namespace::acquire(&run).expect("namespace");
        let node = namespace.node();
        let ports = Ports::create(node, &run, 2, 2).expect("ports");
        let sensing = services::sensing(node, &run, 1, Access::Open).expect("open sensing");
        let second_publisher = sensing.publisher_builder().create();
        let command = services::command(node, &run, 1, Access::Open).expect("open command");
        let second_reader = command.subscriber_builder().create();
        let refused = (second_publisher.is_err(), second_reader.is_err());
        drop((second_publisher, second_reader, sensing, command, ports));
        // Released before any assertion, so a failure leaves no files.
        assert!(namespace.release(Duration::from_secs(1)).is_empty());
        assert!(refused.0, "a second sensing publisher was created");
        assert!(refused.1, "a second command subscriber was created");
    }
}
