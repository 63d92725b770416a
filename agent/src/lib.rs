//! The agent process (docs/runtime.md §1): one per agent, spawned by `world run`.

/// `eprintln!` that never panics on a closed or full stderr (see
/// `safeswarm_interfaces::stderr`); it shadows std's in this whole crate.
macro_rules! eprintln {
    ($($arg:tt)*) => {
        safeswarm_interfaces::quiet_eprintln!($($arg)*)
    };
}

pub mod delay;
pub mod fault;
pub mod runner;

pub use runner::{AgentError, Exit, run};
