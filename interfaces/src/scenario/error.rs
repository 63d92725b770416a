//! Scenario errors: each names the file, the place (field, agent or pair),
//! the rule and the value.

use std::fmt;
use std::path::PathBuf;

/// One broken rule.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Problem {
    /// Where: a field path (`barrier.r0`), an agent (`agents[3]`) or a pair.
    pub place: String,
    /// The rule it breaks.
    pub rule: String,
    /// The offending value(s).
    pub value: String,
}

impl Problem {
    /// A problem at `place` breaking `rule` with `value`.
    pub fn new(place: impl Into<String>, rule: impl Into<String>, value: impl fmt::Display) -> Self {
        Self { place: place.into(), rule: rule.into(), value: value.to_string() }
    }
}

impl fmt::Display for Problem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {} (got {})", self.place, self.rule, self.value)
    }
}

/// Why a scenario could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum LoadError {
    /// The file could not be read.
    #[error("scenario {}: cannot read the file: {source}", file.display())]
    Read {
        /// The file.
        file: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// Not valid TOML, or not the schema (unknown field, missing field, wrong type).
    #[error("scenario {}: {message}", file.display())]
    Parse {
        /// The file.
        file: PathBuf,
        /// The parser's message, with line and column.
        message: String,
    },
    /// Parsed, but some values break the rules.
    #[error("scenario {}: {} problem(s):\n{}", file.display(), problems.len(), list(problems))]
    Invalid {
        /// The file.
        file: PathBuf,
        /// Every broken rule.
        problems: Vec<Problem>,
    },
}

fn list(problems: &[Problem]) -> String {
    problems.iter().map(|p| format!("  - {p}")).collect::<Vec<_>>().join("\n")
}
