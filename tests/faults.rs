//! End-to-end fault tests with the real processes (issue 6): a lying agent
//! (NaN), a crashed agent with and without `--restart-dead`, a hung agent
//! (SIGSTOP). After each: the report says what happened, the exit code is 4
//! (degraded), and no iceoryx2 files remain.

mod common;

use std::time::Duration;

use common::{
    Scratch, agent_pid, agent_rows, assert_clean, run_name, scenario, scenario_with_simulation, signal, spawn_realtime,
    wait_for, wait_ticking, world,
};
use serde_json::Value;

fn run_with(name: &str, dir: &Scratch, extra: &[&str]) -> (i32, Value, String) {
    run_scenario(&scenario("swap.toml"), name, dir, extra)
}

fn run_scenario(sc: &std::path::Path, name: &str, dir: &Scratch, extra: &[&str]) -> (i32, Value, String) {
    let sum = dir.path(&format!("{name}.json"));
    let out = world()
        .args(["run", sc.to_str().unwrap(), "--run-name", name, "--duration", "1.5"])
        .arg("--summary")
        .arg(&sum)
        .args(extra)
        .output()
        .expect("world runs");
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    let v = std::fs::read_to_string(&sum).ok().and_then(|t| serde_json::from_str(&t).ok()).unwrap_or(Value::Null);
    (out.status.code().unwrap_or(-1), v, err)
}

fn faults(v: &Value) -> Vec<(String, u64, u64)> {
    v["faults"]
        .as_array()
        .map(|a| {
            a.iter()
                .map(|e| {
                    (
                        e["kind"].as_str().unwrap_or_default().to_owned(),
                        e["agents"][0].as_u64().unwrap_or(u64::MAX),
                        e["tick"].as_u64().unwrap_or(u64::MAX),
                    )
                })
                .collect()
        })
        .unwrap_or_default()
}

#[test]
fn a_lying_agent_is_rejected_and_braked() {
    let dir = Scratch::new("fault-nan");
    let name = run_name("nan");
    let (code, v, err) = run_with(&name, &dir, &["--inject", "2:nan@500"]);
    assert_eq!(code, 4, "{err}");
    assert_eq!(v["verdict"], "degraded");
    assert!(faults(&v).contains(&("agent_invalid".into(), 2, 500)), "{:?}", faults(&v));
    assert!(v["rejected_messages"].as_u64().unwrap() >= 1);
    assert!(err.contains("agent 2 sent a non-finite command"), "{err}");
    assert_eq!(v["ticks"], 1501, "the other agents ran to the end");
    assert_clean(&name);
}

