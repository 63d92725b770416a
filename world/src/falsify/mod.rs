//! `world falsify`: search for unsafe runs (docs/falsify.md). Scenarios
//! are generated from documented ranges ([`generate`]) as scenario text
//! ([`scene`]); each case pairs one with an adversarial nominal controller
//! ([`adversary`], named by a SPEC, [`spec`]), a delay with jitter and
//! silences ([`silence`]); the case runs in process in every requested
//! safety mode through the world's tick loop ([`source`], [`run`]) and is
//! judged from the verifier's summary ([`judge`]); unsafe runs are shrunk
//! ([`shrink`]) to small files ([`write`]) that `--reproduce` runs again
//! ([`reproduce`]), and the counts reported ([`report`]). The whole
//! campaign ([`campaign`], set up by [`config`]) is deterministic in
//! `--seed`, whatever the thread count; its draws are hashes ([`draw`]).

pub mod adversary;
pub mod campaign;
pub mod config;
pub mod draw;
pub mod generate;
pub mod judge;
pub mod report;
pub mod reproduce;
pub mod run;
pub mod scene;
pub mod shrink;
pub mod silence;
pub mod source;
pub mod spec;
pub mod write;

use std::path::PathBuf;

use safeswarm_control::sampled::SafetyMode;
use safeswarm_scenario::LoadError;
use safeswarm_wire::exit::{self, HasExitCode};

pub use campaign::falsify;
pub use config::{Config, Request};
pub use report::{Report, table};
pub use reproduce::{Reproduce, Reproduced, reproduce};

use crate::parallel::ThreadsError;

/// The safety modes a campaign runs when `--safety` is not given, in
/// order: every mode [`SafetyMode`] knows (its own list,
/// [`SafetyMode::ALL`], so a new mode is falsified without a change here).
pub const MODES: &[SafetyMode] = &SafetyMode::ALL;

/// Why `world falsify` could not do what it was asked.
#[derive(Debug, thiserror::Error)]
pub enum FalsifyError {
    /// A flag's value breaks its rule.
    #[error("{flag}: {rule} (got {value})")]
    Usage {
        /// The flag.
        flag: &'static str,
        /// The rule.
        rule: String,
        /// The value given.
        value: String,
    },
    /// A `--nominal` SPEC does not parse.
    #[error(transparent)]
    Spec(#[from] spec::SpecError),
    /// The `--reproduce` file does not load.
    #[error("--reproduce: {0}")]
    Reproduce(LoadError),
    /// The worker threads could not be started.
    #[error("starting the worker threads: {0}")]
    Threads(ThreadsError),
    /// The generator made a scenario that does not validate (a bug).
    #[error("the generator made an invalid scenario for case {case} (a bug in world/src/falsify): {source}")]
    Generator {
        /// The case.
        case: usize,
        /// The scenario's problems.
        source: LoadError,
    },
    /// A counterexample could not be written.
    #[error("writing the counterexample {}: {source}", path.display())]
    Write {
        /// The file or folder.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// A run failed.
    #[error(transparent)]
    Run(#[from] source::SourceError),
}

impl HasExitCode for FalsifyError {
    fn exit_code(&self) -> u8 {
        match self {
            FalsifyError::Usage { .. } | FalsifyError::Spec(_) | FalsifyError::Reproduce(_) => exit::USAGE,
            FalsifyError::Threads(_)
            | FalsifyError::Generator { .. }
            | FalsifyError::Write { .. }
            | FalsifyError::Run(_) => exit::RUNTIME,
        }
    }
}
