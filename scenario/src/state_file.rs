//! STATE.json (docs/scenario-format.md): one instant of the system, for `world eval`.
//!
//! `{"t": 0.0, "agents": [{"p": [..], "q": [..]}, ...], "obstacles": [...], "leader": {...}}`;
//! obstacles and leader are optional (the scenario's are used).
//!
//! The file is parsed as JSON first (syntax errors carry line and column),
//! then read field by field, so that every problem names its path
//! (`agents[3].q`) and all of them are reported at once.

use std::path::{Path, PathBuf};

use safeswarm_control::math::vec3_from_slice;
use safeswarm_control::{AgentState, Vec3};
use serde_json::{Map, Value};

use crate::checks::MAX_PARAMETER;
use crate::{Problem, Scenario, error::list};

/// A checked snapshot: the state of every agent, obstacle and the leader at one instant.
#[derive(Debug, Clone, PartialEq)]
pub struct Snapshot {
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
    #[error("state file {}: cannot read the file: {error}", file.display())]
    Read {
        /// The file.
        file: PathBuf,
        /// The I/O error (in the message, so not also a `source()`).
        error: std::io::Error,
    },
    /// Empty, or not JSON.
    #[error("state file {}: {message}", file.display())]
    Parse {
        /// The file.
        file: PathBuf,
        /// The parser's message with line and column.
        message: String,
    },
    /// Not the schema, or does not fit the scenario.
    #[error("state file {}: {}", file.display(), list(problems, "; "))]
    Invalid {
        /// The file.
        file: PathBuf,
        /// Every broken rule.
        problems: Vec<Problem>,
    },
}

/// The fields of the top level and of one entry.
const TOP: &[&str] = &["t", "agents", "obstacles", "leader"];
const ENTRY: &[&str] = &["p", "q"];

impl Snapshot {
    /// Reads and checks STATE.json against a scenario.
    pub fn load(path: &Path, scenario: &Scenario) -> Result<Self, StateFileError> {
        let text =
            crate::input_file::read_text(path).map_err(|error| StateFileError::Read { file: path.into(), error })?;
        Self::parse(path, &text, scenario)
    }

    /// Parses and checks STATE.json text; `path` names it in errors.
    pub fn parse(path: &Path, text: &str, scenario: &Scenario) -> Result<Self, StateFileError> {
        let parse_error = |message: String| StateFileError::Parse { file: path.into(), message };
        if text.trim().is_empty() {
            return Err(parse_error("the file is empty".into()));
        }
        let json: Value = serde_json::from_str(text).map_err(|e| parse_error(json_message(text, &e)))?;
        serde_json::from_str::<NoDuplicateKeys>(text).map_err(|e| parse_error(e.to_string()))?;
        let mut r = Reader { dim: scenario.dim(), problems: Vec::new() };
        let Some(top) = r.object("the top level", "", &json, TOP) else {
            return Err(StateFileError::Invalid { file: path.into(), problems: r.problems });
        };
        let t = r.number("t", top.get("t"));
        if t < 0.0 {
            r.problems.push(Problem::new("t", "must be ≥ 0 (a run starts at t = 0)", t));
        }
        let agents = r.entries("agents", top.get("agents"));
        // `null` is the same as absent (optional fields, docs/scenario-format.md).
        let present = |k: &str| top.get(k).filter(|v| !v.is_null());
        let obstacles = present("obstacles").and_then(|o| r.entries("obstacles", Some(o)));
        let leader = present("leader").map(|l| r.entry("leader", l));
        if leader.is_some() && scenario.leader.is_none() {
            r.problems.push(Problem::new("leader", "the scenario has no [leader]", "a leader"));
        }
        let mut count = |place: &str, what: &str, found: usize, expected: usize| {
            if found != expected {
                r.problems.push(Problem::new(place, format!("must list the scenario's {expected} {what}"), found));
            }
        };
        if let Some(a) = &agents {
            count("agents", "agents", a.len(), scenario.initial.len());
        }
        if let Some(o) = &obstacles {
            count("obstacles", "obstacles", o.len(), scenario.obstacles.len());
        }
        if !r.problems.is_empty() {
            return Err(StateFileError::Invalid { file: path.into(), problems: r.problems });
        }
        Ok(Self {
            t,
            agents: agents.unwrap_or_default(),
            obstacles: obstacles.unwrap_or_else(|| scenario.obstacle_states(t).collect()),
            leader: leader.or_else(|| scenario.leader.map(|l| l.state_at(t))),
        })
    }
}

/// serde_json's message, with the rule behind the two errors a non-finite
/// number gives (JSON has no NaN or Infinity; 1e999 is out of range).
fn json_message(text: &str, e: &serde_json::Error) -> String {
    let at = text.lines().nth(e.line().saturating_sub(1)).and_then(|l| l.get(e.column().saturating_sub(1)..));
    let word = at.unwrap_or_default().trim_start().trim_start_matches(['-', '+']).to_ascii_lowercase();
    let non_finite = word.starts_with("nan") || word.starts_with("inf") || e.to_string().contains("out of range");
    if non_finite { format!("{e}: every number must be finite (JSON has no NaN or Infinity)") } else { e.to_string() }
}

/// Accepts any JSON but an object with a key twice (serde_json's `Value`
/// silently keeps the last one).
struct NoDuplicateKeys;

impl<'de> serde::Deserialize<'de> for NoDuplicateKeys {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(NoDuplicateKeys)
    }
}

