//! Bringing one's own agent program and model (docs/extending.md): a user
//! program started as agents (`--agent-bin`, `agent_bin`), the examples
//! run as real processes with a monitor attached, and the bad inputs.

mod common;

use std::os::unix::fs::PermissionsExt as _;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::Duration;

use common::{Scratch, leftovers, processes_of, run_name, scenario, wait_for, world};
use serde_json::Value;

fn s(p: &Path) -> &str {
    p.to_str().unwrap_or_default()
}

fn run(cmd: &mut Command) -> (i32, String) {
    let out: Output = cmd.output().expect("binary runs");
    (out.status.code().unwrap_or(-1), String::from_utf8_lossy(&out.stderr).into_owned())
}

fn json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).expect("summary written")).expect("summary is JSON")
}

fn assert_clean(run: &str) {
    assert!(
        wait_for(Duration::from_secs(3), || leftovers(run).is_empty()),
        "iceoryx2 files left by run {run}: {:?}",
        leftovers(run)
    );
    assert!(processes_of(run).is_empty(), "processes of run {run} still alive: {:?}", processes_of(run));
}

/// A user "program" in `dir`: a script that logs its arguments into
/// `dir/started.<pid>` and then is the world's own agent (its key read
/// from the same stdin).
fn wrapper_program(dir: &Scratch, name: &str) -> PathBuf {
    let exe = dir.path(name);
    let script = format!(
        "#!/bin/bash\necho \"$@\" > \"{}/started.$$\"\nexec -a agent \"{}\" \"$@\"\n",
        dir.0.display(),
        env!("CARGO_BIN_EXE_world")
    );
    std::fs::write(&exe, script).expect("script");
    std::fs::set_permissions(&exe, std::fs::Permissions::from_mode(0o700)).expect("chmod");
    exe
}

/// The argument lines the wrapper logged, one per started process.
fn started(dir: &Scratch) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(&dir.0)
        .expect("scratch")
        .filter_map(Result::ok)
        .filter(|e| e.file_name().to_string_lossy().starts_with("started."))
        .map(|e| std::fs::read_to_string(e.path()).expect("log").trim().to_owned())
        .collect();
    v.sort();
    v
}

/// The swap with its monitor and the summaries, started with `extra`.
fn monitored_run(dir: &Scratch, sc: &Path, name: &str, extra: &[&str]) -> (i32, String, Value, Value) {
    let sum = dir.path("run.json");
    let (c, e) = run(world()
        .args(["run", s(sc), "--run-name", name, "--monitor", "--summary", s(&sum), "--duration", "2"])
        .args(extra));
    assert_eq!(c, 0, "{e}");
    (c, e, json(&sum), json(&dir.path("run.monitor.json")))
}

fn assert_safe(summary: &Value) {
    assert_eq!(summary["verdict"], "safe", "{summary}");
    assert_eq!(summary["safety_violations"], 0, "{summary}");
    assert!(summary["min_certificate_margin"].as_f64().is_some_and(|m| m > 0.0), "{summary}");
}

/// `--agent-bin PATH` starts PATH as every agent with the agents' contract
/// (`--run-name NAME --id I --key-from-stdin`, the key on stdin): the run
/// is the world's own agents' run, safe, and nothing is left.
#[test]
fn agent_bin_starts_the_users_program_as_every_agent() {
    let dir = Scratch::new("ext-agent-bin");
    let exe = wrapper_program(&dir, "my-agent");
    let name = run_name("ext-bin");
    let (_, _, world_summary, monitor_summary) =
        monitored_run(&dir, &scenario("swap.toml"), &name, &["--agent-bin", s(&exe)]);
    assert_safe(&world_summary);
    assert_eq!(monitor_summary["verdict"], "safe", "{monitor_summary}");
    let lines = started(&dir);
    assert_eq!(lines.len(), 8, "one process per agent: {lines:?}");
    for i in 0..8 {
        let want = format!("--run-name {name} --id {i} --key-from-stdin");
        assert!(lines.contains(&want), "agent {i} started with {want:?}: {lines:?}");
    }
    assert_clean(&name);
}

/// A scenario's `agent_bin`, relative to the scenario's folder, starts that
/// program for that agent only; the others are the world's own.
#[test]
fn a_scenarios_agent_bin_is_taken_against_its_folder() {
    let dir = Scratch::new("ext-agent-bin-file");
    wrapper_program(&dir, "mine");
    let text = std::fs::read_to_string(scenario("two-agents.toml")).expect("scenario");
    let text = text.replacen("swap_with = 1\n", "swap_with = 1\nagent_bin = \"mine\"\n", 1);
    let sc = dir.path("two.toml");
    std::fs::write(&sc, text).expect("scenario copy");
    let name = run_name("ext-bin-file");
    let (_, _, summary, _) = monitored_run(&dir, &sc, &name, &[]);
    assert_safe(&summary);
    assert_eq!(started(&dir), [format!("--run-name {name} --id 0 --key-from-stdin")]);
    assert_clean(&name);
}

/// A program that is missing or not executable is bad input (exit 2) naming
/// the flag or field and the rule, before any process starts; so is an
/// in-process run of a scenario whose agent is a program of its own.
#[test]
fn a_bad_agent_program_is_bad_input() {
    let dir = Scratch::new("ext-agent-bin-bad");
    let plain = dir.path("plain");
    std::fs::write(&plain, "#!/bin/sh\n").expect("file");
    let swap = scenario("swap.toml");
    let (c, e) = run(world().args(["run", s(&swap), "--agent-bin", s(&dir.path("missing"))]));
    assert_eq!(c, 2, "{e}");
    assert!(e.contains("--agent-bin: must be an existing program"), "{e}");
    let (c, e) = run(world().args(["run", s(&swap), "--agent-bin", s(&plain)]));
    assert_eq!(c, 2, "{e}");
    assert!(e.contains("--agent-bin: must be executable"), "{e}");
    let (c, e) = run(world().args(["run", s(&swap), "--in-process", "--agent-bin", s(&plain)]));
    assert_eq!(c, 2, "{e}");
    assert!(e.contains("not --in-process"), "{e}");
    let text = std::fs::read_to_string(scenario("two-agents.toml")).expect("scenario");
    let bad = dir.path("bad.toml");
    std::fs::write(&bad, text.replacen("swap_with = 0\n", "swap_with = 0\nagent_bin = \"plain\"\n", 1)).expect("copy");
    let (c, e) = run(world().args(["run", s(&bad)]));
    assert_eq!(c, 2, "{e}");
    assert!(e.contains("agents[1].agent_bin: must be executable") && e.contains("bad.toml"), "{e}");
    std::fs::set_permissions(&plain, std::fs::Permissions::from_mode(0o700)).expect("chmod");
    let (c, e) = run(world().args(["run", s(&bad), "--in-process"]));
    assert_eq!(c, 2, "{e}");
    assert!(e.contains("agents[1].agent_bin runs the agent as its own process, not --in-process"), "{e}");
}
