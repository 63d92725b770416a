//! End-to-end: the `world` binary runs the paper's experiments in process and
//! reports them as docs/design.md §14 expects (figures to two significant digits).

mod common;

use common::{Scratch, code_json_stderr, scenario, world};
use serde_json::Value;

/// `world ARGS…`: its exit code, stdout as JSON, stderr.
fn run(args: &[&str]) -> (i32, Value, String) {
    code_json_stderr(world().args(args))
}

fn f(v: &Value, k: &str) -> f64 {
    v[k].as_f64().unwrap_or_else(|| panic!("{k} missing in {v}"))
}

fn two_digits(got: f64, want: f64) -> bool {
    (got - want).abs() <= 0.05 * want.abs()
}

#[test]
fn swap_is_safe_and_reaches_its_targets() {
    let (code, s, err) = run(&["run", scenario("swap.toml").to_str().unwrap_or_default(), "--in-process"]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(s["ticks"], 15001);
    assert_eq!(s["safety_violations"], 0);
    assert_eq!(s["certificate_violations"], 0);
    assert!(f(&s, "min_agent_distance") > 0.3 && f(&s, "min_obstacle_distance") > 0.3 && f(&s, "min_c") > 0.0);
    assert!(f(&s, "max_goal_error") < 0.07, "{}", s["max_goal_error"]);
    // the reference figures of docs/design.md §14: 0.41, 0.34, 0.27, 24.
    assert!(two_digits(f(&s, "min_agent_distance"), 0.41));
    assert!(two_digits(f(&s, "min_obstacle_distance"), 0.34));
    assert!(two_digits(f(&s, "min_c"), 0.27));
    assert!(two_digits(f(&s, "max_control_norm"), 24.0));
    assert!(f(&s, "min_certificate_margin") > 0.0);
}

#[test]
fn flocking_keeps_links_and_bounded_control() {
    let (code, s, err) = run(&["run", scenario("flock.toml").to_str().unwrap_or_default(), "--in-process"]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(s["safety_violations"], 0);
    assert!(f(&s, "min_link_distance") > 0.5 && f(&s, "max_link_distance") < 3.5);
    // the reference figures of docs/design.md §14: max ‖u‖ 18.7, min pair distance 0.88, min c 0.52.
    assert!(two_digits(f(&s, "max_control_norm"), 18.7));
    assert!(two_digits(f(&s, "min_agent_distance"), 0.88));
    assert!(two_digits(f(&s, "min_c"), 0.52));
}

#[test]
fn flocking_velocities_agree_while_the_leader_is_inside() {
    let dir = Scratch::new("flock-consensus");
    let rec = dir.path("flock.csv");
    let (code, _, err) = run(&[
        "run",
        scenario("flock.toml").to_str().unwrap_or_default(),
        "--in-process",
        "--duration",
        "2.0",
        "--record",
        rec.to_str().unwrap_or_default(),
    ]);
    assert_eq!(code, 0, "{err}");
    // At t = 2 s, while the leader is inside the disc (it leaves at ≈ 3.8 s),
    // the velocities agree: their spread falls from 3 m/s at t = 0 to < 0.15.
    let text = std::fs::read_to_string(&rec).expect("recording");
    let header: Vec<&str> = text.lines().next().unwrap_or_default().split(',').collect();
    let col = |n: &str| header.iter().position(|h| *h == n).expect("column");
    let (tick, agent, qx, qy) = (col("tick"), col("agent"), col("qx"), col("qy"));
    let last: Vec<Vec<&str>> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect::<Vec<_>>())
        .filter(|r| r[tick] == "2000" && r[agent] != "-1")
        .collect();
    assert_eq!(last.len(), 8);
    let v: Vec<(f64, f64)> = last.iter().map(|r| (r[qx].parse().expect("qx"), r[qy].parse().expect("qy"))).collect();
    let (mx, my) = (v.iter().map(|a| a.0).sum::<f64>() / 8.0, v.iter().map(|a| a.1).sum::<f64>() / 8.0);
    for (k, (x, y)) in v.iter().enumerate() {
        assert!((x - mx).hypot(y - my) < 0.15, "agent {k} velocity ({x}, {y}) vs mean ({mx}, {my})");
    }
}

#[test]
fn swap_at_radius_1_8_is_reported_as_a_violation() {
    let (code, s, _) = run(&["run", scenario("swap-r1.8.toml").to_str().unwrap_or_default(), "--in-process"]);
    assert_eq!(code, 3);
    assert!(s["safety_violations"].as_u64().unwrap_or(0) > 0);
    assert_eq!(s["verdict"], "violated");
    let first = &s["violations"][0];
    assert!(first["tick"].as_u64().is_some() && first["kind"].is_string(), "{first}");
}

#[test]
fn undirected_flocking_runaway_is_reported_not_crashed() {
    let (code, s, err) = run(&["run", scenario("flock-undirected.toml").to_str().unwrap_or_default(), "--in-process"]);
    assert_eq!(code, 3, "{err}");
    let r = &s["runaway"];
    assert_eq!(r["agents"][0], 1, "the paper's agent 2: {r}");
    let t = r["t"].as_f64().unwrap_or(f64::NAN);
    assert!(t > 0.03 && t < 0.2, "runaway at t = {t}");
    assert!(err.contains("runaway: agent [1]"), "{err}");
    assert!(!serde_json::to_string(&s).unwrap_or_default().contains("NaN"));
}

#[test]
fn no_safety_baseline_collides() {
    let (code, s, _) = run(&["run", scenario("swap.toml").to_str().unwrap_or_default(), "--in-process", "--no-safety"]);
    assert_eq!(code, 3);
    assert!(s["violations"].as_array().is_some_and(|v| v.iter().any(|e| e["kind"] == "collision")), "{s}");
}

#[test]
fn recording_has_the_spec_header_and_a_row_per_agent_per_tick() {
    let dir = Scratch::new("recording");
    let rec = dir.path("swap.csv");
    let (code, _, err) = run(&[
        "run",
        scenario("swap.toml").to_str().unwrap_or_default(),
        "--in-process",
        "--duration",
        "0.1",
        "--record",
        rec.to_str().unwrap_or_default(),
    ]);
    assert_eq!(code, 0, "{err}");
    let text = std::fs::read_to_string(&rec).expect("recording");
    let mut lines = text.lines();
    assert_eq!(
        lines.next(),
        Some("tick,t,agent,px,py,qx,qy,ux,uy,unx,uny,c,h0,B,delta_norm,min_d,ln_H,certificate_margin")
    );
    assert_eq!(lines.count(), 101 * 9);
    assert!(dir.path("swap.csv.meta.json").exists());
}

#[test]
fn eval_reports_every_agent_at_one_instant() {
    let dir = Scratch::new("eval");
    let state = dir.path("state.json");
    let agents: Vec<String> = (0..8)
        .map(|k| {
            let th = std::f64::consts::FRAC_PI_4 * f64::from(k);
            format!("{{\"p\": [{}, {}], \"q\": [0.0, 0.0]}}", 1.6 * th.cos(), 1.6 * th.sin())
        })
        .collect();
    std::fs::write(&state, format!("{{\"t\": 0.0, \"agents\": [{}]}}", agents.join(","))).expect("write");
    let (code, v, err) = run(&[
        "eval",
        scenario("swap.toml").to_str().unwrap_or_default(),
        "--state",
        state.to_str().unwrap_or_default(),
    ]);
    assert_eq!(code, 0, "{err}");
    let a = v["agents"].as_array().expect("agents");
    assert_eq!(a.len(), 8);
    for (k, e) in a.iter().enumerate() {
        assert_eq!(e["id"], k);
        for key in ["u_nominal", "delta", "u", "B", "a", "b", "neighbors"] {
            assert!(!e[key].is_null(), "{key}");
        }
    }
    assert!(v["ln_H"].is_number() && v["certificate_margin"].is_number());
    std::fs::write(&state, "{\"t\": 0.0, \"agents\": [").expect("write");
    let (code, _, err) = run(&[
        "eval",
        scenario("swap.toml").to_str().unwrap_or_default(),
        "--state",
        state.to_str().unwrap_or_default(),
    ]);
    assert_eq!(code, 2);
    assert!(err.contains("state.json") && !err.contains("panicked"), "{err}");
}

#[test]
fn check_estimates_kappa_with_a_witness() {
    let out =
        world().args(["check", scenario("swap.toml").to_str().unwrap_or_default(), "--json"]).output().expect("runs");
    let v: Value = serde_json::from_slice(&out.stdout).expect("json");
    // κ = 8 fails near the disc edge of the default region: exit 3.
    assert_eq!((out.status.code(), v["passes"].as_bool()), (Some(3), Some(false)));
    let rows = v["estimates"].as_array().expect("estimates");
    let agent = rows.iter().find(|r| r["neighbor"] == "agent").expect("agent row");
    assert!(agent["required_kappa"].as_f64().is_some_and(|k| k > 0.0));
    assert!(agent["witness"]["p"].is_array());
}

#[test]
fn bad_scenarios_exit_2_with_the_file_named() {
    let dir = Scratch::new("bad");
    let bad = dir.path("bad.toml");
    std::fs::write(&bad, "dim = 2\n[simulation]\nduration = 1.0\n").expect("write");
    let (code, _, err) = run(&["run", bad.to_str().unwrap_or_default(), "--in-process"]);
    assert_eq!(code, 2);
    assert!(err.contains("bad.toml") && err.contains("required field(s) missing: `barrier`, `defaults`"), "{err}");
    let (code, _, err) = run(&["run", dir.path("missing.toml").to_str().unwrap_or_default(), "--in-process"]);
    assert_eq!(code, 2);
    assert!(err.contains("missing.toml"), "{err}");
}

/// ln H and d(ln H)/dt = margin − κN of every tick of a recording.
fn certificate_rows(csv: &std::path::Path) -> Vec<(f64, f64)> {
    let text = std::fs::read_to_string(csv).expect("recording");
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap_or_else(|| panic!("no column {name}"));
    let (agent, ln_h, margin) = (col("agent"), col("ln_H"), col("certificate_margin"));
    // The swap: κ = 8, N = 8.
    let kappa_n = 8.0 * 8.0;
    lines
        .map(|l| l.split(',').collect::<Vec<_>>())
        .filter(|c| c[agent] == "-1")
        .map(|c| {
            let x = |i: usize| c[i].parse::<f64>().unwrap_or_else(|e| panic!("{}: {e}", c[i]));
            (x(ln_h), x(margin) - kappa_n)
        })
        .collect()
}

#[test]
fn the_recorded_rate_of_ln_h_is_its_derivative_along_the_recording() {
    // (ln H(k+1) − ln H(k))/dt − d(ln H)/dt(k) is the forward difference's
    // error: first order in dt, so it must shrink ~10× with dt. A wrong
    // rate (a missing factor, a sign, the nominal instead of the applied
    // control) leaves an error that does not vanish.
    let dir = Scratch::new("certificate-fd");
    let mut worst = Vec::new();
    for (dt, name) in [("0.001", "coarse.csv"), ("0.0001", "fine.csv")] {
        let rec = dir.path(name);
        let (code, _, err) = run(&[
            "run",
            scenario("swap.toml").to_str().unwrap_or_default(),
            "--in-process",
            "--duration",
            "1.5",
            "--dt",
            dt,
            "--record",
            rec.to_str().unwrap_or_default(),
        ]);
        assert_eq!(code, 0, "{err}");
        let rows = certificate_rows(&rec);
        let dt: f64 = dt.parse().expect("dt");
        assert_eq!(rows.len(), (1.5 / dt).round() as usize + 1);
        let max_rate = rows.iter().map(|r| r.1.abs()).fold(0.0, f64::max);
        assert!(max_rate > 1.0, "the swap's ln H moves: max |rate| {max_rate}");
        let err = rows.windows(2).map(|w| ((w[1].0 - w[0].0) / dt - w[0].1).abs()).fold(0.0, f64::max);
        // Integrated, the rate reproduces ln H's change over the run.
        let change = rows[rows.len() - 1].0 - rows[0].0;
        let integral: f64 = rows[..rows.len() - 1].iter().map(|r| r.1 * dt).sum();
        assert!((change - integral).abs() <= 0.01 * change.abs().max(1.0), "dt {dt}: Δ ln H {change} vs ∫ {integral}");
        worst.push((err, max_rate));
    }
    let ((coarse, rate), (fine, _)) = (worst[0], worst[1]);
    assert!(fine < 0.2 * coarse, "the error is first order in dt: {coarse} at 1 ms, {fine} at 0.1 ms");
    assert!(fine < 0.005 * rate, "at 0.1 ms the rate agrees within 0.5 % of its range: {fine} vs {rate}");
}
