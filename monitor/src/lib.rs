//! The monitor: attaches to a run and checks its truth samples with the
//! verifier of `safeswarm_verify` (safety margins and the global certificate,
//! the summary, the recording); the live view and plots.

pub mod attach;
pub mod headless;
pub mod plot;
pub mod tui;
