//! The `agent` and `monitor` programs as modules (their binaries' own
//! files), so that `world` can run its children as itself: the world
//! executable started under the name `agent` or `monitor` (argv[0]) is that
//! program, and a run needs no other binary, wherever cargo put it.
#![forbid(unsafe_code)]

// The world's main refers to `safeswarm::agent` and `safeswarm::monitor`.
extern crate self as safeswarm;

#[path = "bin/agent.rs"]
pub mod agent;
#[path = "bin/monitor.rs"]
pub mod monitor;
/// The `world` program as a library: a user's binary that installs its
/// registry (`safeswarm_scenario::registry`) and then calls
/// [`world::main`] is a world whose scenarios may name the user's kinds,
/// and its own agents and monitors (docs/extending.md).
#[path = "bin/world.rs"]
pub mod world;
