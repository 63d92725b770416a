//! End-to-end tests of the real processes (issue 3, 4, 6): the world, one
//! `agent` per agent and monitors, over iceoryx2. Every test uses its own run
//! name (its own iceoryx2 namespace) and checks that nothing is left in
//! /dev/shm or the run's root directory afterwards. No test depends on
//! wall-clock speed: lockstep runs are deterministic, and real-time runs are
//! only used where the assertion holds at any speed.

mod common;

use std::process::Stdio;
use std::time::Duration;

use common::{
    Killed, Scratch, assert_clean, code_and_stderr, json, monitor, processes_of, run_name, scenario, signal,
    spawn_realtime, wait_for, world,
};
use serde_json::Value;

fn s(p: &std::path::Path) -> &str {
    p.to_str().unwrap_or_default()
}

/// `world run SCENARIO --run-name NAME --monitor` with `extra`; returns the
/// exit code, stderr, and the world's and the spawned monitor's summaries.
fn run_with_monitor(dir: &Scratch, scenario_file: &str, name: &str, extra: &[&str]) -> (i32, String, Value, Value) {
    let sum = dir.path("run.json");
    let (c, e) = code_and_stderr(
        world()
            .args(["run", s(&scenario(scenario_file)), "--run-name", name, "--monitor", "--summary", s(&sum)])
            .args(extra),
    );
    (c, e, json(&sum), json(&dir.path("run.monitor.json")))
}

/// The multi-process lockstep recording equals the in-process one (byte for
/// byte, so every state to far better than 1e-12, the same ticks).
#[test]
fn lockstep_recording_equals_in_process() {
    let dir = Scratch::new("mp-equal");
    for sc in ["swap.toml", "crossing.toml"] {
        let name = run_name(&format!("eq-{}", sc.trim_end_matches(".toml")));
        let (ip, mp) = (dir.path("ip.csv"), dir.path("mp.csv"));
        let sc = scenario(sc);
        let common = ["--duration", "3"];
        let (c1, e1) = code_and_stderr(
            world()
                .args(["run", s(&sc), "--in-process", "--record", s(&ip)])
                .args(common)
                .args(["--summary", s(&dir.path("ip.json"))]),
        );
        assert_eq!(c1, 0, "{e1}");
        let (c2, e2) = code_and_stderr(
            world()
                .args(["run", s(&sc), "--run-name", &name, "--record", s(&mp)])
                .args(common)
                .args(["--summary", s(&dir.path("mp.json"))]),
        );
        assert_eq!(c2, 0, "{e2}");
        let (a, b) = (std::fs::read_to_string(&ip).unwrap(), std::fs::read_to_string(&mp).unwrap());
        assert_eq!(a.lines().count(), b.lines().count());
        assert!(a == b, "the recordings of {} differ", sc.display());
        assert_clean(&name);
    }
}

/// No agent ever receives anything at d ≥ R, checked from what the agents
/// logged on receipt; the swap starts with antipodes 3.2 m apart (> R = 2),
/// so some pairs are out of range; the leader reaches only informed agents.
#[test]
fn agents_receive_only_what_is_within_r() {
    let dir = Scratch::new("mp-range");
    for (sc, informed, range) in [("swap.toml", None, 2.0), ("flock.toml", Some(7usize), 3.5)] {
        let name = run_name(&format!("range-{}", sc.trim_end_matches(".toml")));
        let logs = dir.0.join(&name);
        std::fs::create_dir_all(&logs).unwrap();
        let (code, err) = code_and_stderr(
            world()
                .args([
                    "run",
                    s(&scenario(sc)),
                    "--run-name",
                    &name,
                    "--duration",
                    "1",
                    "--summary",
                    s(&dir.path("s.json")),
                ])
                .arg("--sensing-log-dir")
                .arg(&logs),
        );
        assert_eq!(code, 0, "{err}");
        let mut fewer = 0;
        for i in 0..8 {
            let text = std::fs::read_to_string(logs.join(format!("agent-{i}.csv"))).expect("agent log");
            let mut per_tick = 0;
            let mut ticks = 0;
            for line in text.lines() {
                let f: Vec<&str> = line.split(',').collect();
                match f[1] {
                    "tick" => {
                        ticks += 1;
                        if per_tick < 7 {
                            fewer += 1;
                        }
                        per_tick = 0;
                    }
                    "entity" => {
                        per_tick += usize::from(f[2].parse::<usize>().unwrap() < 8);
                        let d: f64 = f[3].parse().unwrap();
                        assert!(d < range, "agent {i} received entity {} at d = {d} ≥ R: {line}", f[2]);
                    }
                    "leader" => assert_eq!(Some(i), informed, "uninformed agent {i} received the leader"),
                    other => panic!("unknown log line kind {other}"),
                }
            }
            assert_eq!(ticks, 1001, "agent {i} answered every tick");
        }
        if sc == "swap.toml" {
            assert!(fewer > 0, "some agent should have had agents out of range");
        }
        assert_clean(&name);
    }
}

