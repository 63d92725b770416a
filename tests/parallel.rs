//! The in-process per-agent stage on worker threads (docs/runtime.md §22):
//! one thread and two record the same bytes and the same summary, a
//! runaway is the same agent at the same tick, and the thread count is a
//! checked flag. Every scenario has at least the parallel threshold of
//! agents, and each run's report says how many ticks ran in parallel, so
//! the comparison cannot pass with the parallel path untaken.

mod common;

use std::path::Path;

use common::{PAPER_BARRIER, Scratch, world};
use safeswarm_world::parallel::PARALLEL_MIN_AGENTS;
use serde_json::Value;

/// Agents of every scenario here: the parallel path's threshold (at least 256).
const N: usize = if PARALLEL_MIN_AGENTS > 256 { PARALLEL_MIN_AGENTS } else { 256 };

/// N agents at random (seed 7, 0.6 m apart, inside r0 so δ is active from
/// the start) swapping through the origin for 0.2 s (201 ticks), with the
/// given runaway bound on ‖u‖ [m/s²].
fn random_scenario(dir: &Scratch, name: &str, runaway_control_norm: f64) -> std::path::PathBuf {
    let extent = (N as f64).sqrt() * 1.2;
    let text = format!(
        r#"name = "{name}"
dim = 2
[simulation]
duration = 0.2
runaway_control_norm = {runaway_control_norm}
{PAPER_BARRIER}
[defaults]
dynamics = {{ model = "double_integrator" }}
constraint = {{ kind = "disc", radius = {radius} }}
nominal = {{ kind = "swap", k1 = 0.1, k2 = 0.6 }}
[placement]
kind = "random"
count = {N}
seed = 7
extent = {extent}
min_spacing = 0.6
"#,
        radius = extent * 2.0
    );
    let path = dir.path(&format!("{name}.toml"));
    std::fs::write(&path, text).expect("the scenario is written");
    path
}

/// What one in-process run left: exit code, summary (without its wall
/// time), recording bytes (CSV and sidecar) and stderr.
struct Run {
    code: i32,
    summary: Value,
    recording: Vec<u8>,
    meta: Vec<u8>,
    stderr: String,
}

fn run(scenario: &Path, dir: &Scratch, threads: &str) -> Run {
    let (summary, record) = (dir.path(&format!("t{threads}.json")), dir.path(&format!("t{threads}.csv")));
    let out = world()
        .args(["run", scenario.to_str().expect("a UTF-8 path"), "--in-process", "--threads", threads])
        .arg("--summary")
        .arg(&summary)
        .arg("--record")
        .arg(&record)
        .output()
        .expect("the world starts");
    let mut value: Value = serde_json::from_slice(&std::fs::read(&summary).expect("a summary")).expect("JSON");
    value.as_object_mut().expect("an object").remove("wall_time").expect("a wall time");
    Run {
        code: out.status.code().unwrap_or(-1),
        summary: value,
        recording: std::fs::read(&record).expect("a recording"),
        meta: std::fs::read(format!("{}.meta.json", record.display())).expect("a sidecar"),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
    }
}

/// The same run with 1 and 2 threads; the 2-thread one must have run
/// `parallel` of its ticks on the pool (the 1-thread one none).
fn both(scenario: &Path, dir: &Scratch, parallel: &str) -> (Run, Run) {
    let one = run(scenario, dir, "1");
    let two = run(scenario, dir, "2");
    assert!(one.stderr.contains("in-process: 1 thread(s); 0 of "), "{}", one.stderr);
    assert!(two.stderr.contains(&format!("in-process: 2 thread(s); {parallel} ticks")), "{}", two.stderr);
    assert_eq!(one.code, two.code, "1 thread: {}\n2 threads: {}", one.stderr, two.stderr);
    assert_eq!(one.summary, two.summary);
    assert!(one.recording == two.recording, "the recordings differ");
    assert_eq!(one.meta, two.meta);
    (one, two)
}

#[test]
fn one_and_two_threads_record_the_same_bytes() {
    let dir = Scratch::new("parallel-same");
    let scenario = random_scenario(&dir, "parallel-same", 1e6);
    let (one, _) = both(&scenario, &dir, "201 of 201");
    assert_eq!(one.code, 0, "{}", one.stderr);
    assert_eq!(one.summary["ticks"], 201);
    assert_eq!(one.summary["safety_violations"], 0);
    // δ was active: the parallel path computed the safety terms, not zeros.
    assert!(one.summary["max_control_norm"].as_f64().is_some_and(|u| u > 0.0), "{:?}", one.summary);
}

#[test]
fn a_runaway_is_the_same_agent_at_the_same_tick_with_two_threads() {
    let dir = Scratch::new("parallel-runaway");
    // Agents 3, 11, 122, 128 and more start with ‖u‖ > 4 m/s², in the jobs
    // of different workers: the first in index order must be reported, as
    // sequentially.
    let scenario = random_scenario(&dir, "parallel-runaway", 4.0);
    let one = run(&scenario, &dir, "1");
    let runaway = &one.summary["runaway"];
    let tick = runaway["tick"].as_u64().unwrap_or_else(|| panic!("no runaway: {:?}", one.summary));
    let (one, _) = both(&scenario, &dir, &format!("{} of {tick}", tick + 1));
    assert_eq!(runaway["agents"], serde_json::json!([3]), "{:?}", one.summary);
    assert_ne!(one.code, 0, "{}", one.stderr);
    assert!(one.stderr.contains("runaway: agent"), "{}", one.stderr);
}

#[test]
fn a_thread_count_out_of_bounds_or_without_in_process_exits_2() {
    let dir = Scratch::new("parallel-flags");
    let scenario = random_scenario(&dir, "parallel-flags", 1e6);
    let path = scenario.to_str().expect("a UTF-8 path");
    for (args, names) in [
        (vec!["--in-process", "--threads", "0"], "--threads"),
        (vec!["--in-process", "--threads", "257"], "--threads"),
        (vec!["--threads", "2"], "--in-process"),
    ] {
        let out = world().args(["run", path]).args(&args).output().expect("the world starts");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(names), "{args:?}: {err}");
    }
}
