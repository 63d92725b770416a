//! The monitor: attaches to a run and checks its truth samples with the
//! verifier of `safeswarm_verify` (safety margins and the global certificate,
//! the summary, the recording); the live view and plots.

/// `eprintln!` that never panics on a closed or full stderr (see
/// `safeswarm_os::stderr`); it shadows std's in this whole crate.
macro_rules! eprintln {
    ($($arg:tt)*) => {
        safeswarm_os::quiet_eprintln!($($arg)*)
    };
}

pub mod attach;
pub mod headless;
pub mod plot;
pub mod tui;
pub mod web;
