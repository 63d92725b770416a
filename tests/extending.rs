//! Bringing one's own agent program and model (docs/extending.md): a user
//! program started as agents (`--agent-bin`, `agent_bin`), the examples
//! run as real processes with a monitor attached, and the bad inputs.

mod common;

use std::os::unix::fs::PermissionsExt as _;
use std::path::{Path, PathBuf};

use common::{Scratch, assert_clean, code_and_stderr, json, nominal_at_start, run_name, scenario, world};
use serde_json::Value;

fn s(p: &Path) -> &str {
    p.to_str().unwrap_or_default()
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
    common::install_script(&script, &exe);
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
    let (c, e) = code_and_stderr(
        world()
            .args(["run", s(sc), "--run-name", name, "--monitor", "--summary", s(&sum), "--duration", "2"])
            .args(extra),
    );
    assert_eq!(c, 0, "{e}");
    (c, e, json(&sum), json(&dir.path("run.monitor.json")))
}

fn assert_safe(summary: &Value) {
    assert_eq!(summary["verdict"], "safe", "{summary}");
    assert_eq!(summary["safety_violations"], 0, "{summary}");
    assert!(summary["min_certificate_margin"].as_f64().is_some_and(|m| m > 0.0), "{summary}");
}

/// `--agent-bin PATH` starts PATH as every agent with the agents' contract
/// (`--run-name=NAME --id=I --key-from-stdin`, the key on stdin): the run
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
        let want = format!("--run-name={name} --id={i} --key-from-stdin");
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
    assert_eq!(started(&dir), [format!("--run-name={name} --id=0 --key-from-stdin")]);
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
    let (c, e) = code_and_stderr(world().args(["run", s(&swap), "--agent-bin", s(&dir.path("missing"))]));
    assert_eq!(c, 2, "{e}");
    assert!(e.contains("--agent-bin: must be an existing program"), "{e}");
    let (c, e) = code_and_stderr(world().args(["run", s(&swap), "--agent-bin", s(&plain)]));
    assert_eq!(c, 2, "{e}");
    assert!(e.contains("--agent-bin: must be executable"), "{e}");
    let (c, e) = code_and_stderr(world().args(["run", s(&swap), "--in-process", "--agent-bin", s(&plain)]));
    assert_eq!(c, 2, "{e}");
    assert!(e.contains("not --in-process"), "{e}");
    let text = std::fs::read_to_string(scenario("two-agents.toml")).expect("scenario");
    let bad = dir.path("bad.toml");
    std::fs::write(&bad, text.replacen("swap_with = 0\n", "swap_with = 0\nagent_bin = \"plain\"\n", 1)).expect("copy");
    let (c, e) = code_and_stderr(world().args(["run", s(&bad)]));
    assert_eq!(c, 2, "{e}");
    assert!(e.contains("agents[1].agent_bin: must be executable") && e.contains("bad.toml"), "{e}");
    std::fs::set_permissions(&plain, std::fs::Permissions::from_mode(0o700)).expect("chmod");
    let (c, e) = code_and_stderr(world().args(["run", s(&bad), "--in-process"]));
    assert_eq!(c, 2, "{e}");
    assert!(e.contains("agents[1].agent_bin runs the agent as its own process, not --in-process"), "{e}");
}

/// An example program built beside the binaries (`cargo test` builds the
/// examples into the target folder's `examples/`).
fn example(name: &str) -> PathBuf {
    let bin = Path::new(env!("CARGO_BIN_EXE_world"));
    let exe = bin.parent().expect("the target folder").join("examples").join(name);
    assert!(
        exe.is_file(),
        "{} missing: `cargo test --workspace` builds the examples (or: cargo build --release --examples)",
        exe.display()
    );
    exe
}

/// examples/custom_agent.rs as every agent of the swap, with a monitor: safe
/// by the world's and the monitor's count, positive certificate margin, and
/// the recorded û is the example's swirl, not the swap's (43).
#[test]
fn the_custom_agent_example_runs_safe_with_its_own_nominal() {
    let dir = Scratch::new("ext-custom-agent");
    let name = run_name("ext-agent");
    let csv = dir.path("run.csv");
    let exe = example("custom_agent");
    let (_, _, world_summary, monitor_summary) =
        monitored_run(&dir, &scenario("swap.toml"), &name, &["--agent-bin", s(&exe), "--record", s(&csv)]);
    assert_safe(&world_summary);
    assert_safe(&monitor_summary);
    // Agent 0 starts at rest at (1.6, 0) with goal (−1.6, 0): e = (3.2, 0),
    // û = −k_p e + k_s J e = (−0.8·3.2, 0.4·3.2); the swap's would be (−3.2, 0).
    let (ux, uy) = nominal_at_start(&csv, 0);
    assert!((ux + 0.8 * 3.2).abs() < 1e-12 && (uy - 0.4 * 3.2).abs() < 1e-12, "û = ({ux}, {uy})");
    assert_clean(&name);
}

