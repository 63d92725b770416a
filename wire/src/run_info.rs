//! From a resolved run to its [`RunInfo`] and back: the world publishes the
//! scenario's path and overrides, every other process rebuilds the same
//! scenario from them and checks the hash.

use std::path::{Path, PathBuf};

use safeswarm_control::sampled::SafetyMode;

use crate::messages::{JitterKind, Mode, PATH_CAPACITY, RunInfo};
use crate::wake::WakePath;
use safeswarm_scenario::LoadError;
use safeswarm_scenario::Scenario;

/// What the world was asked for beyond the scenario file.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Overrides {
    /// `--duration` [s].
    pub duration: Option<f64>,
    /// `--dt` [s].
    pub dt: Option<f64>,
    /// `--agents N` (stress).
    pub agents: Option<usize>,
    /// `--safety paper|sampled` (default: the scenario's `[safety] mode`).
    pub safety_mode: Option<SafetyMode>,
    /// `--wake events|futex`: how a tick wakes the agents (default events).
    pub wake: WakePath,
}

/// The injected compute delay of a stress run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Injection {
    /// Fixed delay per agent and tick [µs].
    pub delay_us: f64,
    /// Jitter scale [µs].
    pub jitter_us: f64,
    /// Jitter distribution.
    pub jitter: JitterKind,
    /// Seed (agent i draws from seed + i).
    pub seed: u64,
}

impl Default for Injection {
    fn default() -> Self {
        Self { delay_us: 0.0, jitter_us: 0.0, jitter: JitterKind::Uniform, seed: 0 }
    }
}