impl<'de> serde::de::Visitor<'de> for NoDuplicateKeys {
    type Value = NoDuplicateKeys;

    fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("JSON without duplicate keys")
    }
    fn visit_bool<E>(self, _: bool) -> Result<Self, E> {
        Ok(self)
    }
    fn visit_i64<E>(self, _: i64) -> Result<Self, E> {
        Ok(self)
    }
    fn visit_u64<E>(self, _: u64) -> Result<Self, E> {
        Ok(self)
    }
    fn visit_f64<E>(self, _: f64) -> Result<Self, E> {
        Ok(self)
    }
    fn visit_str<E>(self, _: &str) -> Result<Self, E> {
        Ok(self)
    }
    fn visit_unit<E>(self) -> Result<Self, E> {
        Ok(self)
    }
    fn visit_seq<A: serde::de::SeqAccess<'de>>(self, mut a: A) -> Result<Self, A::Error> {
        while a.next_element::<NoDuplicateKeys>()?.is_some() {}
        Ok(self)
    }
    fn visit_map<A: serde::de::MapAccess<'de>>(self, mut a: A) -> Result<Self, A::Error> {
        let mut seen = std::collections::HashSet::new();
        while let Some(k) = a.next_key::<String>()? {
            if !seen.insert(k.clone()) {
                return Err(serde::de::Error::custom(format!("duplicate key `{k}`")));
            }
            a.next_value::<NoDuplicateKeys>()?;
        }
        Ok(self)
    }
}

/// Reads the parsed JSON field by field, collecting every problem.
struct Reader {
    dim: usize,
    problems: Vec<Problem>,
}

impl Reader {
    fn fail(&mut self, place: &str, rule: impl Into<String>, got: &Value) {
        self.problems.push(Problem::new(place, rule, got));
    }

    /// An object with no fields beyond `fields`; `prefix` leads its fields' paths.
    fn object<'v>(
        &mut self,
        place: &str,
        prefix: &str,
        v: &'v Value,
        fields: &[&str],
    ) -> Option<&'v Map<String, Value>> {
        let Some(m) = v.as_object() else {
            self.fail(place, format!("must be an object with fields {}", fields.join(", ")), v);
            return None;
        };
        for (k, x) in m.iter().filter(|(k, _)| !fields.contains(&k.as_str())) {
            self.fail(&format!("{prefix}{k}"), format!("unknown field, expected one of {}", fields.join(", ")), x);
        }
        Some(m)
    }

    /// A required finite number.
    fn number(&mut self, place: &str, v: Option<&Value>) -> f64 {
        match v.map(|x| (x, x.as_f64())) {
            Some((_, Some(x))) if x.is_finite() => x,
            Some((x, _)) => {
                self.fail(place, "must be a finite number", x);
                0.0
            }
            None => {
                self.problems.push(Problem::new(place, "is required", "nothing"));
                0.0
            }
        }
    }

    /// A required vector of `dim` finite numbers.
    fn vector(&mut self, place: &str, v: Option<&Value>) -> Vec3 {
        let dim = self.dim;
        let Some(v) = v else {
            self.problems.push(Problem::new(place, "is required", "nothing"));
            return Vec3::zeros();
        };
        let numbers: Option<Vec<f64>> =
            v.as_array().and_then(|a| a.iter().map(|x| x.as_f64().filter(|x| x.abs() <= MAX_PARAMETER)).collect());
        match numbers.as_deref().filter(|n| n.len() == dim).and_then(vec3_from_slice) {
            Some(x) => x,
            None => {
                self.fail(
                    place,
                    format!("must be an array of {dim} finite numbers, each at most {MAX_PARAMETER:e}"),
                    v,
                );
                Vec3::zeros()
            }
        }
    }

    /// `{"p": [..], "q": [..]}`.
    fn entry(&mut self, place: &str, v: &Value) -> AgentState {
        let Some(m) = self.object(place, &format!("{place}."), v, ENTRY) else { return AgentState::default() };
        let p = self.vector(&format!("{place}.p"), m.get("p"));
        let q = self.vector(&format!("{place}.q"), m.get("q"));
        AgentState::new(p, q)
    }

    /// A required array of entries.
    fn entries(&mut self, place: &str, v: Option<&Value>) -> Option<Vec<AgentState>> {
        let Some(a) = v.and_then(Value::as_array) else {
            match v {
                Some(v) => self.fail(place, "must be an array of {\"p\": [..], \"q\": [..]} objects", v),
                None => self.problems.push(Problem::new(place, "is required", "nothing")),
            }
            return None;
        };
        Some(a.iter().enumerate().map(|(i, e)| self.entry(&format!("{place}[{i}]"), e)).collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn null_optional_fields_are_absent() {
        let sc = Scenario::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/swap.toml")).expect("swap");
        let agents: Vec<String> =
            sc.initial.iter().map(|a| format!(r#"{{"p": [{}, {}], "q": [0, 0]}}"#, a.p.x, a.p.y)).collect();
        let text = format!(r#"{{"t": 1.5, "agents": [{}], "obstacles": null, "leader": null}}"#, agents.join(","));
        let i = Snapshot::parse(Path::new("s.json"), &text, &sc).expect("null is absent");
        assert_eq!(i.obstacles.len(), sc.obstacles.len(), "the scenario's obstacles are used");
        assert!(i.leader.is_none());
    }
}
