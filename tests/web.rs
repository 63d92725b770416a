//! The live map, the replay page and MCAP recordings, checked from outside:
//! an MCAP recording read back by an independent reader (the `mcap` Python
//! package) against the CSV of the same run; the pages loaded in headless
//! Chromium during a real run and for a recording.

mod common;
#[path = "web/tools.rs"]
mod tools;

use common::{Scratch, scenario, world};
use serde_json::Value;

/// The CSV's agent rows and tick rows, and the fields of one agent row.
fn csv_figures(csv: &std::path::Path, tick: u64, agent: i64) -> (usize, usize, Vec<f64>) {
    let text = std::fs::read_to_string(csv).expect("the CSV");
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().expect("a header").split(',').collect();
    let (mut agents, mut ticks, mut sample) = (0, 0, Vec::new());
    for l in lines {
        let f: Vec<&str> = l.split(',').collect();
        let a: i64 = f[2].parse().expect("agent id");
        if a < 0 {
            ticks += 1;
            continue;
        }
        agents += 1;
        if f[0] == tick.to_string() && a == agent {
            let at = |name: &str| f[header.iter().position(|h| *h == name).expect(name)].parse::<f64>().expect(name);
            sample = ["px", "py", "qx", "qy", "ux", "uy", "c", "B"].iter().map(|n| at(n)).collect();
        }
    }
    (agents, ticks, sample)
}

#[test]
fn an_mcap_recording_read_by_the_mcap_package_equals_the_csv_of_the_same_run() {
    let py = match tools::python_with_mcap() {
        Ok(p) => p,
        Err(why) => return tools::skip("the MCAP read-back", &why),
    };
    let dir = Scratch::new("web-mcap");
    let (csv, mcap) = (dir.path("run.csv"), dir.path("run.mcap"));
    for rec in [&csv, &mcap] {
        let mut w = world();
        w.arg("run").arg(scenario("two-agents.toml")).arg("--in-process").arg("--record").arg(rec);
        let out = w.arg("--summary").arg(dir.path("s.json")).output().expect("world runs");
        assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    }
    let got = read_mcap(&py, &mcap, 4321, 1);
    let (agent_rows, tick_rows, row) = csv_figures(&csv, 4321, 1);
    assert_eq!(got["counts"]["/agents"], agent_rows, "one /agents message per CSV agent row: {got}");
    assert_eq!(got["counts"]["/certificate"], tick_rows, "one /certificate message per CSV tick row");
    assert_eq!(got["counts"]["/obstacles"], tick_rows, "the scenario's obstacle, every tick");
    for topic in ["/agents", "/certificate", "/obstacles"] {
        let ch = &got["channels"][topic];
        assert_eq!(
            (ch["schema_encoding"].as_str(), ch["message_encoding"].as_str()),
            (Some("jsonschema"), Some("json"))
        );
    }
    // What made the run (written first, docs/runtime.md §23), then the sidecar's JSON.
    assert_eq!(got["metadata"], serde_json::json!(["safeswarm.run", "safeswarm"]));
    let s = &got["sample"];
    let v = |k: &str, i: usize| s[k][i].as_f64().expect(k);
    let mcap_row = [
        v("p", 0),
        v("p", 1),
        v("q", 0),
        v("q", 1),
        v("u", 0),
        v("u", 1),
        s["c"].as_f64().unwrap(),
        s["B"].as_f64().unwrap(),
    ];
    assert_eq!(mcap_row.to_vec(), row, "agent 1 at tick 4321: the same numbers, bit for bit");
    assert_eq!(s["log_time"], 4_321_000_000u64, "log time is the simulated time t = k dt [ns]");
    assert!(s["publish_time"].as_u64().unwrap() > 1_600_000_000_000_000_000, "publish time is the wall clock [ns]");
    let plots = common::monitor().arg("plot").arg(&mcap).arg("--out").arg(dir.path("fig")).output().expect("plot");
    assert_eq!(plots.status.code(), Some(0), "monitor plot reads MCAP: {}", String::from_utf8_lossy(&plots.stderr));
    assert!(dir.path("fig/trajectories.svg").exists());
}