/// What a user's controller is handed is only what is within R: the
/// example's node logs every entity of every sample its controller gets,
/// and none is at d ≥ R (the swap starts with antipodes 3.2 m apart, so
/// some are out of range; the library has no other input).
#[test]
fn a_user_controller_never_sees_an_entity_at_or_beyond_r() {
    let dir = Scratch::new("ext-within-r");
    let name = run_name("ext-within-r");
    let logs = dir.path("logs");
    std::fs::create_dir_all(&logs).expect("logs");
    let exe = example("custom_agent");
    let (c, e) = code_and_stderr(
        world().args(["run", s(&scenario("swap.toml")), "--run-name", &name, "--duration", "3"]).args([
            "--agent-bin",
            s(&exe),
            "--sensing-log-dir",
            s(&logs),
            "--summary",
            s(&dir.path("run.json")),
        ]),
    );
    assert_eq!(c, 0, "{e}");
    let (mut entities, mut ticks) = (0, 0);
    for i in 0..8 {
        let text = std::fs::read_to_string(logs.join(format!("agent-{i}.csv"))).expect("agent log");
        for line in text.lines() {
            let f: Vec<&str> = line.split(',').collect();
            match f[1] {
                "entity" => {
                    let d: f64 = f[3].parse().expect("distance");
                    assert!(d < 2.0, "agent {i} was handed entity {} at d = {d} ≥ R = 2", f[2]);
                    entities += 1;
                }
                "tick" => ticks += 1,
                other => panic!("unexpected entry {other}"),
            }
        }
    }
    assert!(ticks >= 8 * 3000 && entities > 0, "{ticks} ticks, {entities} entities logged");
    // At t = 0 each agent has 7 others and 3 obstacles; fewer were handed.
    let first = std::fs::read_to_string(logs.join("agent-0.csv")).expect("log");
    let at_start = first.lines().take_while(|l| !l.starts_with("0,tick")).count();
    assert!(at_start < 10, "agent 0 at t = 0 was handed {at_start} of 10 entities");
    assert_clean(&name);
}

/// examples/custom_model.toml, beside the example.
fn custom_model_scenario() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("examples/custom_model.toml")
}

/// examples/custom_model/ registers "fading_thrust" and is the world:
/// in-process and as real processes (its own agents and a monitor) the
/// swap with the user's model is safe with a positive certificate margin,
/// and both runs agree.
#[test]
fn the_custom_model_example_runs_safe_in_process_and_multi_process() {
    let dir = Scratch::new("ext-custom-model");
    let exe = example("custom_model");
    let sc = custom_model_scenario();
    let ip = dir.path("ip.json");
    let (c, e) = code_and_stderr(common::binary(&exe).args([
        "run",
        s(&sc),
        "--in-process",
        "--duration",
        "4",
        "--summary",
        s(&ip),
    ]));
    assert_eq!(c, 0, "{e}");
    let in_process = json(&ip);
    assert_safe(&in_process);
    let name = run_name("ext-model");
    let sum = dir.path("run.json");
    let (c, e) = code_and_stderr(common::binary(&exe).args([
        "run",
        s(&sc),
        "--run-name",
        &name,
        "--monitor",
        "--duration",
        "4",
        "--summary",
        s(&sum),
    ]));
    assert_eq!(c, 0, "{e}");
    let (multi, monitor) = (json(&sum), json(&dir.path("run.monitor.json")));
    assert_safe(&multi);
    assert_safe(&monitor);
    assert_eq!(multi["min_agent_distance"], in_process["min_agent_distance"], "lockstep = in-process");
    assert_clean(&name);
}

/// Without the registration (the plain `world`), the user's kind is bad
/// input: exit 2 naming the file, the field and the known kinds.
#[test]
fn an_unregistered_kind_is_bad_input_naming_the_known_ones() {
    let (c, e) = code_and_stderr(world().args(["run", s(&custom_model_scenario()), "--in-process"]));
    assert_eq!(c, 2, "{e}");
    for part in
        ["custom_model.toml", "dynamics", "unknown variant `fading_thrust`", "`double_integrator`", "`quadratic_drag`"]
    {
        assert!(e.contains(part), "{part:?} in {e}");
    }
}

/// docs/extending.md §2's program (examples/to_goal.rs, as printed there)
/// as every agent of the swap: the command the section gives
/// (`--safety guarded`, with a monitor) is safe by the world's and the
/// monitor's count and the guarded invariant holds at every tick; the same
/// program under the paper's δ (21) breaks safety within 3 s (the issue's
/// measurement: c = −0.18 at t = 0.685 s), so the guard is what makes it safe.
#[test]
fn the_extending_example_is_safe_as_written_and_unsafe_under_the_papers_delta() {
    let dir = Scratch::new("ext-to-goal");
    let exe = example("to_goal");
    let name = run_name("ext-to-goal");
    let sum = dir.path("run.json");
    let (c, e) = code_and_stderr(
        world()
            .args(["run", s(&scenario("swap.toml")), "--safety", "guarded", "--run-name", &name, "--monitor"])
            .args(["--agent-bin", s(&exe), "--summary", s(&sum), "--duration", "3"]),
    );
    assert_eq!(c, 0, "{e}");
    for summary in [json(&sum), json(&dir.path("run.monitor.json"))] {
        assert_eq!(summary["verdict"], "safe", "{summary}");
        assert_eq!(summary["safety_mode"], "guarded", "{summary}");
        assert_eq!(
            (summary["safety_violations"].as_u64(), summary["certificate_violations"].as_u64()),
            (Some(0), Some(0))
        );
    }
    assert_clean(&name);
    let paper = run_name("ext-to-goal-paper");
    let (c, e) = code_and_stderr(
        world().args(["run", s(&scenario("swap.toml")), "--safety", "paper", "--run-name", &paper]).args([
            "--agent-bin",
            s(&exe),
            "--summary",
            s(&dir.path("paper.json")),
            "--duration",
            "3",
        ]),
    );
    assert_eq!(c, 3, "the paper's δ with this controller: {e}");
    assert!(json(&dir.path("paper.json"))["safety_violations"].as_u64().is_some_and(|v| v > 0));
    assert_clean(&paper);
}
