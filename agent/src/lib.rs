//! The agent process (SPEC §5): one per agent, spawned by `world run`.

pub mod delay;
pub mod fault;
pub mod runner;

pub use runner::{AgentError, Exit, run};