/// Runs `tests/web/read_mcap.py` on `mcap`, sampling agent `agent` at `tick`.
fn read_mcap(py: &std::path::Path, mcap: &std::path::Path, tick: u64, agent: usize) -> Value {
    let script = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/web/read_mcap.py");
    let mut cmd = std::process::Command::new(py);
    let out = cmd.arg(script).arg(mcap).arg(tick.to_string()).arg(agent.to_string()).output().expect("python runs");
    assert!(out.status.success(), "the mcap package reads the file: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).expect("the reader's JSON")
}

#[test]
fn a_violation_is_an_event_of_the_mcap_recording() {
    let py = match tools::python_with_mcap() {
        Ok(p) => p,
        Err(why) => return tools::skip("the MCAP events read-back", &why),
    };
    let dir = Scratch::new("web-mcap-events");
    let (mcap, summary) = (dir.path("unsafe.mcap"), dir.path("s.json"));
    let mut w = world();
    w.arg("run").arg(scenario("two-agents.toml")).args(["--in-process", "--no-safety", "--record"]).arg(&mcap);
    let out = w.arg("--summary").arg(&summary).output().expect("world runs");
    assert_eq!(out.status.code(), Some(3), "without the safety controller the agents collide");
    let s: Value = serde_json::from_str(&std::fs::read_to_string(&summary).expect("summary")).expect("JSON");
    let violations = s["violations"].as_array().expect("violations").len();
    assert!(violations > 0);
    let got = read_mcap(&py, &mcap, 0, 0);
    assert_eq!(got["counts"]["/events"], violations, "one /events message per violation of the summary: {got}");
    assert_eq!(got["channels"]["/events"]["schema"], "safeswarm.Event");
}

/// An agent's fault is the world's, not the verifier's: it reaches the
/// MCAP's /events at the end of the run, with every violation.
#[test]
fn an_agents_fault_is_an_event_of_the_worlds_mcap_recording() {
    let py = match tools::python_with_mcap() {
        Ok(p) => p,
        Err(why) => return tools::skip("the MCAP fault read-back", &why),
    };
    let dir = Scratch::new("web-mcap-faults");
    let (mcap, summary) = (dir.path("fault.mcap"), dir.path("s.json"));
    let run = run_name("web-fault");
    let mut w = world();
    w.arg("run").arg(scenario("two-agents.toml")).args(["--run-name", &run, "--inject", "1:exit@100", "--record"]);
    let out = w.arg(&mcap).arg("--summary").arg(&summary).output().expect("world runs");
    assert_eq!(out.status.code(), Some(4), "a dead agent degrades the run: {}", String::from_utf8_lossy(&out.stderr));
    let s: Value = serde_json::from_str(&std::fs::read_to_string(&summary).expect("summary")).expect("JSON");
    let events = s["violations"].as_array().expect("violations").len() + s["faults"].as_array().expect("faults").len();
    assert!(s["faults"].as_array().is_some_and(|f| f.iter().any(|e| e["kind"] == "agent_dead")), "{s}");
    let got = read_mcap(&py, &mcap, 0, 0);
    assert_eq!(got["counts"]["/events"], events, "one /events message per violation and fault: {got}");
    assert!(leftovers(&run).is_empty(), "the run left files");
}

#[path = "web/cdp.rs"]
mod cdp;
#[path = "web/live.rs"]
mod live;

use std::process::Stdio;
use std::sync::Mutex;
use std::time::Duration;

use common::{Killed, leftovers, run_name};
use live::{STATE, browser, served_url, web_monitor};

/// One browser test at a time: each drives a real-time run, a monitor and
/// Chromium, on a machine with few cores.
static SERIAL: Mutex<()> = Mutex::new(());

/// A real-time swap under `run` for `duration` s, recording to `csv`.
fn realtime_swap(run: &str, duration: &str, csv: &std::path::Path, extra: &[&str]) -> Killed {
    let child = world()
        .arg("run")
        .arg(scenario("swap.toml"))
        .args(["--run-name", run, "--mode", "realtime", "--duration", duration, "--record"])
        .arg(csv)
        .args(extra)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("world starts");
    Killed(child)
}

/// Positions (x, y) per agent at `tick` in a recording CSV.
fn csv_positions(csv: &std::path::Path, tick: u64) -> Vec<[f64; 2]> {
    let text = std::fs::read_to_string(csv).expect("the CSV");
    let prefix = format!("{tick},");
    text.lines()
        .filter(|l| l.starts_with(&prefix))
        .map(|l| l.split(',').collect::<Vec<_>>())
        .filter(|f| f[2] != "-1")
        .map(|f| [f[3].parse().expect("px"), f[4].parse().expect("py")])
        .collect()
}

fn drawn_positions(state: &Value) -> Vec<[f64; 2]> {
    let agents = state["agents"].as_array().expect("drawn agents");
    agents.iter().map(|a| [a["x"].as_f64().expect("x"), a["y"].as_f64().expect("y")]).collect()
}

/// Where a test's screenshot goes to be looked at: `web-screenshots/` in
/// cargo's scratch folder for tests (`target/tmp/`).
fn save_screenshot(name: &str, png: &[u8]) {
    assert!(png.starts_with(b"\x89PNG"), "a PNG screenshot");
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("web-screenshots");
    std::fs::create_dir_all(&dir).expect("screenshot folder");
    std::fs::write(dir.join(name), png).expect("screenshot written");
}

#[test]
fn the_live_map_draws_every_agent_at_the_truths_position_with_the_verdict() {
    let _serial = SERIAL.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
    let dir = Scratch::new("web-live");
    let run = run_name("web-live");
    let csv = dir.path("truth.csv");
    let monitor_mcap = dir.path("monitor.mcap");
    let (mut monitor, url) = web_monitor(&run, &monitor_mcap);
    let mut world = realtime_swap(&run, "8", &csv, &[]);
    let Some(mut b) = browser(&dir, &url) else { return };
    let ready = |v: &Value| v["ready"] == true && v["agents"].as_array().is_some_and(|a| a.len() == 8);
    let (state, ok) = b.wait_for(STATE, Duration::from_secs(60), ready);
    assert!(ok, "the page draws the 8 agents of the swap within 60 s: {state}");
    // A later frame than the first one drawn: the map moves with the run.
    let first = state["tick"].as_u64();
    let moved = |v: &Value| ready(v) && v["tick"].as_u64() > first;
    let (state, ok) = b.wait_for(STATE, Duration::from_secs(10), moved);
    assert!(ok, "the map draws a later tick than {first:?}: {state}");
    assert_eq!(state["mode"], "live");
    assert_eq!(state["verdict"], "safe", "the verdict text of a safe run");
    let png = b.screenshot();
    save_screenshot("live-map.png", &png);
    let tick = state["tick"].as_u64().expect("the drawn tick");
    let status = world.0.wait().expect("the world ends");
    assert_eq!(status.code(), Some(0), "the swap is safe");
    let truth = csv_positions(&csv, tick);
    assert_eq!(drawn_positions(&state), truth, "the markers sit at the truth of tick {tick}");
    drop(b);
    let ended = common::wait_for(Duration::from_secs(30), || monitor.0.try_wait().is_ok_and(|s| s.is_some()));
    assert!(ended, "the monitor ends with the run");
    match tools::python_with_mcap() {
        Ok(py) => {
            let got = read_mcap(&py, &monitor_mcap, tick, 3);
            let p = &got["sample"]["p"];
            assert_eq!([p[0].as_f64(), p[1].as_f64()], [Some(truth[3][0]), Some(truth[3][1])], "{got}");
            assert_eq!(got["counts"]["/agents"].as_u64(), got["counts"]["/certificate"].as_u64().map(|n| 8 * n));
        }
        Err(why) => tools::skip("the monitor's MCAP read-back", &why),
    }
    drop(monitor);
    assert!(common::wait_for(Duration::from_secs(10), || leftovers(&run).is_empty()), "{:?}", leftovers(&run));
}

#[test]
fn a_violation_turns_the_agent_red_and_the_verdict_violated_in_a_no_safety_run() {
    let _serial = SERIAL.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
    let dir = Scratch::new("web-red");
    let run = run_name("web-red");
    let (monitor, url) = web_monitor(&run, &dir.path("monitor.csv"));
    let world = realtime_swap(&run, "10", &dir.path("truth.csv"), &["--no-safety"]);
    let Some(mut b) = browser(&dir, &url) else { return };
    let red = |v: &Value| v["agents"].as_array().is_some_and(|a| a.iter().any(|x| x["red"] == true));
    let (state, ok) = b.wait_for(STATE, Duration::from_secs(90), red);
    assert!(ok, "an agent turns red within 90 s: {state}");
    for a in state["agents"].as_array().expect("agents") {
        let m = a["margin"].as_f64().unwrap_or(f64::NEG_INFINITY);
        assert_eq!(a["red"] == true, m <= 0.0, "red exactly when the tightest margin is ≤ 0: {a}");
    }
    assert!(state["verdict"].as_str().is_some_and(|v| v.starts_with("violated")), "{state}");
    save_screenshot("live-map-violation.png", &b.screenshot());
    drop(b);
    // Stopped, not killed: a killed world would leave its run's files.
    world.terminate();
    monitor.terminate();
    assert!(common::wait_for(Duration::from_secs(10), || leftovers(&run).is_empty()), "{:?}", leftovers(&run));
}

#[test]
fn the_replay_page_shows_the_recording_at_the_slider_s_time() {
    let _serial = SERIAL.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
    let dir = Scratch::new("web-replay");
    let csv = dir.path("run.csv");
    let out =
        world().arg("run").arg(scenario("two-agents.toml")).arg("--in-process").arg("--record").arg(&csv).output();
    assert_eq!(out.expect("world runs").status.code(), Some(0));
    let mut child = common::monitor()
        .arg("view")
        .arg(&csv)
        .args(["--web", "127.0.0.1:0"])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("monitor view starts");
    let url = served_url(&mut child);
    let _view = Killed(child);
    let Some(mut b) = browser(&dir, &url) else { return };
    let (state, ok) = b.wait_for(STATE, Duration::from_secs(30), |v| v["ready"] == true);
    assert!(ok, "the replay page draws within 30 s: {state}");
    // 12 001 ticks: every 5th is a frame (at most 3000), the last included.
    assert_eq!((state["mode"].as_str(), state["frames"].as_u64()), (Some("replay"), Some(2401)));
    b.eval("window.safeswarm.seek(1200)");
    let state = b.eval(STATE);
    assert_eq!(state["tick"], 6000, "frame 1200 is tick 6000");
    assert_eq!(drawn_positions(&state), csv_positions(&csv, 6000), "the markers at the recording's tick 6000");
    assert_eq!(state["verdict"], "safe");
    // A click on agent 1's marker shows its row.
    let one = &state["agents"][1];
    b.click(one["px"].as_f64().expect("px"), one["py"].as_f64().expect("py"));
    let (row, shown) = b.wait_for("document.getElementById('agent').innerText", Duration::from_secs(10), |v| {
        v.as_str().is_some_and(|t| t.contains("c_i"))
    });
    assert!(shown, "the clicked agent's row is shown: {row}");
    let row = row.as_str().unwrap_or_default();
    assert!(row.starts_with("agent\t1") && row.contains("B_i") && row.contains("‖δ_i‖"), "{row:?}");
    assert_eq!(b.eval(STATE)["selected"], 1);
    save_screenshot("replay.png", &b.screenshot());
}
