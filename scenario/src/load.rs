//! Reading a scenario file into a checked [`Scenario`]: the text, its raw
//! schema (TOML syntax, unknown, missing and mistyped fields), then every
//! rule of `resolver.rs`. Parse, then validate once.

use std::path::Path;

use crate::capacity::MAX_AGENTS_IN_PROCESS;
use crate::error::{LoadError, Problem};
use crate::file::*;
use crate::scenario::Scenario;

impl Scenario {
    /// Reads, parses and validates a scenario file.
    pub fn load(path: &Path) -> Result<Self, LoadError> {
        Self::from_toml(path, &read(path)?)
    }

    /// Parses and validates scenario text; `path` names it in errors.
    pub fn from_toml(path: &Path, text: &str) -> Result<Self, LoadError> {
        validate(path, &parse(path, text)?)
    }

    /// Reads a scenario file and scales its generated placement to `count`
    /// agents (`world stress --agents N`): a circle keeps its spacing (the
    /// radius grows when needed), a random box keeps its density (the extent
    /// grows with the n-th root of the ratio). The result is validated like
    /// any file, so a scaling that leaves the safe set is an error.
    ///
    /// # Errors
    /// The file does not load, has explicit `[[agents]]`, or the scaled
    /// scenario is invalid.
    pub fn load_scaled(path: &Path, count: usize) -> Result<Self, LoadError> {
        let mut raw = parse(path, &read(path)?)?;
        let invalid = |rule: &str| LoadError::Invalid {
            file: path.to_path_buf(),
            problems: vec![Problem::new("--agents", rule, count)],
        };
        if count == 0 || count > MAX_AGENTS_IN_PROCESS {
            return Err(invalid(&format!(
                "must be in 1..={MAX_AGENTS_IN_PROCESS} (the in-process limit, set by memory)"
            )));
        }
        match raw.placement.as_mut() {
            Some(PlacementFile::Circle(_)) if count % 2 == 1 => {
                return Err(invalid("must be even for a circle placement (each agent swaps with its antipode)"));
            }
            Some(PlacementFile::Circle(CircleFile { count: c, radius, .. })) => {
                let spacing = 2.0 * *radius * (std::f64::consts::PI / (*c).max(2) as f64).sin();
                let needed = spacing / (2.0 * (std::f64::consts::PI / count.max(2) as f64).sin());
                *radius = radius.max(needed);
                *c = count;
            }
            Some(PlacementFile::Random(RandomFile { count: c, extent, .. })) => {
                let ratio = count as f64 / (*c).max(1) as f64;
                *extent *= ratio.max(1.0).powf(1.0 / raw.dim.max(1) as f64);
                *c = count;
            }
            None => return Err(invalid("scales only a generated [placement], not explicit [[agents]]")),
        }
        validate(path, &raw)
    }
}

/// The field of `path` that gives its agent count, for a message about
/// it: `placement.count` when the file generates its agents, `agents`
/// otherwise (also when the file cannot be read again: the count is then
/// the explicit list's or unknown).
#[must_use]
pub fn agents_field(path: &Path) -> &'static str {
    match read(path).ok().and_then(|text| parse(path, &text).ok()) {
        Some(ScenarioFile { placement: Some(_), .. }) => "placement.count",
        _ => "agents",
    }
}

fn read(path: &Path) -> Result<String, LoadError> {
    crate::input_file::read_text(path).map_err(|error| LoadError::Read { file: path.to_path_buf(), error })
}

/// The raw schema: TOML syntax, unknown, missing and mistyped fields.
fn parse(path: &Path, text: &str) -> Result<ScenarioFile, LoadError> {
    let message = |m: String| LoadError::Parse { file: path.to_path_buf(), message: m };
    if text.trim().is_empty() {
        return Err(message("the file is empty".into()));
    }
    toml::from_str(text).map_err(|e| {
        let text_of_error = e.to_string();
        if let Some(fields) = all_missing(text, &text_of_error) {
            return LoadError::Missing { file: path.to_path_buf(), fields };
        }
        message(crate::error::capped(text_of_error.trim_end()))
    })
}

/// Every missing required field, when serde's error is a missing field
/// that the lists of [`crate::required`] know.
fn all_missing(text: &str, error: &str) -> Option<Vec<String>> {
    let name = error.split("missing field `").nth(1)?.split('`').next()?;
    let fields = crate::required::missing(&toml::from_str::<toml::Table>(text).ok()?);
    fields.iter().any(|f| f.rsplit('.').next() == Some(name)).then_some(fields)
}

fn validate(path: &Path, raw: &ScenarioFile) -> Result<Scenario, LoadError> {
    crate::resolver::resolve(path, raw).map_err(|problems| LoadError::Invalid { file: path.to_path_buf(), problems })
}
