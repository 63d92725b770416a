//! The world: it owns the truth (every agent's state, the obstacles, the
//! leader), integrates it, runs the sensing service, launches a run and
//! evaluates it.

pub mod check;
pub mod eval;
pub mod fallback;
pub mod inprocess;
pub mod outcome;
pub mod runtime;
pub mod stress;
pub mod truth;

pub use outcome::Outcome;
