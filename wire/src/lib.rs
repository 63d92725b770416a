//! The contract the world, agent, monitor and bridge processes share over
//! iceoryx2: the wire messages, the run names and their namespaces' nodes,
//! the services and their limits, the agents' keys, the run's static data,
//! the futex wake segment, iceoryx2's management segment made owner-only,
//! and the one exit-code rule. The pure schemas (the scenario, STATE.json,
//! the capacities) live in `safeswarm-scenario`; the OS layer in `safeswarm-os`.

pub mod auth;
pub mod exit;
pub mod futex;
pub mod global_mgmt;
mod mac_bytes;
pub mod messages;
pub mod naming;
pub mod plain;
pub mod remote;
pub mod run_info;
pub mod services;
pub mod wake;
pub mod world_watch;

pub use naming::RunName;
