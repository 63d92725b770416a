//! The `agent` and `monitor` programs as modules (their binaries' own
//! files), so that `world` can run its children as itself: the world
//! executable started under the name `agent` or `monitor` (argv[0]) is that
//! program, and a run needs no other binary, wherever cargo put it.

#[path = "bin/agent.rs"]
pub mod agent;
#[path = "bin/monitor.rs"]
pub mod monitor;
