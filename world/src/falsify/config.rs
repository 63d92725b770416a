//! A campaign's settings: as given on the command line ([`Request`]) and
//! checked ([`Config`]), every default and bound a named constant.

use std::path::PathBuf;

use safeswarm_control::sampled::SafetyMode;

use super::source::ticks_of_ms;
use super::{FalsifyError, MODES};
use crate::parallel::{MAX_THREADS, thread_count};

/// Default number of cases (`--runs`, 50).
pub const DEFAULT_RUNS: usize = 50;
/// Most cases of a campaign (100 000).
pub const MAX_RUNS: usize = 100_000;
/// Default seed (`--seed`, 1).
pub const DEFAULT_SEED: u64 = 1;
/// Default delays [ms] (`--delay-ms`, 0, 5, 20, 100).
pub const DEFAULT_DELAYS_MS: [f64; 4] = [0.0, 5.0, 20.0, 100.0];
/// Longest delay [ms] (10 000).
pub const MAX_DELAY_MS: f64 = 10_000.0;
/// Default longest silences [ms] (`--silence-ms`, 0 and 100: half the
/// cases with every agent answering every tick, half with silences of up to
/// 100 ms, docs/falsify.md §3).
pub const DEFAULT_SILENCES_MS: [f64; 2] = [0.0, 100.0];
/// Longest silence [ms] (10 000).
pub const MAX_SILENCE_MS: f64 = 10_000.0;
/// Default duration of a run [s] (`--duration`, 10).
pub const DEFAULT_DURATION: f64 = 10.0;
/// Longest duration of a run [s] (3600).
pub const MAX_DURATION: f64 = 3600.0;
/// Default folder of the counterexamples (`--out`, `runs/falsify`).
pub const DEFAULT_OUT: &str = "runs/falsify";
/// A campaign's settings as given (the command line's raw layer).
#[derive(Debug, Clone)]
pub struct Request {
    /// `--runs`: cases.
    pub runs: usize,
    /// `--seed`.
    pub seed: u64,
    /// `--safety` (None: [`super::MODES`]).
    pub safety: Option<Vec<String>>,
    /// `--delay-ms` (None: [`DEFAULT_DELAYS_MS`]).
    pub delays_ms: Option<Vec<f64>>,
    /// `--silence-ms` (None: [`DEFAULT_SILENCES_MS`]).
    pub silences_ms: Option<Vec<f64>>,
    /// `--threads` (None: every core).
    pub threads: Option<usize>,
    /// `--out`.
    pub out: PathBuf,
    /// `--duration` [s].
    pub duration: f64,
    /// Draw a progress bar on stderr.
    pub progress: bool,
}

/// A checked campaign.
#[derive(Debug, Clone)]
pub struct Config {
    /// Cases.
    pub runs: usize,
    /// The seed of every draw.
    pub seed: u64,
    /// The modes, each once.
    pub modes: Vec<SafetyMode>,
    /// The delays [ms], each once.
    pub delays_ms: Vec<f64>,
    /// The longest silences [ms], each once.
    pub silences_ms: Vec<f64>,
    /// Worker threads.
    pub threads: usize,
    /// Where the counterexamples go.
    pub out: PathBuf,
    /// Each run's duration [s].
    pub duration: f64,
    /// Draw a progress bar on stderr.
    pub progress: bool,
}

impl Config {
    /// Checks a request: every value within its rule.
    ///
    /// # Errors
    /// A value out of range, named by its flag.
    pub fn check(r: Request) -> Result<Config, FalsifyError> {
        let usage = |flag, rule: &str, value: String| FalsifyError::Usage { flag, rule: rule.into(), value };
        if !(1..=MAX_RUNS).contains(&r.runs) {
            return Err(usage("--runs", &format!("must be in [1, {MAX_RUNS}]"), r.runs.to_string()));
        }
        check_duration(r.duration)?;
        let threads = thread_count(r.threads).map_err(|_| {
            let value = r.threads.map_or_else(String::new, |t| t.to_string());
            usage("--threads", &format!("must be in [1, {MAX_THREADS}]"), value)
        })?;
        let delays_ms = check_delays(r.delays_ms.as_deref().unwrap_or(&DEFAULT_DELAYS_MS))?;
        let silences_ms = check_silences(r.silences_ms.as_deref().unwrap_or(&DEFAULT_SILENCES_MS))?;
        check_ticks("--delay-ms", &delays_ms, super::scene::DT)?;
        check_ticks("--silence-ms", &silences_ms, super::scene::DT)?;
        Ok(Config {
            runs: r.runs,
            seed: r.seed,
            modes: parse_modes(r.safety.as_deref())?,
            delays_ms,
            silences_ms,
            threads,
            out: r.out,
            duration: r.duration,
            progress: r.progress,
        })
    }
}

/// `--duration` finite, > 0 and at most [`MAX_DURATION`].
fn check_duration(d: f64) -> Result<(), FalsifyError> {
    if d > 0.0 && d <= MAX_DURATION {
        return Ok(());
    }
    Err(FalsifyError::Usage {
        flag: "--duration",
        rule: format!("must be a number of seconds in (0, {MAX_DURATION}]"),
        value: d.to_string(),
    })
}

