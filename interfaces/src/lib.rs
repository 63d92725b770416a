//! The contract the world, agent and monitor processes share: the scenario
//! schema and its validation, the STATE.json schema, the wire messages, the
//! service names and the capacities.

pub mod capacity;
pub mod scenario;
pub mod state_file;

pub use scenario::{LoadError, Scenario};
