//! The contract the world, agent and monitor processes share over iceoryx2:
//! the wire messages, the run names, the services and their limits, the
//! agents' keys, signals, real-time scheduling and idle CPUs. The pure schemas (the
//! scenario, STATE.json, the capacities) live in `safeswarm-scenario` and
//! are re-exported here under their old paths.

pub mod auth;
pub mod clock;
pub mod exit;
pub mod futex;
pub mod global_mgmt;
pub mod idle;
pub mod messages;
pub mod naming;
pub mod output_file;
pub mod readable;
pub mod remote;
pub mod rt;
pub mod run_info;
pub mod run_lock;
pub mod services;
pub mod signals;
pub mod stderr;
pub mod stdout;
pub mod user_root;
pub mod wake;

pub use safeswarm_scenario::{capacity, input_file, state_file};

/// The scenario schema and its validation (from `safeswarm-scenario`).
pub mod scenario {
    pub use safeswarm_scenario::{
        Fallback, Leader, LoadError, Problem, Scenario, error, file, hash, placement, program, registry, required,
        resolve,
    };
}

pub use naming::RunName;
pub use scenario::{LoadError, Scenario};
