//! Sampled mode under a large injected delay (docs/design.md §18, §20): the
//! swap's real processes at 1 kHz, every agent holding its reply 100 ms,
//! also with uniform jitter on top, and the crossing's moving obstacles
//! with heavy-tailed jitter. The paper's δ meets an obstacle; the sampled
//! rule, which measures each sample's age and each command's hold from the
//! ticks it reads and shares each pair's budget with the other agent of the
//! pair, keeps every distance above r, together with the world's check of
//! every late or held command against (S1) on the truth (docs/design.md
//! §20, (S16)): under this delay every command is late.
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

/// r of scenarios/swap.toml and scenarios/crossing.toml [m].
const R: f64 = 0.3;

/// What these tests read of one `world stress --json` row.
#[derive(Debug, Deserialize)]
struct Row {
    delay_us: f64,
    ticks: u64,
    min_agent_distance: Option<f64>,
    min_obstacle_distance: Option<f64>,
    /// The smallest c_i of any agent (absent from a summary read here).
    min_c: Option<f64>,
    safety_violations: u64,
    certificate_violations: u64,
    runaway: Option<serde_json::Value>,
    safety_held: bool,
    faults: Vec<Fault>,
}

/// A fault event of the row.
#[derive(Debug, Deserialize)]
struct Fault {
    kind: String,
    agents: Vec<usize>,
}

/// `world stress` on `file` at 1 kHz with 100 ms of delay (and `extra`
/// arguments, e.g. jitter) for `duration` [s] in safety mode `mode`: its
/// row (one delay, so the JSON is the row itself) and the exit code.
fn under_delay(test: &str, file: &str, mode: &str, duration: &str, extra: &[&str]) -> (Row, i32) {
    let (row, code) =
        stress_row(test, file, &[&["--delay-us", DELAY_US, "--safety", mode, "--duration", duration], extra].concat());
    assert_eq!(row.delay_us, 100_000.0);
    (row, code)
}

/// `world stress` on `file` at 1 kHz with `args` (a delay, the mode, the
/// duration): its row and the exit code.
fn stress_row(test: &str, file: &str, args: &[&str]) -> (Row, i32) {
    let run = run_name(test);
    let out = world()
        .arg("stress")
        .arg(scenario(file))
        .args(["--run-name", &run, "--rate-hz", "1000", "--floor-s", "0.2", "--json"])
        .args(args)
        .output()
        .expect("world runs");
    assert!(leftovers(&run).is_empty(), "the run left {:?}", leftovers(&run));
    let stdout = String::from_utf8_lossy(&out.stdout);
    let row: Row = serde_json::from_str(&stdout).unwrap_or_else(|e| {
        panic!("not a stress row ({e}): {stdout}\nstderr: {}", String::from_utf8_lossy(&out.stderr))
    });
    (row, out.status.code().unwrap_or(-1))
}

/// The swap under 100 ms of delay for `duration` [s].
fn swap_under_delay(test: &str, mode: &str, duration: &str) -> (Row, i32) {
    under_delay(test, "swap.toml", mode, duration, &[])
}

/// Jitter on top of the delay, uniform on [0, 80 ms]: every reply 100–180
/// ms late, short of the 200 ticks of silence that make an agent hung (a
/// loaded machine may still get there: the world then takes it over).
const UNIFORM_80_MS: [&str; 4] = ["--jitter-us", "80000", "--jitter", "uniform"];

/// Heavy-tailed jitter on top of the delay: Pareto, mean 50 ms, up to 5 s.
const PARETO_50_MS: [&str; 4] = ["--jitter-us", "50000", "--jitter", "pareto"];

/// A sampled-mode run of `ticks` ticks kept every distance above r and
/// every constraint. Its exit code says whether the paper's certificate
/// (23), which sampled mode does not enforce, held (3 if not), else whether
/// an agent was silent for 200 ticks (a reply 200 ms late: the delay and a
/// jitter draw of over 100 ms) and the world took it over (4).
fn assert_kept_apart(row: &Row, code: i32, ticks: u64) {
    assert_eq!(row.ticks, ticks, "the whole run: {row:?}");
    assert_eq!(row.safety_violations, 0, "{row:?}");
    assert!(row.runaway.is_none() && row.safety_held, "{row:?}");
    let (agents, obstacles) = (row.min_agent_distance.expect("agents"), row.min_obstacle_distance.expect("obst."));
    assert!(agents > R && obstacles > R, "min distances {agents}, {obstacles} against r = {R}");
    assert!(row.faults.iter().all(|f| f.kind == "agent_hung"), "only a silent agent is a fault here: {row:?}");
    assert_eq!(code, expected_code(row), "{row:?}");
}

/// The exit code of a sampled run that stayed safe: 3 when the paper's
/// certificate (23), which sampled mode does not enforce, broke, else 4
/// when an agent was taken over, else 0.
fn expected_code(row: &Row) -> i32 {
    if row.certificate_violations > 0 {
        3
    } else if row.faults.is_empty() {
        0
    } else {
        4
    }
}

#[test]
fn sampled_mode_keeps_the_swap_apart_under_100_ms_of_delay() {
    let (row, code) = swap_under_delay("delay-sampled", "sampled", "5");
    assert_kept_apart(&row, code, 5001);
}