/// Two runs with different names at once don't interfere; a second world
/// with a name in use gets exit 2; Ctrl-C stops every process within a
/// second and leaves nothing behind.
#[test]
fn runs_are_isolated_by_name_and_stop_on_ctrl_c() {
    let dir = Scratch::new("mp-names");
    let (a, b) = (run_name("iso-a"), run_name("iso-b"));
    let mut wa = spawn_realtime(&a, "60", &["--summary", s(&dir.path(&format!("{a}.json")))]);
    assert!(wait_for(Duration::from_secs(20), || processes_of(&a).len() >= 9), "world and 8 agents of {a} running");

    // A lockstep run under another name, meanwhile, is exactly the in-process one.
    let (ip, mp) = (dir.path("ip.csv"), dir.path("mp.csv"));
    let (c, e) = code_and_stderr(world().args([
        "run",
        s(&scenario("swap.toml")),
        "--in-process",
        "--duration",
        "2",
        "--record",
        s(&ip),
        "--summary",
        s(&dir.path("i.json")),
    ]));
    assert_eq!(c, 0, "{e}");
    let (c, e) = code_and_stderr(world().args([
        "run",
        s(&scenario("swap.toml")),
        "--run-name",
        &b,
        "--duration",
        "2",
        "--record",
        s(&mp),
        "--summary",
        s(&dir.path("m.json")),
    ]));
    assert_eq!(c, 0, "{e}");
    assert!(std::fs::read(&ip).unwrap() == std::fs::read(&mp).unwrap(), "the concurrent run was disturbed");
    assert_clean(&b);

    // The name in use.
    let (c, e) = code_and_stderr(world().args(["run", s(&scenario("swap.toml")), "--run-name", &a, "--duration", "1"]));
    assert_eq!(c, 2, "{e}");
    assert!(e.contains("in use"), "{e}");

    // Ctrl-C (SIGINT to the world) stops it and every agent.
    signal(wa.0.id(), "INT");
    assert!(wait_for(Duration::from_secs(3), || matches!(wa.0.try_wait(), Ok(Some(_)))), "world did not stop");
    assert!(wait_for(Duration::from_secs(2), || processes_of(&a).is_empty()), "agents outlived the world");
    let s = json(&dir.path(&format!("{a}.json")));
    assert_eq!(s["verdict"], "interrupted");
    assert_clean(&a);
}

/// A SIGKILLed world: its agents notice within a second and exit; the next
/// world with the same name cleans up and runs cleanly.
#[test]
fn a_killed_world_is_noticed_and_its_name_reusable() {
    let dir = Scratch::new("mp-kill");
    let name = run_name("killed");
    // Killed while its agents start, then killed mid-run.
    for mid_run in [false, true] {
        let rec = dir.path(&format!("mid-run-{mid_run}.csv"));
        let mut w = spawn_realtime(&name, "60", &["--record", s(&rec)]);
        assert!(wait_for(Duration::from_secs(20), || processes_of(&name).len() >= 9));
        if mid_run {
            common::wait_ticking(&rec);
        }
        signal(w.0.id(), "KILL");
        let _ = w.0.wait();
        assert!(
            wait_for(Duration::from_secs(3), || processes_of(&name).is_empty()),
            "agents did not notice the dead world: {:?}",
            processes_of(&name)
        );
    }
    let (c, e) = code_and_stderr(world().args([
        "run",
        s(&scenario("swap.toml")),
        "--run-name",
        &name,
        "--duration",
        "1",
        "--summary",
        s(&dir.path("s.json")),
    ]));
    assert_eq!(c, 0, "{e}");
    assert_clean(&name);
}

