//! What a user meets first: the README's main job with nothing but the world
//! binary, `world check`'s region and exit code, what a monitor says while it
//! waits, `monitor plot` naming the file the user typed, and the ticks outside
//! the safe set counted beside the margin's minimum.

mod common;

use std::process::{Command, Output, Stdio};

use common::{Scratch, json, leftovers, monitor, processes_of, run_name, scenario, wait_for, world};

fn run(cmd: &mut Command) -> (i32, String, String) {
    let Output { status, stdout, stderr } = cmd.stdin(Stdio::null()).output().expect("the binary starts");
    (status.code().unwrap_or(-1), String::from_utf8_lossy(&stdout).into(), String::from_utf8_lossy(&stderr).into())
}

#[test]
fn the_main_job_needs_only_the_world_binary_and_writes_under_runs() {
    let dir = Scratch::new("newcomer-alone");
    // The world binary alone in a folder: no `agent` or `monitor` beside it.
    let exe = dir.path("world");
    common::install_executable(std::path::Path::new(env!("CARGO_BIN_EXE_world")), &exe, 0o700);
    let name = run_name("alone");
    let (code, _, err) = run(common::binary(&exe).current_dir(&dir.0).args([
        "run",
        scenario("swap.toml").to_str().unwrap(),
        "--monitor",
        "--summary",
        "runs/swap.json",
        "--duration",
        "2",
        "--run-name",
        &name,
    ]));
    assert_eq!(code, 0, "{err}");
    let (w, m) = (json(&dir.path("runs/swap.json")), json(&dir.path("runs/swap.monitor.json")));
    assert_eq!(w["verdict"], "safe", "{w}");
    assert_eq!(m["verdict"], "safe", "the spawned monitor ran: {m}");
    // A lockstep world does not wait for its monitor: one that falls behind
    // skips ticks and counts them, so seen + lost is every tick.
    let seen_and_lost = m["ticks"].as_u64().unwrap() + m["lost_samples"].as_u64().unwrap();
    assert_eq!(seen_and_lost, 2001, "the monitor accounted for every tick: {m}");
    assert_eq!(w["ticks"], 2001);
    assert!(leftovers(&name).is_empty(), "{:?}", leftovers(&name));
    assert!(wait_for(std::time::Duration::from_secs(5), || processes_of(&name).is_empty()), "children left");
}

#[test]
fn world_check_exits_3_when_kappa_fails_and_the_region_is_an_option() {
    let swap = scenario("swap.toml");
    let (code, out, err) = run(world().args(["check", swap.to_str().unwrap()]));
    assert_eq!(code, 3, "κ = 8 fails near the disc edge: {out}{err}");
    assert!(out.contains("‖p_i‖ ≤ 3.00 m") && out.contains("fails somewhere in the region (exit 3)"), "{out}");
    // The README's figure: 6.1 for the head-on agent within ‖p‖ ≤ 2.
    let (code, out, err) = run(world().args(["check", swap.to_str().unwrap(), "--position-bound", "2"]));
    assert_eq!(code, 0, "{out}{err}");
    assert!(out.contains("‖p_i‖ ≤ 2.00 m") && out.contains("agent: κ > 6.1"), "{out}");
    assert!(out.contains("κ = 8: passes over the region"), "{out}");
    let (code, out, _) =
        run(world().args(["check", swap.to_str().unwrap(), "--position-bound", "2", "--speed-bound", "0.5", "--json"]));
    let v: serde_json::Value = serde_json::from_str(&out).expect("JSON");
    assert_eq!((v["position_bound"].as_f64(), v["speed_bound"].as_f64()), (Some(2.0), Some(0.5)), "{v}");
    assert_eq!(code, if v["passes"] == true { 0 } else { 3 });
    for bad in ["0", "-1", "nan"] {
        let flag = format!("--position-bound={bad}");
        let (code, _, err) = run(world().args(["check", swap.to_str().unwrap(), &flag]));
        assert_eq!(code, 2, "--position-bound {bad}: {err}");
        assert!(err.contains("--position-bound must be finite and > 0"), "{err}");
    }
}

