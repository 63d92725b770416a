//! How a run ended, and its exit code (SPEC §6).

use std::process::ExitCode;

/// The end of a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    /// Exit 0: finished, nothing violated.
    Clean,
    /// Exit 3: a safety or certificate violation was observed.
    Violated,
    /// Exit 4: finished degraded (an agent died, hung or sent invalid data).
    Degraded,
}

impl Outcome {
    /// The documented exit code.
    #[must_use]
    pub fn code(self) -> u8 {
        match self {
            Outcome::Clean => 0,
            Outcome::Violated => 3,
            Outcome::Degraded => 4,
        }
    }
}

impl From<Outcome> for ExitCode {
    fn from(o: Outcome) -> Self {
        ExitCode::from(o.code())
    }
}

/// Exit code of a runtime failure.
pub const EXIT_RUNTIME: u8 = 1;
/// Exit code of a bad command line or scenario.
pub const EXIT_USAGE: u8 = 2;
