//! Bounded fuzzing of the two readers a user's text reaches: the scenario
//! parser and validator (`Scenario::from_toml`, what `world run` loads) and
//! the STATE.json reader (`Snapshot::parse`, what `world eval` loads). Inputs
//! are random bytes and random mutations of valid files (drop, duplicate or
//! truncate a line, put nan/inf/negative/huge or a wrong type in place of a
//! number, misspell a key, cut the file short). No input may panic, and every
//! error must name the path it was given.
//!
//! Deterministic (a fixed seed) so that CI sees the same inputs every run;
//! `PROPTEST_CASES=N` changes how many inputs each test tries.

use std::path::{Path, PathBuf};

use proptest::prelude::*;
use proptest::test_runner::TestCaseError;
use safeswarm_control::AgentState;
use safeswarm_fuzzing::fuzz;
use safeswarm_fuzzing::text::{REPLACEMENTS, Text};
use safeswarm_scenario::capacity::MAX_AGENTS;
use safeswarm_scenario::state_file::{Snapshot, StateFileError};
use safeswarm_scenario::{LoadError, Scenario};
use serde_json::json;

/// Inputs per test unless `PROPTEST_CASES` says otherwise.
const CASES: u32 = 10_000;

/// The path every error must name.
const SCENARIO_PATH: &str = "fuzzed/scenario.toml";
const STATE_PATH: &str = "fuzzed/STATE.json";

/// How scenario TOML and STATE.json are edited.
const TEXT: Text =
    Text { key_chars: &['a', 'k', 'r', '0', '_', 'R', 'x'], replacements: REPLACEMENTS, small: 3000, quoted: false };

/// One to three mutations of one of `bases`, with the base's index.
fn mutated(bases: Vec<String>) -> impl Strategy<Value = (usize, String)> {
    (0..bases.len(), proptest::collection::vec(TEXT.edit(3), 1..4))
        .prop_map(move |(k, ms)| (k, ms.iter().fold(bases[k].clone(), |t, m| TEXT.apply(&t, m))))
}

fn random_text() -> impl Strategy<Value = String> {
    proptest::collection::vec(any::<u8>(), 0..1024).prop_map(|b| String::from_utf8_lossy(&b).into_owned())
}

fn repo_file(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(rel)
}

fn scenario_texts() -> Vec<String> {
    ["swap.toml", "flock.toml", "crossing.toml"]
        .iter()
        .map(|f| std::fs::read_to_string(repo_file(&format!("scenarios/{f}"))).expect("a scenario of the repository"))
        .collect()
}

/// An error must name `path`; `class` is what the tally counts it as.
fn names_path(e: &impl std::fmt::Display, path: &str, class: &'static str) -> Result<&'static str, TestCaseError> {
    let msg = e.to_string();
    prop_assert!(msg.contains(path), "no path in: {msg}");
    Ok(class)
}

fn all_finite<'a>(states: impl IntoIterator<Item = &'a AgentState>) -> bool {
    states.into_iter().flat_map(|x| x.p.iter().chain(x.q.iter())).all(|c| c.is_finite())
}

/// Loads scenario text: an error names the path, a success is a scenario
/// within capacity with a finite initial state.
fn check_scenario(text: &str) -> Result<&'static str, TestCaseError> {
    match Scenario::from_toml(Path::new(SCENARIO_PATH), text) {
        Err(e @ LoadError::Invalid { .. }) => names_path(&e, SCENARIO_PATH, "invalid"),
        Err(e) => names_path(&e, SCENARIO_PATH, "not the schema"),
        Ok(s) => {
            prop_assert!((1..=MAX_AGENTS).contains(&s.initial.len()));
            prop_assert!(all_finite(&s.initial));
            prop_assert!(s.dt > 0.0 && s.duration.is_finite() && s.ticks() >= 1);
            Ok("accepted")
        }
    }
}

#[test]
fn fuzz_scenario_random_bytes() {
    fuzz("scenario, random bytes", CASES, random_text(), |t| check_scenario(&t));
}

#[test]
fn fuzz_scenario_mutations() {
    fuzz("scenario, mutations of valid files", CASES, mutated(scenario_texts()), |(_, t)| check_scenario(&t));
}

/// A valid STATE.json for each scenario: its initial state, its obstacles
/// and (when it has one) its leader, spelled out so that mutations reach them.
fn state_texts(scenarios: &[Scenario]) -> Vec<String> {
    scenarios
        .iter()
        .map(|s| {
            let n = s.dim();
            let entry =
                |x: &safeswarm_control::AgentState| json!({"p": &x.p.as_slice()[..n], "q": &x.q.as_slice()[..n]});
            let mut v = json!({
                "t": 0.0,
                "agents": s.initial.iter().map(entry).collect::<Vec<_>>(),
                "obstacles": s.obstacle_states(0.0).map(|x| entry(&x)).collect::<Vec<_>>(),
            });
            if let Some(l) = s.leader {
                v["leader"] = entry(&l.initial);
            }
            serde_json::to_string_pretty(&v).expect("JSON")
        })
        .collect()
}

fn two_scenarios() -> Vec<Scenario> {
    ["swap.toml", "flock.toml"]
        .iter()
        .map(|f| Scenario::load(&repo_file(&format!("scenarios/{f}"))).expect("a valid scenario"))
        .collect()
}

/// Reads STATE.json text against a scenario: an error names the path, a
/// success lists the scenario's agents and obstacles, all finite.
fn check_state(s: &Scenario, text: &str) -> Result<&'static str, TestCaseError> {
    match Snapshot::parse(Path::new(STATE_PATH), text, s) {
        Err(e @ StateFileError::Invalid { .. }) => names_path(&e, STATE_PATH, "invalid"),
        Err(e) => names_path(&e, STATE_PATH, "not JSON"),
        Ok(i) => {
            prop_assert_eq!(i.agents.len(), s.initial.len());
            prop_assert_eq!(i.obstacles.len(), s.obstacles.len());
            prop_assert!(i.t.is_finite());
            prop_assert!(all_finite(i.agents.iter().chain(&i.obstacles).chain(&i.leader)));
            Ok("accepted")
        }
    }
}

#[test]
fn fuzz_state_random_bytes() {
    let scenarios = two_scenarios();
    fuzz("STATE.json, random bytes", CASES, (0..scenarios.len(), random_text()), |(k, t)| {
        check_state(&scenarios[k], &t)
    });
}

#[test]
fn fuzz_state_mutations() {
    let scenarios = two_scenarios();
    let valid = state_texts(&scenarios);
    for (t, s) in valid.iter().zip(&scenarios) {
        Snapshot::parse(Path::new(STATE_PATH), t, s).expect("the unmutated STATE.json is valid");
    }
    fuzz("STATE.json, mutations of valid files", CASES, mutated(valid), |(k, t)| check_state(&scenarios[k], &t));
}
