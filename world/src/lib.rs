//! The world: it owns the truth (every agent's state, the obstacles, the
//! leader), integrates it, runs the sensing service, launches a run and
//! evaluates it.

/// `eprintln!` that never panics on a closed or full stderr (see
/// `safeswarm_os::stderr`); it shadows std's in this whole crate.
macro_rules! eprintln {
    ($($arg:tt)*) => {
        safeswarm_os::quiet_eprintln!($($arg)*)
    };
}

pub mod check;
pub mod drive;
pub mod dt_bound;
pub mod eval;
pub mod fallback;
pub mod falsify;
pub mod guarantee;
pub mod guard_stage;
pub mod inprocess;
pub mod judging;
pub mod outcome;
pub mod parallel;
pub mod replay;
pub mod runtime;
pub mod sampled_stage;
pub mod stress;
pub mod sweep;
pub mod truth;

pub use outcome::Outcome;
