//! The contract the world, agent and monitor processes share: the scenario
//! schema and its validation, the STATE.json schema, the wire messages, the
//! run names, the services and their limits, and the capacities.

pub mod auth;
pub mod capacity;
pub mod clock;
pub mod input_file;
pub mod messages;
pub mod naming;
pub mod output_file;
pub mod rt;
pub mod run_info;
pub mod run_lock;
pub mod scenario;
pub mod services;
pub mod signals;
pub mod state_file;
pub mod stderr;
pub mod stdout;
pub mod user_root;

pub use naming::RunName;
pub use scenario::{LoadError, Scenario};
