//! STATE.json (SPEC §6): one instant of the system, for `world eval`.
//!
//! `{"t": 0.0, "agents": [{"p": [..], "q": [..]}, ...], "obstacles": [...], "leader": {...}}`;
//! obstacles and leader are optional (the scenario's are used).

use std::path::{Path, PathBuf};

use safeswarm_control::AgentState;
use safeswarm_control::math::vec3_from_slice;
use serde::Deserialize;

use crate::scenario::{Problem, Scenario};

/// A position and velocity as written in the file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StateEntry {
    /// Position [m].
    pub p: Vec<f64>,
    /// Velocity [m/s].
    pub q: Vec<f64>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct StateFileRaw {
    t: f64,
    agents: Vec<StateEntry>,
    obstacles: Option<Vec<StateEntry>>,
    leader: Option<StateEntry>,
}

/// A checked instant.
#[derive(Debug, Clone, PartialEq)]
pub struct Instant {
    /// Time [s].
    pub t: f64,
    /// Agents, in scenario order.
    pub agents: Vec<AgentState>,
    /// Obstacles (the scenario's at time t when the file has none).
    pub obstacles: Vec<AgentState>,
    /// Leader (the scenario's at time t when the file has none).
    pub leader: Option<AgentState>,
}

/// Why a STATE.json could not be used.
#[derive(Debug, thiserror::Error)]
pub enum StateFileError {
    /// Unreadable.
    #[error("state file {}: cannot read the file: {source}", file.display())]
    Read {
        /// The file.
        file: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// Not the schema.
    #[error("state file {}: {message}", file.display())]
    Parse {
        /// The file.
        file: PathBuf,
        /// The parser's message with line and column.
        message: String,
    },
    /// Does not fit the scenario.
    #[error("state file {}: {}", file.display(), problems.iter().map(ToString::to_string).collect::<Vec<_>>().join("; "))]
    Invalid {
        /// The file.
        file: PathBuf,
        /// Every broken rule.
        problems: Vec<Problem>,
    },
}

impl Instant {
    /// Reads and checks STATE.json against a scenario.
    pub fn load(path: &Path, scenario: &Scenario) -> Result<Self, StateFileError> {
        let text =
            std::fs::read_to_string(path).map_err(|source| StateFileError::Read { file: path.into(), source })?;
        Self::parse(path, &text, scenario)
    }

    /// Parses and checks STATE.json text; `path` names it in errors.
    pub fn parse(path: &Path, text: &str, scenario: &Scenario) -> Result<Self, StateFileError> {
        let raw: StateFileRaw = serde_json::from_str(text)
            .map_err(|e| StateFileError::Parse { file: path.into(), message: e.to_string() })?;
        let dim = scenario.dim();
        let mut problems = Vec::new();
        let mut entry = |place: String, e: &StateEntry| -> AgentState {
            let mut get = |what: &str, v: &[f64]| match vec3_from_slice(v) {
                Some(x) if v.len() == dim && v.iter().all(|c| c.is_finite()) => x,
                _ => {
                    problems.push(Problem::new(
                        format!("{place}.{what}"),
                        format!("must have {dim} finite components"),
                        format!("{v:?}"),
                    ));
                    Default::default()
                }
            };
            let p = get("p", &e.p);
            let q = get("q", &e.q);
            AgentState::new(p, q)
        };
        let agents: Vec<AgentState> =
            raw.agents.iter().enumerate().map(|(i, e)| entry(format!("agents[{i}]"), e)).collect();
        let obstacles: Option<Vec<AgentState>> = raw
            .obstacles
            .as_ref()
            .map(|o| o.iter().enumerate().map(|(k, e)| entry(format!("obstacles[{k}]"), e)).collect());
        let leader = raw.leader.as_ref().map(|l| entry("leader".into(), l));
        if !raw.t.is_finite() {
            problems.push(Problem::new("t", "must be finite", raw.t));
        }
        if agents.len() != scenario.initial.len() {
            problems.push(Problem::new(
                "agents",
                format!("must list the scenario's {} agents", scenario.initial.len()),
                agents.len(),
            ));
        }
        if let Some(o) = &obstacles
            && o.len() != scenario.obstacles.len()
        {
            {
                problems.push(Problem::new(
                    "obstacles",
                    format!("must list the scenario's {} obstacles", scenario.obstacles.len()),
                    o.len(),
                ));
            }
        }
        if !problems.is_empty() {
            return Err(StateFileError::Invalid { file: path.into(), problems });
        }
        let t = raw.t;
        Ok(Self {
            t,
            agents,
            obstacles: obstacles.unwrap_or_else(|| scenario.obstacle_states(t).collect()),
            leader: leader.or_else(|| scenario.leader.map(|l| l.state_at(t))),
        })
    }
}
