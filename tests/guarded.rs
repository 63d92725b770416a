//! End-to-end: the guarded mode (docs/design.md §21) with the real
//! processes. A hijacked agent (a lying process: valid seals, a forged
//! command of 707 m/s² from tick 500) cannot break anyone's safety in the
//! guarded mode, because the world's actuator stage passes every command
//! through the rule at the tick's truth; under the paper's δ the same run
//! collides and runs away. `world check` says whether a scenario is inside
//! the Guarantee, with its exit code. No iceoryx2 files remain.

mod common;

use common::{Scratch, leftovers, run_name, scenario, world};
use serde_json::Value;

/// `file` run with agent 3 hijacked from tick 500 in `mode`; `tag` keeps
/// the run names of tests running at once apart (and short).
fn hijacked(dir: &Scratch, tag: &str, file: &std::path::Path, mode: &str) -> (i32, Value, String) {
    let name = run_name(&format!("g-{tag}-{mode}"));
    let sum = dir.path(&format!("{mode}.json"));
    let out = world()
        .args(["run", file.to_str().unwrap_or_default(), "--safety", mode, "--run-name", &name])
        .args(["--inject", "3:hijack@500", "--duration", "3", "--summary", sum.to_str().unwrap_or_default()])
        .output()
        .expect("world runs");
    let clean = common::wait_for(std::time::Duration::from_secs(3), || leftovers(&name).is_empty());
    assert!(clean, "{:?}", leftovers(&name));
    let v = std::fs::read_to_string(&sum).ok().and_then(|t| serde_json::from_str(&t).ok()).unwrap_or(Value::Null);
    (out.status.code().unwrap_or(-1), v, String::from_utf8_lossy(&out.stderr).into_owned())
}

#[test]
fn a_hijacked_agent_cannot_break_safety_in_the_guarded_mode() {
    let dir = Scratch::new("guarded-hijack");
    let swap = scenario("swap.toml");
    let (code, v, err) = hijacked(&dir, "hj", &swap, "guarded");
    assert_eq!(code, 0, "{err}");
    assert_eq!(v["safety_mode"], "guarded", "{v}");
    assert_eq!((v["safety_violations"].as_u64(), v["certificate_violations"].as_u64()), (Some(0), Some(0)), "{v}");
    assert!(v["runaway"].is_null(), "{v}");
    assert!(v["guard_overrides"].as_u64().is_some_and(|n| n > 0), "the stage replaced forged commands: {v}");
    let (code, v, err) = hijacked(&dir, "hj", &swap, "paper");
    assert_eq!(code, 3, "the paper's δ lets the forged command through: {err}");
    assert!(v["safety_violations"].as_u64().is_some_and(|n| n > 0), "{v}");
}

/// The controls the world's stage replaces are flagged in the truth: a
/// monitor counts them as the world does, on the ticks it saw.
#[test]
fn a_monitor_counts_the_controls_the_world_replaced() {
    let dir = Scratch::new("guarded-flag");
    let name = run_name("g-flag");
    let sum = dir.path("world.json");
    let out = world()
        .args(["run", scenario("swap.toml").to_str().unwrap_or_default(), "--safety", "guarded", "--monitor"])
        .args(["--inject", "3:hijack@500", "--duration", "1.5", "--run-name", &name, "--summary"])
        .arg(&sum)
        .output()
        .expect("world runs");
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    let read = |p: &std::path::Path| -> Value {
        std::fs::read_to_string(p).ok().and_then(|t| serde_json::from_str(&t).ok()).unwrap_or(Value::Null)
    };
    let (w, m) = (read(&sum), read(&sum.with_extension("monitor.json")));
    let (world_count, seen) = (w["guard_overrides"].as_u64().unwrap_or(0), m["guard_overrides"].as_u64().unwrap_or(0));
    assert!(world_count > 0, "the stage replaced the forged commands: {w}");
    assert!(seen > 0 && seen <= world_count, "the monitor saw {seen} of the world's {world_count} flags: {m}");
    if m["lost_samples"] == 0 {
        assert_eq!(seen, world_count, "a monitor that lost no sample saw every flag: {m}");
    }
    assert!(
        common::wait_for(std::time::Duration::from_secs(3), || leftovers(&name).is_empty()),
        "{:?}",
        leftovers(&name)
    );
}

