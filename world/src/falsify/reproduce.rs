//! `world falsify --reproduce FILE`: one case from its file, in one mode
//! under one adversary, one delay and one longest silence (exit 3 when
//! unsafe, 0 when safe).

use std::path::PathBuf;

use safeswarm_scenario::Scenario;
use serde::Serialize;

use super::config::{check_delays, check_silences, check_ticks, parse_modes};
use super::judge::FirstViolation;
use super::run::{Setting, run};
use super::{FalsifyError, spec};

/// `--reproduce FILE`: one case from its file.
#[derive(Debug, Clone)]
pub struct Reproduce {
    /// The scenario file.
    pub file: PathBuf,
    /// `--nominal SPEC` (None: `own`).
    pub nominal: Option<String>,
    /// `--delay-ms`: one delay (None: 0).
    pub delay_ms: Option<Vec<f64>>,
    /// `--silence-ms`: one longest silence (None: 0).
    pub silence_ms: Option<Vec<f64>>,
    /// `--safety`: one mode (None: the file's own).
    pub safety: Option<Vec<String>>,
}

/// What `--reproduce` found.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Reproduced {
    /// The file.
    pub file: String,
    /// The mode.
    pub mode: &'static str,
    /// The adversary's SPEC (canonical).
    pub nominal: String,
    /// The delay [ms].
    pub delay_ms: f64,
    /// The longest silence [ms].
    pub silence_ms: f64,
    /// A safety violation or a runaway was seen.
    #[serde(rename = "unsafe")]
    pub unsafe_run: bool,
    /// The first of them.
    pub first_violation: Option<FirstViolation>,
    /// The least distance to an agent or obstacle over r.
    pub min_distance_over_r: Option<f64>,
    /// Every agent within 0.1 m of its goal at the end.
    pub goals_reached: bool,
}

/// Runs one case from its file.
///
/// # Errors
/// The SPEC does not parse, more than one mode, delay or silence is given (all
/// checked before the file is read), the file does not load, or a delay or
/// silence is shorter than half of its tick.
pub fn reproduce(r: &Reproduce) -> Result<Reproduced, FalsifyError> {
    let adversary = spec::parse(r.nominal.as_deref().unwrap_or("own"))?;
    let mode = r.safety.as_ref().map(|names| one("--safety", parse_modes(Some(names))?)).transpose()?;
    let delay_ms = r.delay_ms.as_ref().map(|d| one("--delay-ms", check_delays(d)?)).transpose()?.unwrap_or(0.0);
    let silence = r.silence_ms.as_ref().map(|d| one("--silence-ms", check_silences(d)?)).transpose()?;
    let silence_ms = silence.unwrap_or(0.0);
    let scenario = Scenario::load(&r.file).map_err(FalsifyError::Reproduce)?;
    check_ticks("--delay-ms", &[delay_ms], scenario.dt)?;
    check_ticks("--silence-ms", &[silence_ms], scenario.dt)?;
    let mode = mode.unwrap_or(scenario.system.safety.mode);
    let verdict = run(&scenario, &Setting { mode, safety: true, adversary, delay_ms, silence_ms })?;
    Ok(Reproduced {
        file: r.file.display().to_string(),
        mode: mode.name(),
        nominal: adversary.to_string(),
        delay_ms,
        silence_ms,
        unsafe_run: verdict.is_unsafe(),
        first_violation: verdict.first.clone(),
        min_distance_over_r: verdict.min_distance_over_r,
        goals_reached: verdict.goals_reached,
    })
}

/// The one value of a list `--reproduce` takes one of.
fn one<T: std::fmt::Debug>(flag: &'static str, mut values: Vec<T>) -> Result<T, FalsifyError> {
    if values.len() == 1
        && let Some(v) = values.pop()
    {
        return Ok(v);
    }
    Err(FalsifyError::Usage {
        flag,
        rule: "--reproduce runs one case: give exactly one".into(),
        value: format!("{values:?}"),
    })
}
