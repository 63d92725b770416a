//! The monitor: safety margins and the global certificate from ground truth,
//! with the same `control` functions the agents use; the summary and the
//! recording; the live view and plots.

/// `eprintln!` that never panics on a closed or full stderr (see
/// `safeswarm_interfaces::stderr`); it shadows std's in this whole crate.
macro_rules! eprintln {
    ($($arg:tt)*) => {
        safeswarm_interfaces::quiet_eprintln!($($arg)*)
    };
}

pub mod attach;
pub mod headless;
pub mod plot;
pub mod record;
pub mod summary;
pub mod tui;
pub mod verify;

pub use summary::Summary;
pub use verify::{Frame, TickRecord, Verifier};