/// A forged command beyond `runaway_control_norm` (707 m/s² against a norm
/// of 500) is, in the guarded mode, one more command for the actuator stage
/// to replace: the run goes on, safe; under the paper's δ it is a runaway
/// that ends the run (docs/design.md §12, §21).
#[test]
fn an_oversize_forged_command_is_replaced_not_a_runaway_in_the_guarded_mode() {
    let dir = Scratch::new("guarded-oversize");
    let file = common::scenario_with_simulation(&dir, "swap.toml", "runaway_control_norm = 500.0");
    let (code, v, err) = hijacked(&dir, "ov", &file, "guarded");
    assert_eq!(code, 0, "{err}");
    assert!(v["runaway"].is_null() && v["safety_violations"] == 0, "{v}");
    let (code, v, err) = hijacked(&dir, "ov", &file, "paper");
    assert_eq!(code, 3, "{err}");
    assert!(!v["runaway"].is_null(), "{v}");
}

/// (scenario, extra flags, exit code, a line the report must hold).
const CHECKS: &[(&str, &[&str], i32, &str)] = &[
    ("jam.toml", &[], 0, "mode guarded; a = 5 m/s², stopping segments ≤ 0.8471 m, speeds ≤ 2.910 m/s): holds"),
    ("two-agents.toml", &["--safety", "guarded"], 3, "agent 1: the guarantee covers double integrators (41) only"),
    ("crossing.toml", &["--safety", "guarded"], 3, "obstacle 0 moves: the guarantee covers static obstacles only"),
    ("flock.toml", &["--safety", "guarded"], 3, "preserved links (connectivity) are outside the guarantee"),
    ("swap.toml", &[], 3, "the safety mode is \"paper\": only the guarded mode guarantees safety for any controller"),
    ("swap.toml", &["--safety", "guarded"], 0, "holds for any nominal controller"),
    ("jam.toml", &["--dt", "0.5"], 3, "agent 0: the guard's reach ℓ = -0.6077 m is not > 0"),
    ("stress.toml", &["--safety", "guarded", "--agents", "32"], 0, "holds for any nominal controller"),
];

#[test]
fn world_check_says_whether_the_guarantee_holds() {
    for (file, extra, code, line) in CHECKS {
        let out = world()
            .args(["check", scenario(file).to_str().unwrap_or_default()])
            .args(*extra)
            .output()
            .expect("world runs");
        let text = String::from_utf8_lossy(&out.stdout);
        assert_eq!(out.status.code(), Some(*code), "{file} {extra:?}: {text}");
        assert!(text.contains(line), "{file} {extra:?}: no {line:?} in {text}");
    }
}

/// A start outside the invariant set (two agents 0.2 m apart with r = 0.3,
/// or a speed above the cap) is named, exit 3.
#[test]
fn world_check_names_a_start_outside_the_invariant_set() {
    let dir = Scratch::new("guarded-start");
    let text = std::fs::read_to_string(scenario("head-on.toml")).expect("scenario");
    let path = dir.path("fast.toml");
    let fast = common::with_safety(&text, "mode = \"guarded\"");
    assert!(fast.contains("[[agents]]"), "head-on has explicit agents");
    let fast = fast.replacen("[[agents]]\n", "[[agents]]\nq = [9.0, 0.0]\n", 1);
    std::fs::write(&path, fast).expect("write");
    let out = world().args(["check", path.to_str().unwrap_or_default()]).output().expect("world runs");
    let report = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(3), "{report}{}", String::from_utf8_lossy(&out.stderr));
    assert!(report.contains("the start is outside the invariant set: agent 0: stopping distance"), "{report}");
}
