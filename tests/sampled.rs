//! End-to-end: the sampled safety mode (docs/design.md §15) against the
//! paper's, in process (deterministic): the r = 1.8 swap, the 20 m/s flock,
//! the paper's two experiments, the near-Assumption-1 indicator, the mode's
//! flag and scenario field, and `world check`'s tick bound.

mod common;

use common::{Scratch, code_json_stderr, scenario, world};
use serde_json::Value;

/// `world ARGS…`: its exit code, stdout as JSON, stderr.
fn run(args: &[&str]) -> (i32, Value, String) {
    code_json_stderr(world().args(args))
}

fn in_process(file: &str, safety: &str) -> (i32, Value, String) {
    let path = scenario(file);
    run(&["run", path.to_str().unwrap_or_default(), "--in-process", "--safety", safety])
}

fn f(v: &Value, k: &str) -> f64 {
    v[k].as_f64().unwrap_or_else(|| panic!("{k} missing in {v}"))
}

fn within_5_percent(got: f64, reference: f64) -> bool {
    (got - reference).abs() <= 0.05 * reference.abs()
}

#[test]
fn the_r18_swap_breaks_in_paper_mode_and_is_safe_in_sampled_mode() {
    let (code, paper, err) = in_process("swap-r1.8.toml", "paper");
    assert_eq!(code, 3, "{err}");
    assert!(paper["safety_violations"].as_u64() > Some(0));
    let (code, sampled, err) = in_process("swap-r1.8.toml", "sampled");
    assert_eq!(code, 0, "{err}");
    assert_eq!(sampled["safety_violations"], 0);
    assert_eq!(sampled["certificate_violations"], 0);
    assert!(f(&sampled, "min_c") > 0.0);
}

#[test]
fn the_indicator_flags_the_r18_swap_before_it_breaks_and_not_the_paper_swap() {
    let (_, s, _) = in_process("swap-r1.8.toml", "paper");
    let broken = s["violations"][0]["tick"].as_u64().expect("a violation");
    let first = s["near_assumption1"]["agents"][0]["first_tick"].as_u64().expect("a flag");
    assert!(first < broken, "flagged at {first}, broke at {broken}");
    let (_, s, _) = in_process("swap.toml", "paper");
    assert_eq!(s["near_assumption1"]["ticks"], 0);
}

#[test]
fn the_fast_flock_runs_away_in_paper_mode_and_is_safe_in_sampled_mode() {
    let (code, s, err) = in_process("flock-fast.toml", "paper");
    assert_eq!(code, 3, "{err}");
    assert!(s["safety_violations"].as_u64() > Some(0) && !s["runaway"].is_null(), "{s}");
    // Sampled: no collision, no constraint breach, no runaway (the paper's
    // certificate, verified from the truth, may still dip: exit 3 then).
    let (_, s, err) = in_process("flock-fast.toml", "sampled");
    assert_eq!(s["safety_violations"], 0, "{err}");
    assert!(s["runaway"].is_null(), "{s}");
    assert!(f(&s, "min_agent_distance") > 0.5 && f(&s, "min_c") > 0.0);
}

#[test]
fn sampled_mode_keeps_the_paper_experiments_figures_within_5_percent() {
    for (file, keys) in [
        ("swap.toml", &["max_goal_error", "min_agent_distance", "min_obstacle_distance"][..]),
        ("flock.toml", &["min_agent_distance", "max_link_distance"][..]),
    ] {
        let (code, paper, err) = in_process(file, "paper");
        assert_eq!(code, 0, "{file}: {err}");
        let (code, sampled, err) = in_process(file, "sampled");
        assert_eq!(code, 0, "{file}: {err}");
        for k in keys {
            let (p, s) = (f(&paper, k), f(&sampled, k));
            assert!(within_5_percent(s, p), "{file} {k}: sampled {s} vs paper {p}");
        }
    }
}

#[test]
fn the_scenario_field_selects_the_mode_and_the_flag_overrides_it() {
    let dir = Scratch::new("sampled-field");
    let text = std::fs::read_to_string(scenario("swap-r1.8.toml")).expect("scenario");
    let path = dir.path("swap-r1.8-sampled.toml");
    std::fs::write(&path, common::with_safety(&text, "mode = \"sampled\"")).expect("write");
    let p = path.to_str().unwrap_or_default();
    let (code, _, err) = run(&["run", p, "--in-process"]);
    assert_eq!(code, 0, "the file's sampled mode: {err}");
    let (code, _, err) = run(&["run", p, "--in-process", "--safety", "paper"]);
    assert_eq!(code, 3, "--safety paper overrides the file: {err}");
}

#[test]
fn an_unknown_mode_is_refused_naming_the_field() {
    let dir = Scratch::new("sampled-bad-mode");
    let text = std::fs::read_to_string(scenario("swap.toml")).expect("scenario");
    let path = dir.path("bad.toml");
    std::fs::write(&path, common::with_safety(&text, "mode = \"continuous\"")).expect("write");
    let (code, _, err) = run(&["run", path.to_str().unwrap_or_default(), "--in-process"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("continuous") && err.contains("paper"), "{err}");
}

#[test]
fn check_reports_the_tick_bound_and_warns_on_the_fast_flock() {
    let check = |file: &str| {
        let out = world()
            .args(["check", scenario(file).to_str().unwrap_or_default(), "--json"])
            .output()
            .expect("world check runs");
        serde_json::from_slice::<Value>(&out.stdout).expect("json")
    };
    let fast = check("flock-fast.toml");
    assert_eq!(fast["dt_bound"]["holds"], false, "{fast}");
    assert!(f(&fast["dt_bound"], "dt_max") < 1e-3);
    let swap = check("swap.toml");
    assert_eq!(swap["dt_bound"]["holds"], true, "{swap}");
    assert!(f(&swap["dt_bound"], "dt_max") > 1e-3);
}

#[test]
fn check_with_a_huge_speed_bound_is_inconclusive_not_vacuous() {
    let out = world()
        .args(["check", scenario("swap.toml").to_str().unwrap_or_default(), "--speed-bound", "1e9"])
        .output()
        .expect("world check runs");
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("inconclusive"), "{text}");
    assert!(!text.contains("holds vacuously"), "{text}");
}

#[test]
fn the_agent_processes_apply_the_mode_of_the_command_line() {
    let run_name = common::run_name("sampled-mp");
    let path = scenario("swap-r1.8.toml");
    let (code, s, err) =
        run(&["run", path.to_str().unwrap_or_default(), "--safety", "sampled", "--run-name", &run_name]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(s["safety_violations"], 0);
    assert!(common::leftovers(&run_name).is_empty(), "{:?}", common::leftovers(&run_name));
}

#[test]
fn the_n64_jam_keeps_every_distance_and_no_runaway_in_sampled_mode() {
    let (_, s, err) = in_process("jam.toml", "sampled");
    assert_eq!(s["ticks"], 60001, "{err}");
    assert_eq!(s["safety_violations"], 0, "{err}");
    assert!(s["runaway"].is_null(), "{s}");
    assert!(f(&s, "min_agent_distance") > 0.3);
    // The indicator saw the jam coming.
    assert!(s["near_assumption1"]["ticks"].as_u64() > Some(0));
}
