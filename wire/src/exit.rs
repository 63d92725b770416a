//! The one exit-code rule of every safeswarm program (the README's table):
//! each program's top-level error says its own code through [`HasExitCode`],
//! and `main` returns it; no program inspects an error's type to choose.

/// Exit 0: the run was clean (and, for `world check`, κ passes).
pub const CLEAN: u8 = 0;
/// Exit 1: a runtime failure (iceoryx2, a child, a file that cannot be
/// written; for a monitor also "the world died before ending the run").
pub const RUNTIME: u8 = 1;
/// Exit 2: bad input: the command line, a scenario or state file, or a run
/// name already in use by a live world.
pub const USAGE: u8 = 2;
/// Exit 3: a safety or certificate violation (or a runaway) was observed;
/// for `world check`, κ fails somewhere in the region.
pub const VIOLATED: u8 = 3;
/// Exit 4: the run finished degraded (an agent died, hung or lied).
pub const DEGRADED: u8 = 4;

/// An error that knows its program's exit code.
pub trait HasExitCode {
    /// [`USAGE`] for bad input, [`RUNTIME`] otherwise.
    fn exit_code(&self) -> u8;
}

impl HasExitCode for safeswarm_scenario::LoadError {
    fn exit_code(&self) -> u8 {
        USAGE
    }
}

impl HasExitCode for safeswarm_scenario::state_file::StateFileError {
    fn exit_code(&self) -> u8 {
        USAGE
    }
}

impl HasExitCode for crate::naming::RunNameError {
    fn exit_code(&self) -> u8 {
        USAGE
    }
}

impl HasExitCode for safeswarm_os::stdout::StdoutClosed {
    fn exit_code(&self) -> u8 {
        RUNTIME
    }
}

impl HasExitCode for safeswarm_os::user_root::RootError {
    fn exit_code(&self) -> u8 {
        USAGE
    }
}

impl HasExitCode for crate::naming::NodeError {
    /// A run directory that cannot be used, or a file of another user:
    /// bad input; iceoryx2 failing, or its management segment not made
    /// owner-only: a runtime failure.
    fn exit_code(&self) -> u8 {
        match self {
            crate::naming::NodeError::Ipc(_) | crate::naming::NodeError::Segment(_) => RUNTIME,
            crate::naming::NodeError::Root(_) | crate::naming::NodeError::Foreign { .. } => USAGE,
        }
    }
}

impl HasExitCode for crate::run_info::RunInfoError {
    /// The world's scenario path that does not fit the static data, or a
    /// scenario that does not load: bad input; corrupt or changed static
    /// data seen by another process: a runtime failure.
    fn exit_code(&self) -> u8 {
        use crate::run_info::RunInfoError;
        match self {
            RunInfoError::Path(_) | RunInfoError::Load(_) => USAGE,
            RunInfoError::Corrupt(_) | RunInfoError::HashMismatch { .. } => RUNTIME,
        }
    }
}
