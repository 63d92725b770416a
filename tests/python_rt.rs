//! The Python agent's real-time priority (python/safeswarm/realtime.py)
//! is the agents' priority of os/src/rt.rs: a Python agent under `world
//! stress --rt` must rank as the world's own agents do, below the world
//! and host A's bridge.

#[test]
fn the_python_agents_priority_is_the_agents_priority() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/python/safeswarm/realtime.py");
    let text = std::fs::read_to_string(path).expect("python/safeswarm/realtime.py");
    let line = text.lines().find(|l| l.starts_with("AGENT_PRIORITY = ")).expect("an AGENT_PRIORITY line");
    let value: i32 = line["AGENT_PRIORITY = ".len()..].trim().parse().expect("a number");
    assert_eq!(value, safeswarm_os::rt::AGENT_PRIORITY, "{path}: {line}");
    assert!(value < safeswarm_os::rt::BRIDGE_PRIORITY, "an agent ranks below the bridge, which ranks below the world");
}
