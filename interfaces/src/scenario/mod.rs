//! Scenario files (TOML): the raw schema ([`file`]), the checked
//! [`Scenario`] built from it ([`resolve`]), the placement generator
//! ([`placement`]) and the errors ([`error`]).
//!
//! Parse, then validate once: nothing opens IPC before [`Scenario::load`]
//! has succeeded.

pub mod error;
pub mod file;
pub mod hash;
pub mod placement;
pub mod required;
pub mod resolve;
mod resolver;

pub use error::{LoadError, Problem};
pub use file::Fallback;
pub use resolve::{Leader, Scenario};

#[cfg(test)]
mod hash_tests;
#[cfg(test)]
mod tests;
