//! Sampled mode under a large injected delay (docs/design.md §18): the
//! swap's real processes at 1 kHz, every agent holding its reply 100 ms.
//! The paper's δ meets an obstacle; the sampled rule, which measures each
//! sample's age and each command's hold from the ticks it reads, keeps every
//! distance above r.
//!
//! The verdicts do not depend on the machine's speed in the direction that
//! matters: a loaded machine only makes the real delay longer, which makes
//! the paper's run collide sooner, and the sampled agents measure whatever
//! delay they get.

mod common;

use common::{Scratch, leftovers, run_name, scenario, world};
use serde::Deserialize;

/// The injected delay [µs]: 100 ticks at 1 kHz.
const DELAY_US: &str = "100000";

/// r of scenarios/swap.toml [m].
const R: f64 = 0.3;

/// What these tests read of one `world stress --json` row.
#[derive(Debug, Deserialize)]
struct Row {
    delay_us: f64,
    ticks: u64,
    min_agent_distance: Option<f64>,
    min_obstacle_distance: Option<f64>,
    safety_violations: u64,
    certificate_violations: u64,
    runaway: Option<serde_json::Value>,
    safety_held: bool,
}

/// `world stress` on the swap at 1 kHz with 100 ms of delay for
/// `duration` [s] in safety mode `mode`: its row (one delay, so the JSON
/// is the row itself) and the exit code.
fn swap_under_delay(test: &str, mode: &str, duration: &str) -> (Row, i32) {
    let run = run_name(test);
    let out = world()
        .arg("stress")
        .arg(scenario("swap.toml"))
        .args(["--run-name", &run, "--rate-hz", "1000", "--delay-us", DELAY_US, "--floor-s", "0.2"])
        .args(["--duration", duration, "--safety", mode, "--json"])
        .output()
        .expect("world runs");
    assert!(leftovers(&run).is_empty(), "the run left {:?}", leftovers(&run));
    let stdout = String::from_utf8_lossy(&out.stdout);
    let row: Row = serde_json::from_str(&stdout).unwrap_or_else(|e| {
        panic!("not a stress row ({e}): {stdout}\nstderr: {}", String::from_utf8_lossy(&out.stderr))
    });
    assert_eq!(row.delay_us, 100_000.0);
    (row, out.status.code().unwrap_or(-1))
}

#[test]
fn sampled_mode_keeps_the_swap_apart_under_100_ms_of_delay() {
    let (row, code) = swap_under_delay("delay-sampled", "sampled", "5");
    assert_eq!(row.ticks, 5001, "the whole run: {row:?}");
    assert_eq!(row.safety_violations, 0, "{row:?}");
    assert!(row.runaway.is_none() && row.safety_held, "{row:?}");
    let (agents, obstacles) = (row.min_agent_distance.expect("agents"), row.min_obstacle_distance.expect("obst."));
    assert!(agents > R && obstacles > R, "min distances {agents}, {obstacles} against r = {R}");
    // The paper's certificate (23) is not what sampled mode enforces: the
    // exit code says whether it held.
    let expected = if row.certificate_violations > 0 { 3 } else { 0 };
    assert_eq!(code, expected, "{row:?}");
}

#[test]
fn paper_mode_meets_an_obstacle_under_100_ms_of_delay() {
    let (row, code) = swap_under_delay("delay-paper", "paper", "5");
    assert!(row.safety_violations > 0, "{row:?}");
    assert!(!row.safety_held, "{row:?}");
    let closest = row.min_agent_distance.expect("agents").min(row.min_obstacle_distance.expect("obstacles"));
    assert!(closest < R, "closest {closest} against r = {R}");
    assert_eq!(code, 3, "a violation exits 3");
}

#[test]
fn lockstep_agents_are_on_time_so_sampled_mode_is_the_in_process_run_byte_for_byte() {
    // The in-process run never has an age or a hold; the agent processes in
    // lockstep must estimate age 0, hold 1 and so compute the same. The
    // r = 1.8 swap passes its critical instant (t = 10.33 s) within 11 s.
    let dir = Scratch::new("delay-lockstep");
    let run = run_name("delay-lockstep");
    let record = |name: &str, extra: &[&str]| {
        let path = dir.path(name);
        let out = world()
            .arg("run")
            .arg(scenario("swap-r1.8.toml"))
            .args(["--safety", "sampled", "--duration", "11", "--record"])
            .arg(&path)
            .args(extra)
            .output()
            .expect("world runs");
        assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
        std::fs::read(&path).expect("recording")
    };
    let processes = record("multi.csv", &["--run-name", &run]);
    assert!(leftovers(&run).is_empty(), "the run left {:?}", leftovers(&run));
    let in_process = record("in-process.csv", &["--in-process"]);
    assert!(processes.len() > 1_000_000, "a whole recording: {} bytes", processes.len());
    assert!(processes == in_process, "the recordings differ");
}