/// Why a process could not rebuild the run's scenario.
#[derive(Debug, thiserror::Error)]
pub enum RunInfoError {
    /// The path does not fit or is not UTF-8.
    #[error("scenario path {0}: longer than {PATH_CAPACITY} bytes or not UTF-8")]
    Path(PathBuf),
    /// The published data is corrupt.
    #[error("the run's static data is corrupt: {0}")]
    Corrupt(&'static str),
    /// The scenario no longer loads.
    #[error(transparent)]
    Load(#[from] LoadError),
    /// The file changed since the world read it.
    #[error("scenario {file}: its hash is {found:#018x}, the world's is {expected:#018x} (was the file changed?)")]
    HashMismatch {
        /// The file.
        file: PathBuf,
        /// The world's hash.
        expected: u64,
        /// This process's.
        found: u64,
    },
}

/// Loads a scenario file and applies the overrides: the one way the world and
/// every process that rebuilds the run get the scenario.
///
/// # Errors
/// The file does not load or an override is invalid.
pub fn resolve(path: &Path, o: &Overrides) -> Result<Scenario, LoadError> {
    let s = match o.agents {
        Some(n) => Scenario::load_scaled(path, n)?,
        None => Scenario::load(path)?,
    };
    Ok(s.with_timing(o.duration, o.dt)?.with_safety_mode(o.safety_mode))
}

/// [`RunInfo::safety`]: bit 0 says whether δ is applied, bits 1–2 carry
/// the `--safety` override (0 none, 1 paper, 2 sampled, 3 guarded), bit 3 the wake
/// path (0 events, 1 futex).
fn safety_word(safety: bool, mode: Option<SafetyMode>, wake: WakePath) -> u32 {
    let m = match mode {
        None => 0,
        Some(SafetyMode::Paper) => 1,
        Some(SafetyMode::Sampled) => 2,
        Some(SafetyMode::Guarded) => 3,
    };
    u32::from(safety) | (m << 1) | (u32::from(wake == WakePath::Futex) << 3)
}

/// The run's static data as agents that wake on their events read it (a
/// bridge's agents on another host, which cannot reach the world's wake
/// segment): the futex bit cleared, everything else as it was.
#[must_use]
pub fn on_events(mut info: RunInfo) -> RunInfo {
    info.safety &= !(1 << 3);
    info
}

/// Whether the run applies δ_i (false: `--no-safety`).
#[must_use]
pub fn safety_on(info: &RunInfo) -> bool {
    info.safety & 1 != 0
}

/// The static data of a run.
///
/// # Errors
/// The scenario's path does not fit the message.
pub fn run_info(
    scenario: &Scenario,
    overrides: &Overrides,
    mode: Mode,
    rate_hz: f64,
    safety: bool,
    injection: &Injection,
) -> Result<RunInfo, RunInfoError> {
    let path = std::path::absolute(&scenario.source).unwrap_or_else(|_| scenario.source.clone());
    let text = path.to_str().ok_or_else(|| RunInfoError::Path(path.clone()))?;
    if text.len() > PATH_CAPACITY {
        return Err(RunInfoError::Path(path));
    }
    let mut bytes = [0u8; PATH_CAPACITY];
    bytes[..text.len()].copy_from_slice(text.as_bytes());
    Ok(RunInfo {
        hash: scenario.hash(),
        world_pid: std::process::id(),
        n_agents: scenario.system.n_agents() as u32,
        n_obstacles: scenario.obstacles.len() as u32,
        mode: mode as u32,
        safety: safety_word(safety, overrides.safety_mode, overrides.wake),
        agents_override: overrides.agents.map_or(0, |n| n as u32),
        duration: overrides.duration.unwrap_or(f64::NAN),
        dt: overrides.dt.unwrap_or(f64::NAN),
        rate_hz,
        delay_us: injection.delay_us,
        jitter_us: injection.jitter_us,
        jitter: injection.jitter as u32,
        path_len: text.len() as u32,
        seed: injection.seed,
        path: bytes,
    })
}

/// The overrides recorded in a run's static data.
#[must_use]
pub fn overrides(info: &RunInfo) -> Overrides {
    let opt = |v: f64| (!v.is_nan()).then_some(v);
    Overrides {
        duration: opt(info.duration),
        dt: opt(info.dt),
        agents: (info.agents_override != 0).then_some(info.agents_override as usize),
        safety_mode: match (info.safety >> 1) & 3 {
            1 => Some(SafetyMode::Paper),
            2 => Some(SafetyMode::Sampled),
            3 => Some(SafetyMode::Guarded),
            _ => None,
        },
        wake: if info.safety & (1 << 3) != 0 { WakePath::Futex } else { WakePath::Events },
    }
}

/// The injection recorded in a run's static data.
///
/// # Errors
/// The jitter kind is unknown.
pub fn injection(info: &RunInfo) -> Result<Injection, RunInfoError> {
    Ok(Injection {
        delay_us: info.delay_us,
        jitter_us: info.jitter_us,
        jitter: JitterKind::from_wire(info.jitter).ok_or(RunInfoError::Corrupt("unknown jitter kind"))?,
        seed: info.seed,
    })
}

/// Rebuilds the run's scenario from its static data and checks the hash.
///
/// # Errors
/// The data is corrupt, the file does not load, or its hash differs.
pub fn scenario_of(info: &RunInfo) -> Result<Scenario, RunInfoError> {
    let path = PathBuf::from(info.path().ok_or(RunInfoError::Corrupt("the scenario path is not UTF-8"))?);
    let s = resolve(&path, &overrides(info))?;
    let found = s.hash();
    if found != info.hash {
        return Err(RunInfoError::HashMismatch { file: path, expected: info.hash, found });
    }
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn on_events_clears_the_futex_bit_alone() {
        // SAFETY: RunInfo is integers and floats only: all zeros is valid.
        let mut info: RunInfo = unsafe { std::mem::zeroed() };
        info.safety = safety_word(true, Some(SafetyMode::Sampled), WakePath::Futex);
        assert_eq!(overrides(&info).wake, WakePath::Futex);
        let relayed = on_events(info);
        let o = overrides(&relayed);
        assert_eq!(o.wake, WakePath::Events, "a bridge's agents wake on its events");
        assert_eq!(o.safety_mode, Some(SafetyMode::Sampled), "the safety override is kept");
        assert!(safety_on(&relayed), "δ is still applied");
    }
}