/// The modes of `--safety` (default [`MODES`]), each once, in order.
///
/// # Errors
/// A name that is not a safety mode, or an empty list.
pub fn parse_modes(names: Option<&[String]>) -> Result<Vec<SafetyMode>, FalsifyError> {
    let Some(names) = names else { return Ok(MODES.to_vec()) };
    let mut modes = Vec::new();
    for name in names {
        let mode = SafetyMode::parse(name).ok_or_else(|| {
            let known: Vec<&str> = MODES.iter().map(|m| m.name()).collect();
            FalsifyError::Usage {
                flag: "--safety",
                rule: format!("must name safety modes (one or more of {}, comma-separated)", known.join(", ")),
                value: format!("`{name}`"),
            }
        })?;
        if !modes.contains(&mode) {
            modes.push(mode);
        }
    }
    if modes.is_empty() {
        return Err(FalsifyError::Usage { flag: "--safety", rule: "must name a mode".into(), value: "none".into() });
    }
    Ok(modes)
}

/// The delays of `--delay-ms` [ms], each once, in order: finite, in
/// [0, [`MAX_DELAY_MS`]].
///
/// # Errors
/// A delay out of range, or an empty list.
pub fn check_delays(delays: &[f64]) -> Result<Vec<f64>, FalsifyError> {
    check_ms(("--delay-ms", "delay"), delays, MAX_DELAY_MS)
}

/// The longest silences of `--silence-ms` [ms], each once, in order:
/// finite, in [0, [`MAX_SILENCE_MS`]].
///
/// # Errors
/// A silence out of range, or an empty list.
pub fn check_silences(silences: &[f64]) -> Result<Vec<f64>, FalsifyError> {
    check_ms(("--silence-ms", "silence"), silences, MAX_SILENCE_MS)
}

/// A nonzero delay or silence of `flag` [ms] must last at least half a
/// tick of `dt` [s]: it is taken as [`ticks_of_ms`] ticks, and a shorter
/// one would be none under its own name.
///
/// # Errors
/// The first such value.
pub fn check_ticks(flag: &'static str, values: &[f64], dt: f64) -> Result<(), FalsifyError> {
    match values.iter().find(|&&v| v > 0.0 && ticks_of_ms(v, dt) == 0) {
        Some(v) => Err(FalsifyError::Usage {
            flag,
            rule: format!("a nonzero value must be at least half a tick ({} ms at dt = {dt} s)", 500.0 * dt),
            value: v.to_string(),
        }),
        None => Ok(()),
    }
}

/// A list of milliseconds of `flag` (a `what` each), each once, in order:
/// finite, in [0, `max`].
fn check_ms((flag, what): (&'static str, &str), values: &[f64], max: f64) -> Result<Vec<f64>, FalsifyError> {
    let mut out: Vec<f64> = Vec::new();
    for &d in values {
        if !(0.0..=max).contains(&d) {
            let rule = format!("every {what} must be a number of milliseconds in [0, {max}]");
            return Err(FalsifyError::Usage { flag, rule, value: d.to_string() });
        }
        if !out.contains(&d) {
            out.push(d);
        }
    }
    if out.is_empty() {
        return Err(FalsifyError::Usage { flag, rule: format!("must give a {what}"), value: "none".into() });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use safeswarm_wire::exit::{self, HasExitCode};

    use super::*;

    #[test]
    fn the_default_is_every_mode_and_a_named_mode_is_taken_once() {
        assert_eq!(parse_modes(None).ok(), Some(MODES.to_vec()));
        let names: Vec<String> = ["sampled", "paper", "sampled"].map(String::from).to_vec();
        assert_eq!(parse_modes(Some(&names)).ok(), Some(vec![SafetyMode::Sampled, SafetyMode::Paper]));
    }

    #[test]
    fn a_bad_mode_or_delay_names_its_flag() {
        let bad = parse_modes(Some(&["paper".into(), "fast".into()])).map(|_| ()).unwrap_err();
        assert!(bad.to_string().starts_with("--safety: must name safety modes"), "{bad}");
        assert_eq!(bad.exit_code(), exit::USAGE);
        for d in [-1.0, f64::NAN, 1e9] {
            let e = check_delays(&[0.0, d]).map(|_| ()).unwrap_err();
            assert!(e.to_string().starts_with("--delay-ms: "), "{e}");
        }
        assert_eq!(check_delays(&[5.0, 0.0, 5.0]).ok(), Some(vec![5.0, 0.0]));
        for d in [-1.0, f64::NAN, 2e4] {
            let e = check_silences(&[d]).map(|_| ()).unwrap_err();
            assert!(e.to_string().starts_with("--silence-ms: every silence must be"), "{e}");
        }
        let short = check_ticks("--silence-ms", &[0.0, 0.4, 100.0], 0.001).unwrap_err();
        assert_eq!(
            short.to_string(),
            "--silence-ms: a nonzero value must be at least half a tick (0.5 ms at dt = 0.001 s) (got 0.4)"
        );
        assert!(check_ticks("--delay-ms", &[0.0, 0.5, 5.0], 0.001).is_ok());
        assert!(check_ticks("--delay-ms", &[5.0], 0.02).is_err_and(|e| e.to_string().contains("10 ms at dt = 0.02 s")));
        let none = check_silences(&[]).map(|_| ()).unwrap_err();
        assert_eq!(none.to_string(), "--silence-ms: must give a silence (got none)");
    }
}
