//! Recordings survive their writer (issue 27, item 3): a world killed with
//! SIGKILL mid-run leaves a CSV (its sidecar written at the start) and an
//! MCAP (complete chunks) that `monitor plot` and `monitor view` read; a
//! CSV whose last line is cut is read without it, with a warning; a world
//! whose agents never connect writes its summary with the reason.

mod common;

use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Child, Stdio};
use std::time::Duration;

use common::{Killed, Scratch, leftovers, processes_of, run_name, scenario, signal, wait_for, world};
use serde_json::Value;

/// Bytes the recording must have reached before the world is killed (the
/// writers buffer 1 MiB, so several buffers and MCAP chunks are on disk).
const GROWN: u64 = 3 << 20;

fn s(p: &Path) -> &str {
    p.to_str().expect("UTF-8 path")
}

fn size(p: &Path) -> u64 {
    std::fs::metadata(p).map_or(0, |m| m.len())
}

/// Removes what a killed world left in /dev/shm and its root (only this
/// run's files, named by the namespace's own rule).
fn remove_leftovers(run: &str) {
    for f in leftovers(run) {
        let p = Path::new(&f);
        let _ = if p.is_dir() { std::fs::remove_dir_all(p) } else { std::fs::remove_file(p) };
    }
}

/// Kills the world and the agents of `run`, waits (bounded) until they are
/// gone, and removes the run's shared memory.
fn kill_run(world: &mut Killed, run: &str) {
    signal(world.0.id(), "KILL");
    let _ = world.0.wait();
    if !wait_for(Duration::from_secs(5), || processes_of(run).is_empty()) {
        for pid in processes_of(run) {
            signal(pid, "KILL");
        }
        wait_for(Duration::from_secs(5), || processes_of(run).is_empty());
    }
    remove_leftovers(run);
}

/// A real-time swap recording to `record`, killed with SIGKILL once the
/// file has grown past [`GROWN`] bytes (at most 60 s).
fn killed_recording(run: &str, record: &Path) {
    let child = world()
        .arg("run")
        .arg(scenario("swap.toml"))
        .args(["--run-name", run, "--mode", "realtime", "--duration", "60", "--record", s(record)])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("world starts");
    let mut w = Killed(child);
    let grown = wait_for(Duration::from_secs(60), || size(record) > GROWN);
    let finished = matches!(w.0.try_wait(), Ok(Some(_)));
    kill_run(&mut w, run);
    assert!(grown && !finished, "the recording grew to {} bytes before the kill (finished: {finished})", size(record));
    assert!(leftovers(run).is_empty(), "left: {:?}", leftovers(run));
}

/// `monitor plot` on `record` exits 0 and draws the trajectories.
fn plots(record: &Path, out: &Path) -> String {
    let o = common::monitor().arg("plot").arg(record).arg("--out").arg(out).output().expect("monitor plot runs");
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(o.status.code(), Some(0), "monitor plot {}: {err}", record.display());
    assert!(out.join("trajectories.svg").exists(), "no trajectories.svg: {err}");
    err
}

/// The URL line of a `monitor view` (at most 60 s), or its stderr up to its
/// exit when it does not serve.
fn served(child: &mut Child) -> Result<String, String> {
    let stderr = child.stderr.take().expect("stderr piped");
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let mut seen = String::new();
        for line in BufReader::new(stderr).lines().map_while(Result::ok) {
            if line.contains("http://") {
                let _ = tx.send(Ok(line));
                return;
            }
            seen.push_str(&line);
            seen.push('\n');
        }
        let _ = tx.send(Err(seen));
    });
    rx.recv_timeout(Duration::from_secs(60)).unwrap_or_else(|_| Err("no URL line within 60 s".into()))
}

/// `monitor view` on `record` starts serving; stopped afterwards.
fn views(record: &Path) {
    let child = common::monitor()
        .arg("view")
        .arg(record)
        .args(["--web", "127.0.0.1:0"])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("monitor view starts");
    let mut view = Killed(child);
    let got = served(&mut view.0);
    assert!(got.is_ok(), "monitor view {} does not serve: {got:?}", record.display());
}

#[test]
fn a_killed_worlds_csv_has_its_sidecar_and_is_plotted_and_viewed() {
    let dir = Scratch::new("survive-csv");
    let run = run_name("svcsv");
    let csv = dir.path("x.csv");
    killed_recording(&run, &csv);
    assert!(dir.path("x.csv.meta.json").exists(), "the sidecar is written at the start");
    plots(&csv, &dir.path("fig"));
    views(&csv);
}

#[test]
fn a_killed_worlds_mcap_is_read_up_to_its_last_complete_chunk() {
    let dir = Scratch::new("survive-mcap");
    let run = run_name("svmcap");
    let mcap = dir.path("x.mcap");
    killed_recording(&run, &mcap);
    let err = plots(&mcap, &dir.path("fig"));
    assert!(err.contains("warning") && err.contains(s(&mcap)), "the cut tail is reported: {err}");
    views(&mcap);
}

#[test]
fn a_csv_with_its_last_line_cut_is_read_without_it_and_a_warning() {
    let dir = Scratch::new("survive-cut");
    let csv = dir.path("x.csv");
    let out = world()
        .arg("run")
        .arg(scenario("two-agents.toml"))
        .args(["--in-process", "--duration", "1", "--record", s(&csv), "--summary", s(&dir.path("s.json"))])
        .output()
        .expect("world runs");
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    let text = std::fs::read_to_string(&csv).expect("the CSV");
    let lines = text.lines().count();
    let last = text.trim_end().rsplit('\n').next().expect("a last line");
    let cut = text.len() - 1 - last.len() / 2;
    std::fs::write(&csv, &text[..cut]).expect("cut the last line");
    let err = plots(&csv, &dir.path("fig"));
    let line = format!("line {lines}");
    assert!(err.contains("warning") && err.contains(s(&csv)) && err.contains(&line), "warned of {line}: {err}");
}

#[test]
fn a_world_whose_agents_never_connect_writes_its_summary_with_the_reason() {
    let dir = Scratch::new("survive-noconn");
    let run = run_name("svnoconn");
    let sum = dir.path("s.json");
    let out = world()
        .arg("run")
        .arg(scenario("swap.toml"))
        .args(["--run-name", &run, "--agent-bin", "/bin/false", "--summary", s(&sum)])
        .output()
        .expect("world runs");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    let text = std::fs::read_to_string(&sum).unwrap_or_default();
    let v: Value = serde_json::from_str(&text).unwrap_or(Value::Null);
    assert_eq!(v["verdict"], "failed", "the summary: {text:?}; stderr: {err}");
    assert_eq!(v["ticks"], 0, "{text}");
    let reason = v["error"].as_str().unwrap_or_default();
    assert!(reason.contains("before connecting") || reason.contains("did not connect"), "the reason: {reason:?}");
    assert!(err.contains(reason), "the same reason on stderr: {err}");
    assert!(wait_for(Duration::from_secs(3), || leftovers(&run).is_empty()), "left: {:?}", leftovers(&run));
    assert!(processes_of(&run).is_empty(), "alive: {:?}", processes_of(&run));
}
