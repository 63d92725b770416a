//! What made a recording: the scenario file's text, the options of the
//! command line that change the run, and the versions of the build and of
//! the recording format. An MCAP recording carries it as the metadata
//! record [`RUN_RECORD`], written at the start (a killed writer's file has
//! it too), so that `world replay` can run the recording again
//! (docs/runtime.md §23). A CSV recording does not carry it.

use std::collections::BTreeMap;

use safeswarm_control::sampled::SafetyMode;
use safeswarm_wire::messages::{Mode, RunInfo};
use safeswarm_wire::run_info::{Overrides, overrides, safety_on};
use safeswarm_wire::wake::WakePath;
use serde::{Deserialize, Serialize};

/// The recording format this build writes and reads: 1, the channels and
/// the `safeswarm` record alone (before `world replay`); 2, with the
/// [`RUN_RECORD`] metadata record.
pub const FORMAT_VERSION: u32 = 2;

/// The name of the MCAP metadata record holding a [`RunMeta`].
pub const RUN_RECORD: &str = "safeswarm.run";

/// The build that writes the recording (`CARGO_PKG_VERSION`).
pub const SAFESWARM_VERSION: &str = env!("CARGO_PKG_VERSION");

/// The command line's options that change a run (the rest, such as
/// `--summary` or `--run-name`, do not).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunFlags {
    /// `lockstep` or `realtime`.
    pub mode: String,
    /// `--in-process`.
    pub in_process: bool,
    /// δ_i applied (false: `--no-safety`).
    pub safety: bool,
    /// `--safety paper|sampled|guarded` (null: the scenario's).
    pub safety_mode: Option<String>,
    /// `--duration` [s].
    pub duration: Option<f64>,
    /// `--dt` [s].
    pub dt: Option<f64>,
    /// `--agents N`.
    pub agents: Option<usize>,
    /// `--wake`: `events` or `futex`.
    pub wake: String,
    /// `--rate-hz` [Hz] (null: 1/dt).
    pub rate_hz: Option<f64>,
    /// `--threads` (null: every core).
    pub threads: Option<usize>,
    /// Agents told to commit a fault (`--inject`).
    pub injected_faults: usize,
    /// Some agents ran on other hosts (`--remote`).
    pub remote_agents: bool,
    /// `--agent-bin` (another program as every agent).
    pub agent_bin: Option<String>,
}

impl RunFlags {
    /// The flags of a run with the scenario's defaults: lockstep, in
    /// process, safety on, no override.
    #[must_use]
    pub fn lockstep() -> Self {
        Self {
            mode: "lockstep".into(),
            in_process: true,
            safety: true,
            safety_mode: None,
            duration: None,
            dt: None,
            agents: None,
            wake: "events".into(),
            rate_hz: None,
            threads: None,
            injected_faults: 0,
            remote_agents: false,
            agent_bin: None,
        }
    }

    /// Sets the overrides' fields.
    #[must_use]
    pub fn with_overrides(mut self, o: &Overrides) -> Self {
        self.duration = o.duration;
        self.dt = o.dt;
        self.agents = o.agents;
        self.safety_mode = o.safety_mode.map(|m| m.name().to_owned());
        self.wake = if o.wake == WakePath::Futex { "futex" } else { "events" }.into();
        self
    }

    /// The overrides these flags name.
    ///
    /// # Errors
    /// An unknown safety mode or wake path (the field and the value).
    pub fn overrides(&self) -> Result<Overrides, RunMetaError> {
        let safety_mode = match self.safety_mode.as_deref() {
            None => None,
            Some(name) => Some(
                SafetyMode::parse(name)
                    .ok_or_else(|| RunMetaError::Field { key: "options.safety_mode", value: name.into() })?,
            ),
        };
        let wake: WakePath =
            self.wake.parse().map_err(|_| RunMetaError::Field { key: "options.wake", value: self.wake.clone() })?;
        Ok(Overrides { duration: self.duration, dt: self.dt, agents: self.agents, safety_mode, wake })
    }

    /// Whether the run's commands follow from the scenario alone, so that
    /// running it again in process gives the same recording: lockstep, the
    /// world's own agents, every agent on this host, no injected fault.
    #[must_use]
    pub fn deterministic(&self) -> bool {
        self.mode == "lockstep" && self.injected_faults == 0 && !self.remote_agents && self.agent_bin.is_none()
    }
}

/// What made a recording.
#[derive(Debug, Clone, PartialEq)]
pub struct RunMeta {
    /// The recording format ([`FORMAT_VERSION`] when written by this build).
    pub format_version: u32,
    /// The writing build's version ([`SAFESWARM_VERSION`]).
    pub safeswarm_version: String,
    /// Who wrote it: `world run` or `monitor`.
    pub writer: String,
    /// The scenario file as named on the command line.
    pub scenario_path: String,
    /// The scenario file's text when the run started.
    pub scenario_text: String,
    /// The resolved scenario's hash (`Scenario::hash`, 16 hex digits).
    pub scenario_hash: String,
    /// The options that change the run.
    pub flags: RunFlags,
}

