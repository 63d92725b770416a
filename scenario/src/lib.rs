//! The pure schemas of safeswarm and their validation: scenario files
//! (TOML), STATE.json snapshots, the capacities a scenario must fit, and
//! the safe reading of a user-named input file. No IPC, no clock, no
//! real-time calls: the wire and the services are in `safeswarm-wire`.
//!
//! Scenario files: the raw schema ([`file`]), the checked [`Scenario`]
//! built from it ([`scenario`], read by `load` and checked by `resolver`
//! with the field checks of [`checks`]), the placement generator ([`placement`]),
//! the hash every message carries ([`hash`]) and the errors ([`error`]).
//! Parse, then validate once: nothing opens IPC before [`Scenario::load`]
//! has succeeded.
#![forbid(unsafe_code)]

pub mod capacity;
pub mod checks;
pub mod error;
pub mod file;
pub mod hash;
pub mod input_file;
mod load;
pub mod placement;
pub mod program;
pub mod registry;
pub mod required;
mod resolver;
pub mod scenario;
pub mod state_file;

pub use error::{LoadError, Problem};
pub use file::Fallback;
pub use load::agents_field;
pub use scenario::{Leader, Scenario};
pub use state_file::{Snapshot, StateFileError};

#[cfg(test)]
mod hash_tests;
#[cfg(test)]
mod registry_tests;
#[cfg(test)]
mod tests;
