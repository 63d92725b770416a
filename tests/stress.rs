//! End-to-end tests of `world stress`: the real processes in real-time mode.
//! They assert what the report contains and counts, never a latency figure.

mod common;

use common::{leftovers, run_name, scenario, world};
use serde_json::Value;

/// Runs `world stress swap.toml` with `args`; returns (exit code, stdout, stderr).
fn stress(run: &str, args: &[&str]) -> (i32, String, String) {
    let out = world()
        .arg("stress")
        .arg(scenario("swap.toml"))
        .args(["--run-name", run])
        .args(args)
        .output()
        .expect("world runs");
    let text = |b: &[u8]| String::from_utf8_lossy(b).into_owned();
    (out.status.code().unwrap_or(-1), text(&out.stdout), text(&out.stderr))
}

fn json(stdout: &str) -> Value {
    serde_json::from_str(stdout).unwrap_or_else(|e| panic!("stdout is not JSON ({e}): {stdout}"))
}

const PERCENTILES: [&str; 5] = ["p50", "p90", "p99", "p999", "max"];
const STAGES: [&str; 7] = [
    "round_trip",
    "sense_delivery",
    "agent_compute",
    "command_delivery",
    "integration",
    "tick_lateness",
    "tick_jitter",
];

fn assert_percentiles(v: &Value, what: &str) {
    for p in PERCENTILES {
        let x = v[p].as_f64().unwrap_or_else(|| panic!("{what}.{p} missing or not a number: {v}"));
        assert!(x.is_finite() && x >= 0.0, "{what}.{p} = {x}");
    }
    assert!(v["p50"].as_f64() <= v["p99"].as_f64() && v["p99"].as_f64() <= v["max"].as_f64(), "{what}: {v}");
}

#[test]
fn a_short_stress_run_reports_every_field() {
    let run = run_name("stress-fields");
    let (code, out, err) = stress(&run, &["--rate-hz", "500", "--duration", "0.6", "--floor-s", "0.3", "--json"]);
    assert_eq!(code, 0, "the swap's first 0.6 s are safe at any delay-free rate: {err}");
    let r = json(&out);
    // Every field SPEC §6 names for a summary, and for stress.
    for f in [
        "ticks",
        "sim_time",
        "wall_time",
        "min_agent_distance",
        "min_obstacle_distance",
        "min_c",
        "min_ln_H",
        "min_certificate_margin",
        "safety_violations",
        "certificate_violations",
        "assumption1_violations",
        "max_control_norm",
        "deadline_misses",
        "max_goal_error",
        "round_trip_us",
    ] {
        assert!(r.get(f).is_some(), "summary field {f} missing: {out}");
    }
    assert_percentiles(&r["round_trip_us"], "round_trip_us");
    assert_eq!(r["ticks"].as_u64(), Some(301), "0.6 s at 500 Hz is ticks 0..=300");
    for f in ["agents", "rate_hz", "period_us", "delay_us", "jitter_us", "jitter", "seed", "exit_code"] {
        assert!(r.get(f).is_some(), "setting field {f} missing: {out}");
    }
    assert_eq!(r["period_us"].as_f64(), Some(2000.0));
    assert!(r["safety_held"].is_boolean() && r["certificate_held"].is_boolean(), "{out}");
    for s in STAGES {
        assert_percentiles(&r["stages"][s], s);
    }
    assert!(r["stages"]["skipped_periods"].is_u64(), "{out}");
    let m = &r["misses"];
    assert_eq!(m["agent_ticks"].as_u64(), Some(301 * 8));
    assert_eq!(m["per_agent"].as_array().map(Vec::len), Some(8), "{m}");
    let per_agent: u64 = m["per_agent"].as_array().into_iter().flatten().filter_map(Value::as_u64).sum();
    assert_eq!(m["total"].as_u64(), Some(per_agent), "the total is the sum over agents");
    let per_second: u64 = m["per_second"].as_array().into_iter().flatten().filter_map(Value::as_u64).sum();
    assert!(m["per_second"].as_array().is_some_and(|s| !s.is_empty()), "{m}");
    assert_eq!(per_second, per_agent, "and the sum over seconds");
    let complete = m["complete_seconds"].as_u64().unwrap_or(u64::MAX);
    assert_eq!(complete + 1, m["per_second"].as_array().map_or(0, |s| s.len() as u64), "the last second is partial");
    assert!(m["clean_seconds"].as_u64() <= Some(complete));
    let floor = &r["floor"];
    assert_eq!(floor["ticks"].as_u64(), Some(150), "0.3 s of floor at 500 Hz");
    assert!(floor["misses"].is_u64());
    for s in ["round_trip", "sense_delivery", "agent_compute", "command_delivery"] {
        assert_percentiles(&floor["stages"][s], s);
    }
    for p in PERCENTILES {
        assert!(r["ratio_to_floor"][p].is_number(), "ratio_to_floor.{p}: {out}");
    }
    assert!(r["rt"].is_null(), "no --rt, no grant report");
    assert!(leftovers(&run).is_empty(), "left behind: {:?}", leftovers(&run));
}

