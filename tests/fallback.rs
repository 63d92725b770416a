//! End-to-end: the world's fallback for a faulty agent keeps the others
//! safe. Every agent of the swap is killed (`--inject I:exit@K`, lockstep:
//! deterministic) at ticks of the crowded phase; with the default fallback
//! (`takeover`: the world computes the agent's own u = û + δ from the
//! truth) every run is degraded (exit 4) and safe, with exactly the
//! fault-free run's figures. The `safe` fallback (braking nominal û = −k q
//! plus δ) and the blind `brake` are checked tick by tick from recordings.

mod common;

use std::path::Path;
use std::sync::Mutex;

use common::{Scratch, agent_rows, leftovers, run_name, scenario, scenario_with_simulation, wait_for, world};
use serde_json::Value;

/// Ticks of the crowded phase of the swap (t = 3.0 … 4.5 s; 3173 is the
/// kill after which the blind brake broke safety).
const KILL_TICKS: [u64; 3] = [3000, 3173, 4500];

/// Length of those runs [s]: past the crossing (the blind brake's kill at
/// tick 3173 broke safety at t = 8.6 s).
const DURATION: &str = "9";

/// Summary fields that must equal the fault-free run's.
const SAME_AS_CLEAN: [&str; 5] =
    ["min_agent_distance", "min_obstacle_distance", "min_c", "max_control_norm", "min_certificate_margin"];

struct Run {
    code: i32,
    summary: Value,
    stderr: String,
}

fn run(sc: &Path, name: &str, dir: &Scratch, extra: &[&str]) -> Run {
    let sum = dir.path(&format!("{name}.json"));
    let out = world()
        .arg("run")
        .arg(sc)
        .args(["--run-name", name, "--summary", sum.to_str().unwrap()])
        .args(extra)
        .output()
        .expect("world runs");
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    let summary = std::fs::read_to_string(&sum).ok().and_then(|t| serde_json::from_str(&t).ok()).unwrap_or(Value::Null);
    assert!(wait_for(std::time::Duration::from_secs(3), || leftovers(name).is_empty()), "{name} left files");
    Run { code: out.status.code().unwrap_or(-1), summary, stderr }
}

fn has_fault(v: &Value, kind: &str, agent: u64, tick: u64) -> bool {
    v["faults"].as_array().is_some_and(|a| {
        a.iter()
            .any(|e| e["kind"] == kind && e["agents"][0].as_u64() == Some(agent) && e["tick"].as_u64() == Some(tick))
    })
}

/// Runs `jobs` on two threads (the machine's cores), returning the results
/// in the jobs' order.
fn in_parallel<J: Sync, R: Send>(jobs: &[J], f: impl Fn(&J) -> R + Sync) -> Vec<R> {
    let next = Mutex::new(0usize);
    let results: Mutex<Vec<Option<R>>> = Mutex::new((0..jobs.len()).map(|_| None).collect());
    std::thread::scope(|s| {
        for _ in 0..2 {
            s.spawn(|| {
                loop {
                    let i = {
                        let mut n = next.lock().unwrap();
                        *n += 1;
                        *n - 1
                    };
                    let Some(job) = jobs.get(i) else { break };
                    let r = f(job);
                    results.lock().unwrap()[i] = Some(r);
                }
            });
        }
    });
    results.into_inner().unwrap().into_iter().map(|r| r.expect("every job ran")).collect()
}

#[test]
fn killing_any_agent_in_the_crossing_leaves_the_swap_safe() {
    let dir = Scratch::new("fallback-kill");
    let sc = scenario("swap.toml");
    let clean = run(&sc, &run_name("fb-clean"), &dir, &["--duration", DURATION]);
    assert_eq!(clean.code, 0, "{}", clean.stderr);
    let jobs: Vec<(u64, u64)> = (0..8).flat_map(|i| KILL_TICKS.map(|k| (i, k))).collect();
    let runs = in_parallel(&jobs, |&(i, k)| {
        run(
            &sc,
            &run_name(&format!("fb-{i}-{k}")),
            &dir,
            &["--duration", DURATION, "--inject", &format!("{i}:exit@{k}")],
        )
    });
    for (&(i, k), r) in jobs.iter().zip(&runs) {
        let v = &r.summary;
        let case = format!("agent {i} killed at tick {k}: {}", r.stderr);
        assert_eq!(r.code, 4, "{case}");
        assert_eq!(v["verdict"], "degraded", "{case}");
        assert!(has_fault(v, "agent_dead", i, k), "{case}");
        assert!(
            r.stderr.contains(&format!("agent {i} died")) && r.stderr.contains("taking over its control"),
            "{case}"
        );
        assert_eq!(v["ticks"], 9001, "{case}");
        assert_eq!(v["safety_violations"], 0, "{case}");
        assert_eq!(v["certificate_violations"], 0, "{case}");
        for f in SAME_AS_CLEAN {
            assert_eq!(v[f], clean.summary[f], "{f}, {case}");
        }
    }
}

