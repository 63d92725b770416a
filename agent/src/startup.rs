//! The run's static data (history 1) and the scenario rebuilt from it.

use std::time::{Duration, Instant};

use iceoryx2::node::Node;
use iceoryx2::prelude::ipc;
use safeswarm_os::signals;
use safeswarm_scenario::Scenario;
use safeswarm_wire::RunName;
use safeswarm_wire::messages::RunInfo;
use safeswarm_wire::run_info::scenario_of;
use safeswarm_wire::services::{self, Access};

use crate::error::ConnectError;
use crate::node::POLL;
use safeswarm_wire::world_watch::WorldWatch;

/// How long an agent waits for the world's static data at start while the
/// world is alive (a dead world is noticed within [`POLL`]): 256 agents
/// starting on two CPUs take 3–20 s before the last is served.
pub const STARTUP_TIMEOUT: Duration = Duration::from_secs(30);

/// Reads the run's static data and rebuilds its scenario; the watch on the
/// world process comes back pinned to the world the static data names.
/// Gives up after [`STARTUP_TIMEOUT`], or as soon as (after [`POLL`]) no
/// world process is alive in the run, or on a termination signal.
pub(crate) fn static_data(
    node: &Node<ipc::Service>,
    run: &RunName,
) -> Result<(RunInfo, Scenario, WorldWatch), ConnectError> {
    let start = Instant::now();
    // No scan of the node registry yet: the static data names the world,
    // usually within the first look; only a longer wait looks for it.
    let mut watch = WorldWatch::default();
    let no_world = |why| ConnectError::NoWorld { run: run.to_string(), why, waited: start.elapsed() };
    let mut gone = || {
        if signals::requested().is_some() {
            Some("interrupted while waiting for it")
        } else if start.elapsed() >= STARTUP_TIMEOUT {
            Some("no static data")
        } else if start.elapsed() > POLL && !watch.alive_or_find(node.config()) {
            Some("no world process in the run")
        } else {
            None
        }
    };
    let info_service = loop {
        match services::info(node, run, Access::Open) {
            Ok(s) => break s,
            // Not created yet (the world is starting) or left by a dead world.
            Err(_) => {
                if let Some(why) = gone() {
                    return Err(no_world(why));
                }
                std::thread::sleep(Duration::from_millis(10));
            }
        }
    };
    let subscriber = info_service.subscriber_builder().create()?;
    let info = loop {
        if let Some(s) = subscriber.receive()? {
            break *s.payload();
        }
        // The history arrives when the world next updates its connections;
        // a world that died meanwhile never will.
        if let Some(why) = gone() {
            return Err(no_world(why));
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    let scenario = scenario_of(&info)?;
    watch.pin(node.config(), info.world_pid);
    Ok((info, scenario, watch))
}
