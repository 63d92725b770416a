//! End-to-end: the corner cases (docs/design.md §16), in process
//! (deterministic): the exactly symmetric head-on swap and four-way cross
//! stall under the paper's controller and the verifier lists the stalled
//! agents; the right-hand escape brings every agent within 0.1 m of its
//! goal in both safety modes, safely, and does not slow the paper's swap.

mod common;

use std::time::Duration;

use common::{Scratch, leftovers, run_name, scenario, wait_for, world};
use serde_json::Value;

/// The scenario `file` with `[safety] escape` set to `escape`.
fn with_escape(dir: &Scratch, file: &str, escape: &str) -> std::path::PathBuf {
    let text = std::fs::read_to_string(scenario(file)).expect("scenario");
    let text = common::with_safety(&text, &format!("escape = \"{escape}\""));
    let path = dir.path(&format!("{escape}-{file}"));
    std::fs::write(&path, text).expect("write scenario");
    path
}

fn in_process(path: &std::path::Path, safety: &str) -> Value {
    let out = world()
        .args(["run", path.to_str().unwrap_or_default(), "--in-process", "--safety", safety])
        .output()
        .expect("world runs");
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).expect("summary JSON")
}

fn f(v: &Value, k: &str) -> f64 {
    v[k].as_f64().unwrap_or_else(|| panic!("{k} missing in {v}"))
}

#[test]
fn the_paper_controller_stalls_every_agent_of_the_symmetric_corners() {
    for (file, n) in [("head-on.toml", 2), ("cross.toml", 4)] {
        let s = in_process(&scenario(file), "paper");
        let stalled = s["stalled_agents"].as_array().expect("stalled_agents");
        assert_eq!(stalled.len(), n, "{file}: {s}");
        for a in stalled {
            assert!(f(a, "distance_to_goal") > 1.0, "{file}: {a}");
            assert!(a["from_tick"].as_u64() > Some(0), "{file}: {a}");
        }
        assert!(f(&s, "max_goal_error") > 1.0, "{file}");
        assert!(s["time_to_goals"].is_null(), "{file}");
    }
}

#[test]
fn the_right_hand_escape_brings_every_agent_to_its_goal_safely_in_both_modes() {
    let dir = Scratch::new("corners-escape");
    for file in ["head-on.toml", "cross.toml"] {
        let path = with_escape(&dir, file, "right-hand");
        for safety in ["paper", "sampled"] {
            let s = in_process(&path, safety);
            assert!(f(&s, "max_goal_error") < 0.1, "{file} {safety}: {s}");
            assert_eq!(s["safety_violations"], 0, "{file} {safety}");
            assert_eq!(s["certificate_violations"], 0, "{file} {safety}");
            assert!(f(&s, "min_agent_distance") > 0.3, "{file} {safety}");
        }
    }
}

#[test]
fn the_escape_does_not_slow_the_paper_swap() {
    let dir = Scratch::new("corners-swap");
    let plain = in_process(&scenario("swap.toml"), "paper");
    let escaped = in_process(&with_escape(&dir, "swap.toml", "right-hand"), "paper");
    let (t0, t1) = (f(&plain, "time_to_goals"), f(&escaped, "time_to_goals"));
    assert!(t1 <= t0, "time to goals {t1} s with the escape, {t0} s without");
    assert_eq!(escaped["safety_violations"], 0);
}

#[test]
fn agent_processes_escape_as_the_in_process_run_does() {
    let dir = Scratch::new("corners-procs");
    let path = with_escape(&dir, "head-on.toml", "right-hand");
    let name = run_name("corners-head-on");
    let out =
        world().args(["run", path.to_str().unwrap_or_default(), "--run-name", &name]).output().expect("world runs");
    let clean = wait_for(Duration::from_secs(3), || leftovers(&name).is_empty());
    assert!(clean, "iceoryx2 files left by run {name}: {:?}", leftovers(&name));
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    let procs: Value = serde_json::from_slice(&out.stdout).expect("summary JSON");
    let alone = in_process(&path, "paper");
    assert!(f(&procs, "max_goal_error") < 0.1, "{procs}");
    assert_eq!(procs["time_to_goals"], alone["time_to_goals"]);
}
