//! Scenario errors: each names the file, the place (field, agent or pair),
//! the rule and the value.

use std::fmt;
use std::path::PathBuf;

/// Most characters of an offending value quoted in a message.
pub const VALUE_CHARS: usize = 160;

/// Most problems listed in one message; the rest are counted.
pub const LISTED_PROBLEMS: usize = 10;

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
    /// A problem at `place` breaking `rule` with `value`; a value longer
    /// than [`VALUE_CHARS`] is cut there (a 10 000-element vector must not
    /// flood the message).
    pub fn new(place: impl Into<String>, rule: impl Into<String>, value: impl fmt::Display) -> Self {
        let mut value = value.to_string();
        if let Some((cut, _)) = value.char_indices().nth(VALUE_CHARS) {
            value.truncate(cut);
            value.push('…');
        }
        Self { place: place.into(), rule: rule.into(), value }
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
    #[error("scenario {}: cannot read the file: {error}", file.display())]
    Read {
        /// The file.
        file: PathBuf,
        /// The I/O error (in the message, so not also a `source()`: a
        /// printed error chain would say it twice).
        error: std::io::Error,
    },
    /// Not valid TOML, or not the schema (unknown field, missing field, wrong type).
    #[error("scenario {}: {message}", file.display())]
    Parse {
        /// The file.
        file: PathBuf,
        /// The parser's message, with line and column.
        message: String,
    },
    /// Required fields are missing (every one of them).
    #[error("scenario {}: {} required field(s) missing: {}", file.display(), fields.len(), quoted(fields))]
    Missing {
        /// The file.
        file: PathBuf,
        /// Their dotted paths (`barrier.kappa`).
        fields: Vec<String>,
    },
    /// Parsed, but some values break the rules.
    #[error("scenario {}: {} problem(s):\n  - {}", file.display(), problems.len(), list(problems, "\n  - "))]
    Invalid {
        /// The file.
        file: PathBuf,
        /// Every broken rule.
        problems: Vec<Problem>,
    },
}

/// The first [`LISTED_PROBLEMS`] problems joined by `sep`, then how many
/// more there are.
pub fn list(problems: &[Problem], sep: &str) -> String {
    let mut items: Vec<String> = problems.iter().take(LISTED_PROBLEMS).map(ToString::to_string).collect();
    if problems.len() > LISTED_PROBLEMS {
        items.push(format!("… and {} more", problems.len() - LISTED_PROBLEMS));
    }
    items.join(sep)
}

/// The first [`LISTED_PROBLEMS`] fields, each in backticks, then how many more.
fn quoted(fields: &[String]) -> String {
    let mut items: Vec<String> = fields.iter().take(LISTED_PROBLEMS).map(|f| format!("`{f}`")).collect();
    if fields.len() > LISTED_PROBLEMS {
        items.push(format!("… and {} more", fields.len() - LISTED_PROBLEMS));
    }
    items.join(", ")
}

/// Most lines of a parser's message kept (heading, gutter, line, caret, rule).
pub const MESSAGE_LINES: usize = 5;

/// Most characters of one line of a parser's message kept.
pub const LINE_CHARS: usize = 120;

/// A parser's message cut to [`MESSAGE_LINES`] lines of at most
/// [`LINE_CHARS`] characters: the echoed source line of a 100 KB line must
/// not become the message.
#[must_use]
pub fn capped(message: &str) -> String {
    cap(message, MESSAGE_LINES, LINE_CHARS)
}

/// `message` cut to `lines` lines of at most about `chars` characters
/// each: a longer line keeps its first and last `chars / 2` (the value is
/// cut, the rule after it stays).
#[must_use]
pub fn cap(message: &str, lines: usize, chars: usize) -> String {
    let cut = |l: &str| {
        let n = l.chars().count();
        if n <= chars {
            return l.to_owned();
        }
        let head: String = l.chars().take(chars / 2).collect();
        let tail: String = l.chars().skip(n - chars / 2).collect();
        format!("{head}…{tail}")
    };
    message.lines().take(lines).map(cut).collect::<Vec<_>>().join("\n")
}

/// A number as written by people: `0.5`, `1e308` (not 309 digits), `1e-9`.
#[must_use]
pub fn short_number(v: f64) -> String {
    let tiny_or_huge = v != 0.0 && v.is_finite() && !(1e-4..1e15).contains(&v.abs());
    if tiny_or_huge { format!("{v:e}") } else { v.to_string() }
}