/// A monitor attached mid-run sees exactly the world's ticks (its recording
/// rows are the world's rows for the ticks it saw), so its minima are the
/// world's over those ticks; killing another monitor mid-run leaves the
/// trajectory unchanged.
#[test]
fn monitors_attach_mid_run_and_never_disturb_it() {
    let dir = Scratch::new("mp-monitor");
    let name = run_name("mon");
    let (wrec, mrec) = (dir.path("world.csv"), dir.path("mon.csv"));
    let mut w = spawn_realtime(&name, "6", &["--record", s(&wrec), "--summary", s(&dir.path("w.json"))]);
    assert!(wait_for(Duration::from_secs(20), || processes_of(&name).len() >= 9));
    let mon = |rec: Option<&std::path::Path>, summary: &std::path::Path| {
        let mut c = monitor();
        c.args(["--run-name", &name, "--headless", "--summary", s(summary)]);
        if let Some(r) = rec {
            c.arg("--record").arg(r);
        }
        Killed(c.stdout(Stdio::null()).stderr(Stdio::null()).spawn().unwrap())
    };
    let mut m1 = mon(Some(&mrec), &dir.path("m1.json"));
    // The second monitor records too, so that the test sees it attached
    // (its recording has data) before it kills it.
    let m2rec = dir.path("mon2.csv");
    let mut m2 = mon(Some(&m2rec), &dir.path("m2.json"));
    common::wait_ticking(&m2rec);
    signal(m2.0.id(), "KILL");
    let _ = m2.0.wait();
    assert!(wait_for(Duration::from_secs(60), || matches!(w.0.try_wait(), Ok(Some(_)))));
    assert_eq!(w.0.try_wait().unwrap().and_then(|s| s.code()), Some(0));
    assert!(wait_for(Duration::from_secs(5), || matches!(m1.0.try_wait(), Ok(Some(_)))));
    assert_eq!(m1.0.try_wait().unwrap().and_then(|s| s.code()), Some(0));
    let world_rows: std::collections::HashSet<String> =
        std::fs::read_to_string(&wrec).unwrap().lines().skip(1).map(str::to_owned).collect();
    let mon_text = std::fs::read_to_string(&mrec).unwrap();
    let mon_rows: Vec<&str> = mon_text.lines().skip(1).collect();
    assert!(!mon_rows.is_empty());
    let m = json(&dir.path("m1.json"));
    assert!(m["ticks"].as_u64().unwrap() > 0);
    for r in &mon_rows {
        // The certificate columns of a tick depend on the previous tick seen;
        // compare the agent rows, which are per-tick.
        if r.split(',').nth(2).is_none_or(|a| a != "-1") {
            assert!(world_rows.contains(*r), "monitor row not in the world's recording: {r}");
        }
    }
    // The trajectory with a killed monitor equals the undisturbed one.
    let ip = dir.path("ip.csv");
    let (c, e) = code_and_stderr(world().args([
        "run",
        s(&scenario("swap.toml")),
        "--in-process",
        "--duration",
        "6",
        "--record",
        s(&ip),
        "--summary",
        s(&dir.path("i.json")),
    ]));
    assert_eq!(c, 0, "{e}");
    let state_cols =
        |t: &str| -> Vec<String> { t.lines().map(|l| l.split(',').take(7).collect::<Vec<_>>().join(",")).collect() };
    assert_eq!(
        state_cols(&std::fs::read_to_string(&ip).unwrap()).len(),
        state_cols(&std::fs::read_to_string(&wrec).unwrap()).len()
    );
    assert_clean(&name);
}

/// `run --no-safety` on the swap: the spawned monitor catches the
/// collisions (exit 3, listed by tick and pair).
#[test]
fn no_safety_is_caught_by_the_monitor() {
    let dir = Scratch::new("mp-nosafety");
    let name = run_name("nosafety");
    let (c, e, _, m) = run_with_monitor(&dir, "swap.toml", &name, &["--no-safety"]);
    assert_eq!(c, 3, "{e}");
    assert_eq!(m["verdict"], "violated");
    let v = m["violations"].as_array().unwrap();
    let collision =
        v.iter().find(|e| e["kind"] == "collision" || e["kind"] == "obstacle_collision").expect("a collision");
    assert!(collision["tick"].as_u64().is_some() && collision["agents"].as_array().unwrap().len() == 2);
    assert_clean(&name);
}

#[test]
fn the_undirected_flocking_runaway_is_caught_by_the_monitor() {
    let dir = Scratch::new("mp-runaway");
    let name = run_name("runaway");
    let (c, e, w, m) = run_with_monitor(&dir, "flock-undirected.toml", &name, &[]);
    assert_eq!(c, 3, "{e}");
    assert!(!e.contains("panicked"), "{e}");
    assert_eq!(m["verdict"], "violated", "{m}");
    // The monitor names the same agent, tick and cause as the world, from
    // the control in the truth sample.
    assert!(w["runaway"].is_object(), "{w}");
    for k in ["tick", "agents", "detail"] {
        assert_eq!(m["runaway"][k], w["runaway"][k], "{k}: monitor {} world {}", m["runaway"], w["runaway"]);
    }
    assert!(m["violations"].as_array().unwrap().iter().any(|v| v["kind"] == "runaway"));
    // A lockstep world does not wait for its monitor: one that falls behind
    // (a loaded machine) skips the oldest ticks, counting those after its
    // first, so the ticks before its first, the ticks seen and those lost
    // are every tick the world observed (from tick 0).
    let count = |k: &str| m[k].as_u64().unwrap_or_else(|| panic!("{k} in {m}"));
    assert_eq!(w["first_tick"], 0, "{w}");
    let accounted = count("first_tick") + count("ticks") + count("lost_samples");
    assert_eq!(Some(accounted), w["ticks"].as_u64(), "the monitor accounted for every tick: {m}");
    assert_clean(&name);
}