/// Why a recording's [`RUN_RECORD`] cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum RunMetaError {
    /// The recording names no format version of its own (format 1).
    #[error(
        "the recording has no `{RUN_RECORD}` metadata record: it is of recording format 1 (no embedded scenario); \
         this build (safeswarm {SAFESWARM_VERSION}) replays format {FORMAT_VERSION}"
    )]
    Missing,
    /// A key of the record is missing.
    #[error("the `{RUN_RECORD}` metadata record has no key `{0}`")]
    Key(&'static str),
    /// A value is not what the key needs.
    #[error("the `{RUN_RECORD}` metadata record's `{key}` is not valid: {value:?}")]
    Field {
        /// The key.
        key: &'static str,
        /// The value found.
        value: String,
    },
    /// Another format version than this build's.
    #[error(
        "the recording is of recording format {found} (written by safeswarm {writer}); this build (safeswarm \
         {SAFESWARM_VERSION}) reads format {FORMAT_VERSION}"
    )]
    Version {
        /// The recording's format version.
        found: u32,
        /// The writing build's version.
        writer: String,
    },
}

impl RunMeta {
    /// The metadata of a run of this build.
    #[must_use]
    pub fn new(writer: &str, scenario_path: &str, scenario_text: String, hash: u64, flags: RunFlags) -> Self {
        Self {
            format_version: FORMAT_VERSION,
            safeswarm_version: SAFESWARM_VERSION.into(),
            writer: writer.into(),
            scenario_path: scenario_path.into(),
            scenario_text,
            scenario_hash: format!("{hash:016x}"),
            flags,
        }
    }

    /// The keys and values of the MCAP metadata record.
    ///
    /// # Errors
    /// The flags cannot be encoded as JSON.
    pub fn to_metadata(&self) -> Result<BTreeMap<String, String>, serde_json::Error> {
        Ok(BTreeMap::from([
            ("format_version".to_owned(), self.format_version.to_string()),
            ("safeswarm_version".to_owned(), self.safeswarm_version.clone()),
            ("writer".to_owned(), self.writer.clone()),
            ("scenario_path".to_owned(), self.scenario_path.clone()),
            ("scenario".to_owned(), self.scenario_text.clone()),
            ("scenario_hash".to_owned(), self.scenario_hash.clone()),
            ("options".to_owned(), serde_json::to_string(&self.flags)?),
        ]))
    }

    /// Reads the record's keys; the format version is checked first, so a
    /// recording of another version is refused naming both.
    ///
    /// # Errors
    /// [`RunMetaError`]: another version, a key missing or invalid.
    pub fn from_metadata(m: &BTreeMap<String, String>) -> Result<Self, RunMetaError> {
        let get = |key: &'static str| m.get(key).ok_or(RunMetaError::Key(key));
        let version = get("format_version")?;
        let format_version: u32 =
            version.parse().map_err(|_| RunMetaError::Field { key: "format_version", value: version.clone() })?;
        let safeswarm_version = get("safeswarm_version")?.clone();
        if format_version != FORMAT_VERSION {
            return Err(RunMetaError::Version { found: format_version, writer: safeswarm_version });
        }
        let options = get("options")?;
        let flags = serde_json::from_str(options)
            .map_err(|e| RunMetaError::Field { key: "options", value: format!("{options} ({e})") })?;
        Ok(Self {
            format_version,
            safeswarm_version,
            writer: get("writer")?.clone(),
            scenario_path: get("scenario_path")?.clone(),
            scenario_text: get("scenario")?.clone(),
            scenario_hash: get("scenario_hash")?.clone(),
            flags,
        })
    }
}

/// What a monitor attached to a run records: the scenario file the run's
/// static data names (read again now; `None` when it no longer reads) and
/// the flags that data carries. A monitor does not see `--inject`,
/// `--remote` or `--agent-bin`: its recording says none.
#[must_use]
pub fn of_attached(info: &RunInfo) -> Option<RunMeta> {
    let path = info.path()?;
    let text = safeswarm_scenario::input_file::read_text(std::path::Path::new(path)).ok()?;
    let realtime = info.mode == Mode::Realtime as u32;
    let flags = RunFlags {
        mode: if realtime { "realtime" } else { "lockstep" }.into(),
        in_process: false,
        safety: safety_on(info),
        rate_hz: (realtime && info.rate_hz.is_finite() && info.rate_hz > 0.0).then_some(info.rate_hz),
        ..RunFlags::lockstep()
    }
    .with_overrides(&overrides(info));
    Some(RunMeta::new("monitor", path, text, info.hash, flags))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trips_and_refuses_another_version() {
        let meta = RunMeta::new("world run", "s.toml", "name = \"s\"".into(), 7, RunFlags::lockstep());
        let mut m = meta.to_metadata().expect("encodes");
        assert_eq!(RunMeta::from_metadata(&m).expect("reads"), meta);
        m.insert("format_version".into(), "1".into());
        let e = RunMeta::from_metadata(&m).expect_err("older").to_string();
        assert!(e.contains("format 1") && e.contains(&format!("format {FORMAT_VERSION}")), "{e}");
        m.remove("format_version");
        assert!(matches!(RunMeta::from_metadata(&m), Err(RunMetaError::Key("format_version"))));
    }
}
