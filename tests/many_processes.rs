//! End-to-end tests of the runtime at scale (docs/runtime.md §24): 256
//! agent processes connect and tick, and the fast wake path is the default
//! wherever it applies (`--wake auto`).

mod common;

use std::process::Stdio;
use std::time::Duration;

use common::{Killed, Scratch, assert_clean, json, run_name, scenario, wait_for, world};

/// How long the 256-agent run may take in all before the test fails (its
/// processes are stopped on the way out) [s]; it took 18–45 s on two
/// loaded vCPUs, 2–3 s quiet.
const N256_LIMIT_S: u64 = 300;

/// 256 agent processes of the stress ring start, say hello and run 6
/// lockstep ticks; before the scale work they never all connected (an
/// agent waited 10 s for the static data the world handed out only after
/// its last spawn, and every agent scanned every node's files each 100 ms).
#[test]
fn two_hundred_fifty_six_agent_processes_connect_and_tick() {
    let dir = Scratch::new("scale-256");
    let name = run_name("scale-256");
    let summary = dir.path("s.json");
    let mut w = Killed(
        world()
            .arg("run")
            .arg(scenario("stress.toml"))
            .args(["--run-name", &name, "--agents", "256", "--duration", "0.005", "--summary"])
            .arg(&summary)
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .expect("world starts"),
    );
    let ended = wait_for(Duration::from_secs(N256_LIMIT_S), || matches!(w.0.try_wait(), Ok(Some(_))));
    assert!(ended, "256 agents did not finish 6 ticks within {N256_LIMIT_S} s");
    let status = w.0.wait().expect("world reaped");
    let mut err = String::new();
    if let Some(mut e) = w.0.stderr.take() {
        let _ = std::io::Read::read_to_string(&mut e, &mut err);
    }
    assert_eq!(status.code(), Some(0), "{err}");
    let s = json(&summary);
    assert_eq!(s["ticks"], 6, "{s}");
    assert_eq!(s["verdict"], "safe", "{s}");
    assert_clean(&name);
}

/// A run's stderr (the run's round-trip line names the wake path taken).
fn run_stderr(name: &str, extra: &[&str]) -> (i32, String) {
    common::code_and_stderr(
        world()
            .arg("run")
            .arg(scenario("swap.toml"))
            .args(["--run-name", name, "--duration", "0.05"])
            .args(extra)
            .stdout(Stdio::null()),
    )
}

/// `world run` without `--wake` takes the futex path with the world's own
/// agents and the events path with a program of the user's; `--wake
/// events` is still honoured.
#[test]
fn the_futex_path_is_the_default_where_it_applies() {
    let name = run_name("wake-auto");
    let (code, err) = run_stderr(&name, &[]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("round trip (futex wake)"), "{err}");
    let (code, err) = run_stderr(&name, &["--wake", "events"]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("round trip (events wake)"), "{err}");
    let agent = env!("CARGO_BIN_EXE_agent");
    let (code, err) = run_stderr(&name, &["--agent-bin", agent]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("round trip (events wake)"), "a user's program wakes on its events: {err}");
    assert_clean(&name);
}

/// `world stress` without `--wake` or `--rt-place` reports the futex path
/// (JSON `wake`, and the table's heading).
#[test]
fn stress_takes_the_futex_path_by_default() {
    let name = run_name("stress-auto");
    let (code, report, err) = common::code_json_stderr(world().arg("stress").arg(scenario("stress.toml")).args([
        "--rate-hz",
        "500",
        "--duration",
        "0.1",
        "--floor-s",
        "0",
        "--json",
        "--run-name",
        &name,
    ]));
    assert_eq!(code, 0, "{err}");
    assert_eq!(report["wake"], "futex", "{report}");
    assert_clean(&name);
}