/// Before the shared floor (S14) every run of this collided (6 of 6).
#[test]
fn sampled_mode_keeps_the_swap_apart_under_delay_and_jitter() {
    let (row, code) = under_delay("delay-jitter", "swap.toml", "sampled", "5", &UNIFORM_80_MS);
    assert_kept_apart(&row, code, 5001);
}

/// Moving obstacles cross the swap under heavy-tailed jitter: draws of
/// over 100 ms (replies 200 ms late) silence agents for 200 ticks, and the
/// world takes them over, running the same sampled rule from the truth
/// (seven of the eight within 5 s: the draws are seeded per agent) while
/// the others go on late. With the shared floor (S14) alone this still
/// collided (6 of 6 runs), the least-deep choice (S15) keeps it apart.
#[test]
fn sampled_mode_keeps_the_crossing_apart_under_delay_and_heavy_tailed_jitter() {
    let (row, code) = under_delay("delay-crossing", "crossing.toml", "sampled", "5", &PARETO_50_MS);
    assert_kept_apart(&row, code, 5001);
    let hung: std::collections::BTreeSet<usize> = row.faults.iter().flat_map(|f| f.agents.iter().copied()).collect();
    assert!(hung.len() < 8, "an agent is still late, not taken over: {row:?}");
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

/// A reply late by 190 ticks (`--inject 1:mute@900+190`, short of the 200
/// missed deadlines that make an agent hung): the real-time world holds
/// agent 1's command of tick 899 meanwhile. Held that long, that command
/// brings agents 1 and 5 within 0.03 m of each other (in process:
/// world/src/sampled_stage_tests.rs; by hand without the stage, three runs
/// of this command: 0.055–0.067 m, over a thousand violations each). The
/// held-command stage (docs/design.md §20, (S16)) checks it against (S1)
/// on the truth every tick it is held and replaces it when it fails, so the
/// crossing stays apart.
#[test]
fn a_command_held_for_190_ticks_is_checked_each_tick_and_the_crossing_stays_apart() {
    let dir = Scratch::new("delay-held");
    let run = run_name("delay-held");
    let summary = dir.path("summary.json");
    let out = world()
        .arg("run")
        .arg(scenario("crossing.toml"))
        .args(["--run-name", &run, "--mode", "realtime", "--rate-hz", "1000", "--duration", "3"])
        .args(["--safety", "sampled", "--inject", "1:mute@900+190", "--summary"])
        .arg(&summary)
        .output()
        .expect("world runs");
    assert!(leftovers(&run).is_empty(), "the run left {:?}", leftovers(&run));
    let text = std::fs::read_to_string(&summary)
        .unwrap_or_else(|e| panic!("no summary ({e}): {}", String::from_utf8_lossy(&out.stderr)));
    let v: serde_json::Value = serde_json::from_str(&text).expect("a summary");
    let row: Row = serde_json::from_value(serde_json::json!({
        "delay_us": 0.0, "ticks": v["ticks"], "min_agent_distance": v["min_agent_distance"],
        "min_obstacle_distance": v["min_obstacle_distance"], "safety_violations": v["safety_violations"],
        "certificate_violations": v["certificate_violations"], "runaway": v["runaway"],
        "safety_held": v["safety_violations"] == 0 && v["runaway"].is_null(), "faults": v["faults"],
    }))
    .expect("the summary's fields");
    assert_kept_apart(&row, out.status.code().unwrap_or(-1), 3001);
    let misses = v["deadline_misses_per_agent"][1].as_u64().expect("agent 1's misses");
    assert!(misses >= 190, "agent 1 left its 190 ticks unanswered: {misses} misses");
    assert!(row.faults.iter().all(|f| !f.agents.contains(&1)), "and was held, not hung: {:?}", row.faults);
    let replaced = v["guard_overrides"].as_u64().expect("guard_overrides");
    assert!(replaced > 0, "the stage replaced the held command where it failed (S1): {v}");
}

/// The paper's flock (no obstacles) under 20 ms of delay with Pareto
/// jitter of mean 20 ms, where every command is late: without the
/// held-command stage (S16) 11 of 18 runs broke an agent's constraint
/// (min c down to −1.33), with it 0 of 18 (min c ≥ 0.236; docs/design.md
/// §20); heavy-tailed draws silence some agents for 200 ticks and the
/// world takes them over (exit 4 unless the paper's certificate, which
/// sampled mode does not enforce, broke: 3).
#[test]
fn sampled_mode_keeps_the_flock_inside_its_constraints_under_heavy_tailed_jitter() {
    let args =
        ["--delay-us", "20000", "--jitter-us", "20000", "--jitter", "pareto", "--safety", "sampled", "--duration", "5"];
    let (row, code) = stress_row("delay-flock", "flock.toml", &args);
    assert_eq!((row.ticks, row.safety_violations), (5001, 0), "{row:?}");
    assert!(row.runaway.is_none() && row.safety_held, "{row:?}");
    assert!(row.min_c.is_some_and(|c| c > 0.0), "every agent inside its constraint: {row:?}");
    assert!(row.min_agent_distance.is_some_and(|d| d > FLOCK_R), "{row:?}");
    assert!(row.faults.iter().all(|f| f.kind == "agent_hung"), "only a silent agent is a fault here: {row:?}");
    assert_eq!(code, expected_code(&row), "{row:?}");
}

/// r of scenarios/flock.toml [m].
const FLOCK_R: f64 = 0.5;
