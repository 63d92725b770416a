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
    let script = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/web/read_mcap.py");
    let out = std::process::Command::new(py).arg(script).arg(&mcap).args(["4321", "1"]).output().expect("python");
    assert!(out.status.success(), "the mcap package reads the file: {}", String::from_utf8_lossy(&out.stderr));
    let got: Value = serde_json::from_slice(&out.stdout).expect("the reader's JSON");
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
    assert_eq!(got["metadata"], serde_json::json!(["safeswarm"]));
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