#[test]
fn a_delay_longer_than_the_period_misses_for_every_agent() {
    let run = run_name("stress-late");
    // 200 Hz: a 5 ms period; every agent takes 8 ms.
    let (code, out, err) =
        stress(&run, &["--rate-hz", "200", "--duration", "1.5", "--floor-s", "0", "--delay-us", "8000", "--json"]);
    assert!(code == 0 || code == 3, "misses alone do not degrade a run: exit {code}: {err}");
    let r = json(&out);
    let per_agent: Vec<u64> =
        r["misses"]["per_agent"].as_array().into_iter().flatten().filter_map(Value::as_u64).collect();
    assert_eq!(per_agent.len(), 8);
    let ticks = r["ticks"].as_u64().unwrap_or(0);
    for (i, &m) in per_agent.iter().enumerate() {
        // Every tick but the few an agent answers on time by chance is late.
        assert!(m * 10 >= ticks * 9, "agent {i}: {m} misses of {ticks} ticks");
    }
    // The late commands are applied, not silence: nobody is declared hung.
    let faults = r["faults"].as_array().cloned().unwrap_or_default();
    assert!(faults.iter().all(|f| f["kind"] != "agent_hung"), "{faults:?}");
    assert!(r["stale_commands"].as_u64().unwrap_or(0) > 0, "late commands are counted");
    assert!(r["floor"].is_null(), "--floor-s 0: no floor");
    let compute = r["stages"]["agent_compute"]["p50"].as_f64().unwrap_or(0.0);
    assert!(compute >= 8000.0, "the injected delay shows in agent compute: {compute} µs");
}

#[test]
fn a_sweep_prints_a_row_per_setting() {
    let run = run_name("stress-sweep");
    let args = ["--rate-hz", "500", "--duration", "0.3", "--floor-s", "0.1", "--delay-us", "0,100,3000"];
    let (code, out, err) = stress(&run, &args);
    assert!(code == 0 || code == 3, "exit {code}: {err}");
    let lines: Vec<&str> = out.lines().collect();
    let header = lines.iter().position(|l| l.starts_with("delay_us")).unwrap_or_else(|| panic!("no table: {out}"));
    let rows: Vec<Vec<&str>> = lines[header + 1..]
        .iter()
        .take_while(|l| !l.trim().is_empty())
        .map(|l| l.split_whitespace().collect())
        .collect();
    let delays: Vec<&str> = rows.iter().map(|r| r[0]).collect();
    assert_eq!(delays, ["0", "100", "3000"], "{out}");
    let all_held = rows.iter().all(|r| r[r.len() - 2] == "held" && r[r.len() - 1] == "held");
    let verdict = if all_held { "held at every setting" } else { "first broke at an injected delay of" };
    assert!(out.contains(verdict), "{out}");

    let mut json_args = args.to_vec();
    json_args.push("--json");
    let (_, out, err) = stress(&run, &json_args);
    let r = json(&out);
    let rows = r["rows"].as_array().unwrap_or_else(|| panic!("no rows: {out} {err}"));
    let delays: Vec<f64> = rows.iter().filter_map(|r| r["delay_us"].as_f64()).collect();
    assert_eq!(delays, [0.0, 100.0, 3000.0]);
    // At 3 ms of a 2 ms period every agent misses.
    assert!(rows[2]["misses"]["per_agent"].as_array().into_iter().flatten().all(|m| m.as_u64() > Some(0)));
    let broken: Vec<f64> = rows
        .iter()
        .filter(|r| r["safety_held"] != true || r["certificate_held"] != true)
        .filter_map(|r| r["delay_us"].as_f64())
        .collect();
    assert_eq!(r["first_unsafe_delay_us"].as_f64(), broken.first().copied(), "{out}");
    assert!(leftovers(&run).is_empty());
}

#[test]
fn bad_stress_options_exit_2_with_the_rule() {
    let run = run_name("stress-bad");
    for (args, needle) in [
        (&["--rate-hz", "0"][..], "--rate-hz"),
        (&["--rate-hz", "1000", "--delay-us=0,-5"][..], "--delay-us"),
        (&["--rate-hz", "1000", "--jitter-us", "inf"][..], "--jitter-us"),
        (&["--rate-hz", "1000", "--floor-s=-1"][..], "--floor-s"),
        (&["--rate-hz", "1000", "--agents", "100000"][..], "--agents: must be in 1..=1024"),
        (&["--rate-hz", "1000", "--agents", "0"][..], "--agents: must be in 1..=1024"),
        (&["--rate-hz", "1000", "--agents", "7"][..], "must be even for a circle placement"),
    ] {
        let (code, _, err) = stress(&run, args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{err}");
    }
}
