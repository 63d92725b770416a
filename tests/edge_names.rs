//! End-to-end: a run name that begins with one `-` is a valid name (docs/
//! runtime.md §2), after `--run-name` or joined to it, and the processes a
//! world starts are handed it so that they never read it as a flag
//! (`--run-name=NAME`): the agents and the headless monitor attach, the run
//! ends safe, exit 0, and nothing of it is left. A name beginning with `--`
//! reads as a flag and is refused (exit 2).

mod common;

use std::path::Path;
use std::time::Duration;

use common::{Scratch, leftovers, run_name, scenario, wait_for, world};

/// `world run scenarios/swap.toml --run-name NAME --duration 0.3 --monitor
/// --summary S` (lockstep, one process per agent; `--run-name=NAME` if
/// `joined`): exit code, stderr and the summary.
fn run_named(name: &str, joined: bool, summary: &Path) -> (Option<i32>, String, serde_json::Value) {
    let mut world = world();
    world.arg("run").arg(scenario("swap.toml"));
    if joined {
        world.arg(format!("--run-name={name}"));
    } else {
        world.args(["--run-name", name]);
    }
    let out = world.args(["--duration", "0.3", "--monitor", "--summary"]).arg(summary).output().expect("world runs");
    let text = std::fs::read_to_string(summary).unwrap_or_default();
    let s = serde_json::from_str(&text).unwrap_or(serde_json::Value::Null);
    (out.status.code(), String::from_utf8_lossy(&out.stderr).into_owned(), s)
}

#[test]
fn a_run_name_beginning_with_a_hyphen_runs_to_the_end() {
    let dir = Scratch::new("edge-names");
    // After the flag, and joined to it.
    for (name, joined) in [(format!("-{}", run_name("e")), false), (format!("-{}", run_name("f")), true)] {
        let summary = dir.path("s.json");
        let _ = std::fs::remove_file(&summary);
        let (code, err, s) = run_named(&name, joined, &summary);
        assert_eq!(code, Some(0), "run {name:?}: {err}");
        assert_eq!(s["verdict"], "safe", "run {name:?}: {s}");
        let monitor = dir.path("s.monitor.json");
        assert!(monitor.is_file(), "run {name:?}: the headless monitor attached and wrote its summary: {err}");
        assert!(wait_for(Duration::from_secs(3), || leftovers(&name).is_empty()), "{:?}", leftovers(&name));
    }
}

#[test]
fn a_name_beginning_with_two_hyphens_is_refused_as_a_flag() {
    let dir = Scratch::new("edge-flag");
    let summary = dir.path("s.json");
    for joined in [false, true] {
        let (code, err, _) = run_named("--monitor", joined, &summary);
        assert_eq!(code, Some(2), "{err}");
        assert!(err.contains("--monitor") && err.contains("begins with `--`"), "{err}");
        assert!(!summary.exists(), "a refused run writes nothing");
    }
}