#[test]
fn a_crashed_agent_is_detected_and_can_be_restarted() {
    let dir = Scratch::new("fault-crash");
    let brake = scenario_with_simulation(&dir, "swap.toml", "fault_fallback = \"brake\"");
    let clean_name = run_name("crash-clean");
    let clean = dir.path("clean.csv");
    let (code, _, err) = run_scenario(&brake, &clean_name, &dir, &["--record", clean.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    let name = run_name("crash");
    let rec = dir.path("crash.csv");
    let (code, v, err) =
        run_scenario(&brake, &name, &dir, &["--inject", "3:exit@300", "--record", rec.to_str().unwrap()]);
    assert_eq!(code, 4, "{err}");
    let f = faults(&v);
    assert!(f.iter().any(|(k, a, t)| k == "agent_dead" && *a == 3 && *t == 300), "{f:?}");
    assert_eq!(v["ticks"], 1501, "the others ran to the end");
    assert_eq!(v["safety_violations"], 0, "and stayed safe");
    // Up to the crash, the run is the clean one; from it, agent 3 gets the
    // (explicit) blind brake fallback u = −k q (k = brake_gain = 2 1/s): columns 5, 6 are q,
    // 7, 8 are u.
    let (crashed, clean) = (agent_rows(&rec), agent_rows(&clean));
    assert_eq!(crashed.len(), clean.len());
    for (a, b) in crashed.iter().zip(&clean) {
        if a.0 < 300 {
            assert!(
                a.2.iter().zip(&b.2).all(|(x, y)| x.to_bits() == y.to_bits()),
                "tick {} agent {} differs",
                a.0,
                a.1
            );
        } else if a.1 == 3 {
            let (q, u) = ([a.2[5], a.2[6]], [a.2[7], a.2[8]]);
            assert!(
                (u[0] + 2.0 * q[0]).abs() < 1e-12 && (u[1] + 2.0 * q[1]).abs() < 1e-12,
                "tick {}: u {u:?} q {q:?}",
                a.0
            );
        }
    }
    assert_clean(&name);
    assert_clean(&clean_name);

    let name = run_name("restart");
    let (code, v, err) = run_with(&name, &dir, &["--inject", "3:exit@300", "--restart-dead"]);
    assert_eq!(code, 4, "{err}");
    let f = faults(&v);
    assert!(f.iter().any(|(k, a, _)| k == "agent_restarted" && *a == 3), "{f:?}");
    assert!(f.iter().any(|(k, a, _)| k == "agent_recovered" && *a == 3), "the restarted agent rejoined: {f:?}");
    assert_clean(&name);
}

#[test]
fn a_hung_agent_is_declared_hung() {
    let dir = Scratch::new("fault-hang");
    // Injected hang (the agent stays alive but silent).
    let name = run_name("hang");
    let (code, v, err) = run_with(&name, &dir, &["--inject", "1:hang@200", "--agent-timeout-ms", "300"]);
    assert_eq!(code, 4, "{err}");
    assert!(faults(&v).contains(&("agent_hung".into(), 1, 200)), "{:?}", faults(&v));
    assert_clean(&name);

    // A real SIGSTOP mid-run.
    let name = run_name("sigstop");
    let (sum, rec) = (dir.path("stop.json"), dir.path("stop.csv"));
    let mut w = spawn_realtime(
        &name,
        "8",
        &["--agent-timeout-ms", "300", "--summary", sum.to_str().unwrap(), "--record", rec.to_str().unwrap()],
    );
    wait_ticking(&rec);
    signal(agent_pid(&name, "5").expect("agent 5 runs"), "STOP");
    assert!(wait_for(Duration::from_secs(60), || matches!(w.0.try_wait(), Ok(Some(_)))));
    assert_eq!(w.0.try_wait().unwrap().and_then(|s| s.code()), Some(4));
    let v: Value = serde_json::from_str(&std::fs::read_to_string(&sum).unwrap()).unwrap();
    assert!(faults(&v).iter().any(|(k, a, _)| k == "agent_hung" && *a == 5), "{:?}", faults(&v));
    assert!(v["deadline_misses_per_agent"][5].as_u64().unwrap() >= 200);
    assert_clean(&name);
}

#[test]
fn forged_commands_are_rejected_and_never_integrated() {
    // Agent 3 sends, at tick 400 and before its true command, a forged one
    // (u = (500, −500)): another scenario's hash, a future tick, or a past
    // tick. The world must count it and integrate only the true one, so the
    // recording equals a clean run's, byte for byte.
    let dir = Scratch::new("fault-forged");
    let clean_run = run_name("forged-clean");
    let clean = dir.path("clean.csv");
    let (code, _, err) = run_with(&clean_run, &dir, &["--record", clean.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    let expected = std::fs::read(&clean).expect("clean recording");
    for (fault, counter) in [("hash", "rejected_messages"), ("future", "rejected_messages"), ("past", "stale_commands")]
    {
        let name = run_name(&format!("forged-{fault}"));
        let rec = dir.path(&format!("{fault}.csv"));
        let inject = format!("3:{fault}@400");
        let (code, v, err) = run_with(&name, &dir, &["--inject", &inject, "--record", rec.to_str().unwrap()]);
        assert_eq!(code, 0, "{fault}: a rejected message alone does not degrade the run: {err}");
        assert!(v[counter].as_u64() >= Some(1), "{fault}: {counter} = {}", v[counter]);
        assert!(faults(&v).is_empty(), "{fault}: {:?}", faults(&v));
        assert!(
            std::fs::read(&rec).expect("recording") == expected,
            "{fault}: the forged command changed the trajectory"
        );
        assert_clean(&name);
    }
    assert_clean(&clean_run);
}

#[test]
fn a_sigkilled_agent_is_detected_and_can_be_restarted() {
    let dir = Scratch::new("fault-sigkill");
    for restart in [false, true] {
        let name = run_name(if restart { "sigkill-restart" } else { "sigkill" });
        let (sum, rec) = (dir.path(&format!("{name}.json")), dir.path(&format!("{name}.csv")));
        let mut extra = vec!["--summary", sum.to_str().unwrap(), "--record", rec.to_str().unwrap()];
        if restart {
            extra.push("--restart-dead");
        }
        let mut w = spawn_realtime(&name, "4", &extra);
        // Mid-run: the world ticks once every agent has said hello.
        wait_ticking(&rec);
        let victim = agent_pid(&name, "5").expect("agent 5 runs");
        signal(victim, "KILL");
        assert!(wait_for(Duration::from_secs(60), || matches!(w.0.try_wait(), Ok(Some(_)))));
        assert_eq!(w.0.try_wait().unwrap().and_then(|s| s.code()), Some(4), "restart {restart}: degraded");
        let v: Value = serde_json::from_str(&std::fs::read_to_string(&sum).unwrap()).unwrap();
        let f = faults(&v);
        assert!(f.iter().any(|(k, a, _)| k == "agent_dead" && *a == 5), "restart {restart}: {f:?}");
        assert_eq!(v["ticks"], 4001, "the others ran to the end");
        assert_eq!(v["safety_violations"], 0, "and stayed safe");
        if restart {
            assert!(f.iter().any(|(k, a, _)| k == "agent_restarted" && *a == 5), "{f:?}");
            assert!(f.iter().any(|(k, a, _)| k == "agent_recovered" && *a == 5), "the new agent 5 rejoined: {f:?}");
        }
        assert_clean(&name);
    }
}

/// A real-time run whose every agent hangs still stops on SIGTERM: with no
/// command left to wait for, the world checks for the signal each tick
/// (before the fix it raced through the remaining ticks, its deadline
/// sleeps ending at once once a signal was recorded, and ended "clean").
#[test]
fn sigterm_stops_a_run_whose_every_agent_hangs() {
    let dir = Scratch::new("fault-allhang");
    let name = run_name("allhang");
    let (sum, log) = (dir.path("s.json"), dir.path("err.txt"));
    let mut cmd = world();
    cmd.arg("run").arg(scenario("swap.toml"));
    cmd.args(["--run-name", &name, "--mode", "realtime", "--duration", "600", "--agent-timeout-ms", "200"]);
    for i in 0..8 {
        cmd.args(["--inject", &format!("{i}:hang@100")]);
    }
    let err = std::fs::File::create(&log).expect("log file");
    let child = cmd.arg("--summary").arg(&sum).stdout(std::process::Stdio::null()).stderr(err).spawn().expect("starts");
    let mut w = common::Killed(child);
    let taken_over = || std::fs::read_to_string(&log).map_or(0, |t| t.matches("taking over its control").count());
    assert!(wait_for(Duration::from_secs(60), || taken_over() == 8), "{}", std::fs::read_to_string(&log).unwrap());
    signal(w.0.id(), "TERM");
    assert!(
        wait_for(Duration::from_secs(30), || matches!(w.0.try_wait(), Ok(Some(_)))),
        "the world did not stop on SIGTERM"
    );
    let code = w.0.try_wait().unwrap().and_then(|s| s.code());
    let v: Value = serde_json::from_str(&std::fs::read_to_string(&sum).unwrap()).unwrap();
    assert_eq!(v["verdict"], "interrupted", "{v}");
    // The exit-code rule: a violation (here the certificate, while the hung
    // agents' last commands were held until their time-out) outranks the
    // interruption's 4.
    let violated = v["safety_violations"].as_u64() > Some(0) || v["certificate_violations"].as_u64() > Some(0);
    assert_eq!(code, Some(if violated { 3 } else { 4 }), "{v}");
    assert!(v["ticks"].as_u64() < Some(300_000), "ticks {}", v["ticks"]);
    assert_clean(&name);
}
