//! Outputs that fail or block: a closed terminal or a full stderr must not
//! turn a run into a panic (exit 101, no summary, files left), and a FIFO
//! named as an output or a recording is refused at once, not waited on.
//! Every wait is bounded; every run cleans up.

mod common;

use std::fs::File;
use std::process::{Child, Command, Stdio};
use std::time::Duration;

use common::{Killed, Scratch, agent, leftovers, monitor, run_name, scenario, wait_for, world};
use serde_json::Value;

/// `cmd` with stdout discarded and stderr on `/dev/full` (every write to it
/// fails with ENOSPC, as one to a closed terminal fails with EIO).
fn with_full_stderr(mut cmd: Command) -> Killed {
    let full = File::options().write(true).open("/dev/full").expect("/dev/full opens");
    Killed(cmd.stdout(Stdio::null()).stderr(full).spawn().expect("the binary starts"))
}

/// The exit code of `child` within `secs` seconds (bounded: fails the test
/// on a hang; a signal death is `128 + signal`).
fn code_within(child: &mut Child, secs: u64) -> i32 {
    use std::os::unix::process::ExitStatusExt;
    let mut status = None;
    let ended = wait_for(Duration::from_secs(secs), || {
        status = child.try_wait().expect("try_wait");
        status.is_some()
    });
    assert!(ended, "the process did not end within {secs} s");
    let s = status.unwrap();
    s.code().unwrap_or_else(|| 128 + s.signal().unwrap_or(0))
}

#[test]
fn a_run_whose_stderr_fails_still_ends_cleanly_with_its_summary() {
    let dir = Scratch::new("review-stderr-run");
    let run = run_name("rv-stderr");
    let summary = dir.path("summary.json");
    let mut cmd = world();
    cmd.arg("run").arg(scenario("swap.toml")).args(["--duration", "0.3", "--run-name", &run, "--summary"]);
    cmd.arg(&summary);
    let mut w = with_full_stderr(cmd);
    assert_eq!(code_within(&mut w.0, 60), 0, "a safe run whose stderr is full exits 0, not 101");
    let v: Value = serde_json::from_str(&std::fs::read_to_string(&summary).expect("the summary is written")).unwrap();
    assert_eq!(v["verdict"], "safe");
    assert_eq!(v["ticks"], 301);
    assert!(leftovers(&run).is_empty(), "files left: {:?}", leftovers(&run));
}

#[test]
fn a_monitor_and_an_agent_whose_stderr_fails_keep_their_exit_codes() {
    let run = run_name("rv-stderr-procs");
    let mut cmd = monitor();
    cmd.args(["--run-name", &run, "--headless", "--wait-s", "0.2"]);
    let mut m = with_full_stderr(cmd);
    assert_eq!(code_within(&mut m.0, 30), 1, "no world within --wait-s: exit 1");
    let mut cmd = agent();
    cmd.args(["--run-name", &run, "--id", "0"]);
    let mut a = with_full_stderr(cmd);
    assert_eq!(code_within(&mut a.0, 30), 2, "an agent without credentials: exit 2");
    let mut cmd = world();
    cmd.args(["run", "/nonexistent/scenario.toml"]);
    let mut w = with_full_stderr(cmd);
    assert_eq!(code_within(&mut w.0, 30), 2, "a missing scenario: exit 2");
    assert!(leftovers(&run).is_empty(), "files left: {:?}", leftovers(&run));
}

#[test]
fn a_fifo_as_an_output_is_refused_at_once_not_waited_on() {
    let dir = Scratch::new("review-fifo-output");
    let fifo = dir.path("out.json");
    let made = Command::new("mkfifo").arg(&fifo).status().expect("mkfifo runs");
    assert!(made.success(), "mkfifo {}", fifo.display());
    let run = run_name("rv-fifo");
    let mut cmds = Vec::new();
    for flag in ["--summary", "--record"] {
        let mut w = world();
        w.arg("run").arg(scenario("swap.toml")).args(["--duration", "0.2", "--run-name", &run, flag]).arg(&fifo);
        cmds.push((format!("world run {flag}"), w));
    }
    let mut m = monitor();
    m.args(["--run-name", &run, "--headless", "--wait-s", "0.2", "--summary"]).arg(&fifo);
    cmds.push(("monitor --summary".into(), m));
    for (what, mut cmd) in cmds {
        let err = dir.path("err.txt");
        let child = cmd.stdout(Stdio::null()).stderr(File::create(&err).unwrap()).spawn().expect("starts");
        let mut child = Killed(child);
        assert_eq!(code_within(&mut child.0, 20), 2, "{what}: a FIFO output exits 2");
        let text = std::fs::read_to_string(&err).unwrap();
        assert!(text.contains("out.json: is a FIFO") && text.lines().count() <= 6, "{what}: {text}");
    }
    assert!(leftovers(&run).is_empty(), "files left: {:?}", leftovers(&run));
}

#[test]
fn plotting_a_fifo_recording_is_refused_at_once() {
    let dir = Scratch::new("review-fifo-plot");
    let rec = dir.path("r.csv");
    let made = world()
        .arg("run")
        .arg(scenario("swap.toml"))
        .args(["--in-process", "--duration", "0.05", "--record"])
        .arg(&rec)
        .output()
        .expect("world runs");
    assert_eq!(made.status.code(), Some(0), "{}", String::from_utf8_lossy(&made.stderr));
    std::fs::remove_file(&rec).unwrap();
    let fifo = Command::new("mkfifo").arg(&rec).status().expect("mkfifo runs");
    assert!(fifo.success(), "mkfifo {}", rec.display());
    let err = dir.path("err.txt");
    let mut plot = Killed(
        monitor()
            .arg("plot")
            .arg(&rec)
            .arg("--out")
            .arg(dir.path("figs"))
            .stdout(Stdio::null())
            .stderr(File::create(&err).unwrap())
            .spawn()
            .expect("monitor plot starts"),
    );
    assert_eq!(code_within(&mut plot.0, 20), 2, "a FIFO recording exits 2, not a wait for a writer");
    let text = std::fs::read_to_string(&err).unwrap();
    assert!(text.contains("r.csv") && text.contains("a FIFO"), "{text}");
}