#[test]
fn a_monitor_without_a_world_says_at_once_what_it_waits_for() {
    let name = run_name("nobody");
    let (code, _, err) = run(monitor().args(["--run-name", &name, "--headless", "--wait-s", "0.3"]));
    assert_eq!(code, 1, "{err}");
    let first = err.lines().next().unwrap_or_default();
    assert!(first.contains(&format!("waiting for run {name:?}")) && first.contains("Ctrl-C to stop"), "{err}");
    assert!(first.contains(&format!("world run SCENARIO --run-name {name}")), "{first}");
    assert!(err.contains("no world is running run"), "then the timeout: {err}");
    assert!(leftovers(&name).is_empty(), "{:?}", leftovers(&name));
}

#[test]
fn monitor_plot_names_the_file_the_user_typed() {
    let dir = Scratch::new("newcomer-plot");
    let nope = dir.path("nope.csv");
    let (code, _, err) =
        run(monitor().args(["plot", nope.to_str().unwrap(), "--out", dir.path("out").to_str().unwrap()]));
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("nope.csv:") && !err.contains("meta.json"), "blames the CSV: {err}");
    std::fs::write(&nope, "tick,t,agent\n").unwrap();
    let (code, _, err) =
        run(monitor().args(["plot", nope.to_str().unwrap(), "--out", dir.path("out").to_str().unwrap()]));
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("nope.csv: no sidecar") && err.contains("nope.csv.meta.json"), "{err}");
}

#[test]
fn ticks_outside_the_safe_set_are_counted_beside_the_margin_minimum() {
    let dir = Scratch::new("newcomer-undefined");
    let sum = dir.path("r18.json");
    let (code, _, err) = run(world().args([
        "run",
        scenario("swap-r1.8.toml").to_str().unwrap(),
        "--in-process",
        "--summary",
        sum.to_str().unwrap(),
    ]));
    assert_eq!(code, 3, "{err}");
    let v = json(&sum);
    let undefined = v["certificate_undefined_ticks"].as_u64().expect("the count");
    assert!(undefined > 0 && undefined <= v["certificate_violations"].as_u64().unwrap(), "{v}");
    assert!(v["min_certificate_margin"].as_f64().is_some_and(|m| m > 0.0), "defined ticks keep a minimum: {v}");
    assert!(err.contains(&format!("(where H > 0; undefined at {undefined} ticks)")), "{err}");
    let safe = dir.path("swap.json");
    let (code, _, err) = run(world().args([
        "run",
        scenario("swap.toml").to_str().unwrap(),
        "--in-process",
        "--summary",
        safe.to_str().unwrap(),
    ]));
    assert_eq!(code, 0, "{err}");
    assert_eq!(json(&safe)["certificate_undefined_ticks"], 0);
}

#[test]
fn a_monitor_says_from_which_tick_its_figures_count() {
    let dir = Scratch::new("newcomer-since");
    let name = run_name("since");
    let _world = common::spawn_realtime(&name, "2", &[]);
    let sum = dir.path("monitor.json");
    let (code, _, err) =
        run(monitor().args(["--run-name", &name, "--headless", "--wait-s", "20", "--summary", sum.to_str().unwrap()]));
    assert_eq!(code, 0, "{err}");
    let v = json(&sum);
    let (a, b, n) = (v["first_tick"].as_u64().unwrap(), v["last_tick"].as_u64().unwrap(), v["ticks"].as_u64().unwrap());
    assert!(err.contains(&format!("the run ended; figures over ticks {a}–{b} ({n} seen)")), "{err}");
    assert!(err.contains(&format!("undefined at {} ticks", v["certificate_undefined_ticks"])), "{err}");
    for line in err.lines().filter(|l| l.starts_with("monitor: tick")) {
        assert!(line.contains(&format!("min since tick {a}:")) && line.contains("| now: d "), "{line}");
    }
    assert!(wait_for(std::time::Duration::from_secs(10), || leftovers(&name).is_empty()), "{:?}", leftovers(&name));
}
