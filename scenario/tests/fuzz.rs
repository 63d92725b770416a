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

use std::cell::RefCell;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

use proptest::prelude::*;
use proptest::sample::{Index, select};
use proptest::test_runner::{Config, RngAlgorithm, TestCaseError, TestRng, TestRunner};
use safeswarm_control::AgentState;
use safeswarm_scenario::capacity::MAX_AGENTS;
use safeswarm_scenario::state_file::{Snapshot, StateFileError};
use safeswarm_scenario::{LoadError, Scenario};
use serde_json::json;

/// Inputs per test unless `PROPTEST_CASES` says otherwise.
const CASES: u32 = 10_000;

/// The path every error must name.
const SCENARIO_PATH: &str = "fuzzed/scenario.toml";
const STATE_PATH: &str = "fuzzed/STATE.json";

/// What may stand in for a number: non-finite, negative, huge, out of range,
/// and the wrong type, in TOML's and JSON's spellings.
const REPLACEMENTS: &[&str] = &[
    "nan",
    "inf",
    "-inf",
    "+inf",
    "NaN",
    "Infinity",
    "-Infinity",
    "-1",
    "-1.5",
    "0",
    "-0.0",
    "1e-320",
    "1e308",
    "1e400",
    "1e999",
    "9223372036854775807",
    "18446744073709551616",
    "true",
    "\"x\"",
    "[]",
    "{}",
    "null",
    "[1.0]",
    "[1.0, 2.0, 3.0]",
];

/// One edit of a valid file; each `Index` is scaled to the text at hand.
#[derive(Debug, Clone)]
enum Mutation {
    DropLine(Index),
    DuplicateLine(Index),
    /// Replace the n-th number-like token of the file.
    Number(Index, String),
    /// Misspell the key (or first word) of a line.
    RenameKey(Index, String),
    Truncate(Index),
}

fn number() -> impl Strategy<Value = String> {
    prop_oneof![
        select(REPLACEMENTS).prop_map(str::to_owned),
        any::<f64>().prop_map(|x| format!("{x:?}")),
        any::<i64>().prop_map(|x| x.to_string()),
        (0u32..3000).prop_map(|x| x.to_string()),
    ]
}

fn mutation() -> impl Strategy<Value = Mutation> {
    let key = proptest::collection::vec(select(&['a', 'k', 'r', '0', '_', 'R', 'x'][..]), 1..6)
        .prop_map(|c| c.into_iter().collect::<String>());
    prop_oneof![
        1 => any::<Index>().prop_map(Mutation::DropLine),
        1 => any::<Index>().prop_map(Mutation::DuplicateLine),
        3 => (any::<Index>(), number()).prop_map(|(i, n)| Mutation::Number(i, n)),
        1 => (any::<Index>(), key).prop_map(|(i, k)| Mutation::RenameKey(i, k)),
        1 => any::<Index>().prop_map(Mutation::Truncate),
    ]
}

/// The byte ranges of number-like tokens: an optional `-`, a digit, then
/// digits, `.`, `_`, exponents and signs.
fn numbers(text: &str) -> Vec<(usize, usize)> {
    let b = text.as_bytes();
    let mut spans = Vec::new();
    let mut i = 0;
    while i < b.len() {
        if b[i].is_ascii_digit() {
            let start = if i > 0 && b[i - 1] == b'-' { i - 1 } else { i };
            let mut end = i;
            while end < b.len() && (b[end].is_ascii_alphanumeric() || b"._+-".contains(&b[end])) {
                end += 1;
            }
            spans.push((start, end));
            i = end;
        } else {
            i += 1;
        }
    }
    spans
}

fn apply(text: &str, m: &Mutation) -> String {
    let lines: Vec<&str> = text.split_inclusive('\n').collect();
    let line = |i: &Index| i.index(lines.len().max(1));
    match m {
        Mutation::DropLine(i) if !lines.is_empty() => {
            let k = line(i);
            lines.iter().enumerate().filter(|&(j, _)| j != k).map(|(_, l)| *l).collect()
        }
        Mutation::DuplicateLine(i) if !lines.is_empty() => {
            let k = line(i);
            lines.iter().enumerate().flat_map(|(j, l)| if j == k { vec![*l, *l] } else { vec![*l] }).collect()
        }
        Mutation::Number(i, n) => match numbers(text) {
            spans if spans.is_empty() => text.to_owned(),
            spans => {
                let (a, b) = spans[i.index(spans.len())];
                format!("{}{n}{}", &text[..a], &text[b..])
            }
        },
        Mutation::RenameKey(i, key) if !lines.is_empty() => {
            let k = line(i);
            let l = lines[k];
            let word = l.find(|c: char| !(c.is_alphanumeric() || c == '_')).unwrap_or(l.len());
            let renamed = format!("{key}{}", &l[word..]);
            lines.iter().enumerate().map(|(j, l)| if j == k { renamed.as_str() } else { l }).collect()
        }
        Mutation::Truncate(i) => {
            let mut cut = i.index(text.len() + 1);
            while !text.is_char_boundary(cut) {
                cut -= 1;
            }
            text[..cut].to_owned()
        }
        _ => text.to_owned(),
    }
}

/// One to three mutations of one of `bases`, with the base's index.
fn mutated(bases: Vec<String>) -> impl Strategy<Value = (usize, String)> {
    (0..bases.len(), proptest::collection::vec(mutation(), 1..4))
        .prop_map(move |(k, ms)| (k, ms.iter().fold(bases[k].clone(), |t, m| apply(&t, m))))
}

fn random_text() -> impl Strategy<Value = String> {
    proptest::collection::vec(any::<u8>(), 0..1024).prop_map(|b| String::from_utf8_lossy(&b).into_owned())
}

/// Runs `test` over `cases` inputs from `strategy` with a fixed seed and says
/// how many it tried, how long it took, and how `test` classed them.
fn fuzz<S: Strategy>(name: &str, strategy: S, test: impl Fn(S::Value) -> Result<&'static str, TestCaseError>)
where
    S::Value: std::fmt::Debug,
{
    let cases = std::env::var("PROPTEST_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(CASES);
    let config = Config { cases, failure_persistence: None, ..Config::default() };
    let mut runner = TestRunner::new_with_rng(config, TestRng::deterministic_rng(RngAlgorithm::ChaCha));
    let tally = RefCell::new(BTreeMap::<&str, u64>::new());
    let start = Instant::now();
    let result = runner.run(&strategy, |v| {
        *tally.borrow_mut().entry(test(v)?).or_default() += 1;
        Ok(())
    });
    let tally = tally.into_inner();
    eprintln!("fuzz {name}: {} inputs in {:.2?}: {tally:?}", tally.values().sum::<u64>(), start.elapsed());
    if let Err(e) = result {
        panic!("{name}: {e}");
    }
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
    fuzz("scenario, random bytes", random_text(), |t| check_scenario(&t));
}

#[test]
fn fuzz_scenario_mutations() {
    fuzz("scenario, mutations of valid files", mutated(scenario_texts()), |(_, t)| check_scenario(&t));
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
    fuzz("STATE.json, random bytes", (0..scenarios.len(), random_text()), |(k, t)| check_state(&scenarios[k], &t));
}

#[test]
fn fuzz_state_mutations() {
    let scenarios = two_scenarios();
    let valid = state_texts(&scenarios);
    for (t, s) in valid.iter().zip(&scenarios) {
        Snapshot::parse(Path::new(STATE_PATH), t, s).expect("the unmutated STATE.json is valid");
    }
    fuzz("STATE.json, mutations of valid files", mutated(valid), |(k, t)| check_state(&scenarios[k], &t));
}
