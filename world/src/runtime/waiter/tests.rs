//! The waiter reports which agents woke it and whether the deadline passed.

use std::time::Duration;

use safeswarm_os::clock::now_ns;
use safeswarm_wire::RunName;
use safeswarm_wire::services::{self, Access};

use super::*;

use crate::runtime::ports::Ports;
use safeswarm_host::Namespace;

#[test]
fn a_wake_names_the_agents_that_notified_and_the_timer() {
    let run = RunName::new(&format!("waiter{}", std::process::id())).expect("run name");
    let namespace = Namespace::acquire(&run).expect("namespace");
    let node = namespace.node();
    let ports = Ports::create(node, &run, 3, 3).expect("ports");
    let event = services::event(node, &run, &services::command_event(1), services::COMMAND_LISTENERS, Access::Open)
        .expect("agent 1's command event");
    let agent_1 = event.notifier_builder().create().expect("notifier");
    let timer = DeadlineTimer::new().expect("timer");
    let ws = waitset().expect("waitset");
    let seen = {
        let waiter = Waiter::new(&ws, ports.agents.iter().map(|a| &a.done).collect(), &timer).expect("waiter");
        let idle = waiter.wait(Duration::from_millis(1));
        agent_1.notify().expect("notify");
        let woken = waiter.wait(Duration::from_secs(5));
        // Drained: the same notification does not wake it twice.
        let drained = waiter.wait(Duration::from_millis(1));
        timer.arm(now_ns() + 200_000).expect("arm");
        let mut deadline = waiter.wait(Duration::from_secs(5));
        while !deadline.timer && deadline.agents.is_empty() {
            deadline = waiter.wait(Duration::from_secs(5));
        }
        (idle, woken, drained, deadline)
    };
    drop((agent_1, event, ports));
    assert!(namespace.release(Duration::from_secs(1)).is_empty());
    let (idle, woken, drained, deadline) = seen;
    assert_eq!(idle, Wake::default(), "nothing happened");
    assert_eq!(woken, Wake { agents: vec![1], timer: false, interrupted: false, replies: false });
    assert_eq!(drained, Wake::default(), "the listener was drained");
    assert_eq!(deadline, Wake { agents: vec![], timer: true, interrupted: false, replies: false });
}