/// Columns of an agent row: q, u, û and ‖δ‖.
const QX: usize = 5;
const UX: usize = 7;
const UNX: usize = 9;
const DELTA_NORM: usize = 14;

#[test]
fn a_taken_over_agent_moves_exactly_as_if_it_had_not_failed() {
    let dir = Scratch::new("fallback-takeover");
    let sc = scenario("swap.toml");
    let (clean, rec) = (dir.path("clean.csv"), dir.path("crash.csv"));
    let a = run(&sc, &run_name("fbt-clean"), &dir, &["--duration", "1.5", "--record", clean.to_str().unwrap()]);
    assert_eq!(a.code, 0, "{}", a.stderr);
    let args = ["--duration", "1.5", "--inject", "3:exit@300", "--record", rec.to_str().unwrap()];
    let b = run(&sc, &run_name("fbt-crash"), &dir, &args);
    assert_eq!(b.code, 4, "{}", b.stderr);
    assert!(has_fault(&b.summary, "agent_dead", 3, 300), "{}", b.stderr);
    let (x, y) = (agent_rows(&rec), agent_rows(&clean));
    assert_eq!(x.len(), y.len());
    for (r, c) in x.iter().zip(&y) {
        assert!(r.2.iter().zip(&c.2).all(|(p, q)| p.to_bits() == q.to_bits()), "tick {} agent {} differs", r.0, r.1);
    }
}

#[test]
fn the_safe_fallback_brakes_under_the_barriers() {
    let dir = Scratch::new("fallback-safe");
    let sc = scenario_with_simulation(&dir, "swap.toml", "fault_fallback = \"safe\"");
    let rec = dir.path("safe.csv");
    let args = ["--duration", "3", "--inject", "3:exit@300", "--record", rec.to_str().unwrap()];
    let r = run(&sc, &run_name("fbs-safe"), &dir, &args);
    assert_eq!(r.code, 4, "{}", r.stderr);
    assert!(r.stderr.contains("braking it safely"), "{}", r.stderr);
    assert_eq!(r.summary["safety_violations"], 0, "{}", r.stderr);
    let rows: Vec<_> = agent_rows(&rec).into_iter().filter(|r| r.1 == 3 && r.0 >= 300).collect();
    let mut corrected = 0;
    for (k, _, c) in &rows {
        let (q, u, un) = ([c[QX], c[QX + 1]], [c[UX], c[UX + 1]], [c[UNX], c[UNX + 1]]);
        // û = −k q (brake_gain k = 2 1/s) exactly, and u = û + δ.
        assert!((un[0] + 2.0 * q[0]).abs() < 1e-12 && (un[1] + 2.0 * q[1]).abs() < 1e-12, "tick {k}: û {un:?} q {q:?}");
        let delta = (u[0] - un[0]).hypot(u[1] - un[1]);
        assert!(
            (delta - c[DELTA_NORM]).abs() <= 1e-9 * (1.0 + delta),
            "tick {k}: ‖u − û‖ {delta} vs ‖δ‖ {}",
            c[DELTA_NORM]
        );
        corrected += usize::from(delta > 1e-6);
    }
    assert!(corrected > 0, "δ never acted on the braking agent: the test shows nothing beyond the blind brake");
    let speed = |c: &Vec<f64>| c[QX].hypot(c[QX + 1]);
    let (first, last) = (&rows[0].2, &rows[rows.len() - 1].2);
    assert!(speed(last) < 0.2 * speed(first), "it comes to rest: {} → {}", speed(first), speed(last));
}
