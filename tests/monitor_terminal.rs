//! The live view on a real terminal (a pseudo-terminal from `script`): when
//! the run ends and a key is pressed, the short report printed after leaving
//! the alternate screen stays readable — nothing leaves the alternate screen
//! again after it (that would move the cursor back to where the view started
//! and what follows would be written over the report).

mod common;

use std::io::{Read, Write};
use std::process::Stdio;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use common::{Killed, Scratch, leftovers, processes_of, run_name, scenario, wait_for, world};

/// Leaving the alternate screen (xterm's private mode 1049 reset).
const LEAVE_ALTERNATE: &[u8] = b"\x1b[?1049l";

fn find(hay: &[u8], needle: &[u8]) -> Vec<usize> {
    hay.windows(needle.len()).enumerate().filter(|(_, w)| *w == needle).map(|(i, _)| i).collect()
}

/// The bytes `child` writes on stdout, collected by a thread as they come.
fn collect(child: &mut std::process::Child) -> Arc<Mutex<Vec<u8>>> {
    let out = Arc::new(Mutex::new(Vec::new()));
    let mut pipe = child.stdout.take().expect("piped stdout");
    let sink = Arc::clone(&out);
    std::thread::spawn(move || {
        let mut buf = [0u8; 4096];
        while let Ok(n) = pipe.read(&mut buf) {
            if n == 0 {
                break;
            }
            sink.lock().expect("output lock").extend_from_slice(&buf[..n]);
        }
    });
    out
}

#[test]
fn the_report_after_the_final_view_is_not_overwritten() {
    let dir = Scratch::new("monitor-terminal");
    let run = run_name("term");
    let summary = dir.path("monitor.json");
    let inner = format!(
        "stty rows 24 cols 80; exec {} --run-name {run} --wait-s 60 --summary {}",
        env!("CARGO_BIN_EXE_monitor"),
        summary.display()
    );
    let mut term = Killed(
        common::binary("script")
            .args(["-q", "-e", "-c", &inner, "/dev/null"])
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .expect("script starts"),
    );
    let out = collect(&mut term.0);
    let has = |s: &str| !find(&out.lock().expect("output lock"), s.as_bytes()).is_empty();
    assert!(wait_for(Duration::from_secs(30), || has("waiting")), "the monitor never said it was waiting");
    let status = world()
        .arg("run")
        .arg(scenario("swap.toml"))
        .args(["--run-name", &run, "--mode", "realtime", "--duration", "1"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .expect("world runs");
    assert!(status.success(), "the world's run failed: {status}");
    assert!(wait_for(Duration::from_secs(30), || has("press any key")), "no final view");
    term.0.stdin.as_mut().expect("piped stdin").write_all(b" ").expect("a key press");
    assert!(wait_for(Duration::from_secs(30), || summary.exists()), "the monitor did not end after the key press");
    assert!(wait_for(Duration::from_secs(30), || term.0.try_wait().is_ok_and(|s| s.is_some())), "script hangs");
    let bytes = out.lock().expect("output lock").clone();
    let report = find(&bytes, b"monitor: the run ended");
    let leaves = find(&bytes, LEAVE_ALTERNATE);
    assert!(!report.is_empty(), "no final report: {}", String::from_utf8_lossy(&bytes));
    assert_eq!(leaves.len(), 1, "the alternate screen is left {} times", leaves.len());
    assert!(leaves[0] < report[0], "the report was printed inside the alternate screen");
    assert!(processes_of(&run).is_empty(), "processes of the run are left");
    assert!(leftovers(&run).is_empty(), "files of the run are left: {:?}", leftovers(&run));
}
