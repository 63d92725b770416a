//! The programs a user runs on host B (docs/runtime.md §19, §21): a program
//! of the user's own as host B's agents (`world join --agent-bin`), a monitor
//! on host B attached through a bridge of its own (`monitor --connect`),
//! and `world stress` with remote agents reporting the bridge's stage. The
//! two hosts on one machine: tests/common/hosts.rs (network namespaces as
//! root, else loopback TCP; each test says which it ran).

mod common;

use std::path::Path;

use common::hosts::{Hosts, Side, ended_safe, example, finish, port_free, spawn_quiet, summary, text};
use common::{Killed, nominal_at_start, scenario};
use serde_json::Value;

/// `world join --agent-bin examples/custom_agent`: host B's four agents are
/// the user's program (its swirl is in the recorded û of agent 4, a local
/// agent keeps the swap's), every command is admitted, and the run is safe.
#[test]
fn join_with_agent_bin_runs_the_users_program_as_the_remote_agents_and_the_run_is_safe() {
    let h = Hosts::new("agentbin", "g", 7451);
    let (rec, sum) = (h.dir.path("bin.csv"), h.dir.path("bin.json"));
    let world = spawn_quiet(
        h.world_a("run", &scenario("swap.toml"))
            .args(["--duration", "1.5", "--agent-timeout-ms", "20000", "--record"])
            .arg(&rec)
            .arg("--summary")
            .arg(&sum),
    );
    let custom = example("custom_agent");
    let join = h.join_with("4,5,6,7", &["--agent-bin", custom.to_str().expect("UTF-8 path")]);
    let (s, _) = ended_safe(world, join, &sum);
    assert!(s["bridge"]["stage"]["commands"].as_u64() >= Some(4 * 1500), "{s}");
    // Agent 4 starts at rest at (−1.6, 0) with goal (1.6, 0): e = (−3.2, 0),
    // the example's û = −k_p e + k_s J e = (0.8·3.2, −0.4·3.2) (k_p 0.8, k_s 0.4).
    let (ux, uy) = nominal_at_start(&rec, 4);
    assert!((ux - 0.8 * 3.2).abs() < 1e-12 && (uy + 0.4 * 3.2).abs() < 1e-12, "agent 4's û = ({ux}, {uy})");
    let (_, uy0) = nominal_at_start(&rec, 0);
    assert!(uy0.abs() < 1e-12, "local agent 0 runs the swap's nominal, not the swirl: û_y = {uy0}");
    h.assert_clean(&[]);
}

/// A path as an argument.
fn s(p: &Path) -> &str {
    p.to_str().expect("a UTF-8 path")
}

/// The lockstep swap on host A with `world_args` (agents 4–7 remote, a
/// long agent timeout: a stall of the loaded machine must not put an agent
/// under its fallback), and a monitor on host B with `--connect` writing
/// its summary to `msum`; the world, the monitor and the mirror's name.
fn watched(h: &Hosts, world_args: &[&str], msum: &Path) -> (Killed, Killed, String) {
    let mirror = format!("{}-m", h.run);
    let world =
        spawn_quiet(h.world_a("run", &scenario("swap.toml")).args(["--agent-timeout-ms", "20000"]).args(world_args));
    let monitor = spawn_quiet(
        h.command(Side::B, Path::new(env!("CARGO_BIN_EXE_monitor")))
            .args(["--run-name", &h.run, "--connect", &h.endpoint, "--local-name", &mirror])
            .arg("--tls")
            .arg(h.side("watch"))
            .args(["--headless", "--wait-s", "30", "--summary", s(msum)]),
    );
    (world, monitor, mirror)
}

/// A monitor on host B with `--connect`: its own bridge mirrors the truth
/// into a namespace of its own; it sees the run to its end, safe.
#[test]
fn a_monitor_connected_from_host_b_sees_the_run_to_its_end_safe() {
    let h = Hosts::new("connect", "c", 7452);
    let (sum, msum) = (h.dir.path("world.json"), h.dir.path("monitor.json"));
    let (world, monitor, mirror) = watched(&h, &["--duration", "1.5", "--summary", s(&sum)], &msum);
    let join = h.join("4,5,6,7");
    let out = world.wait_output();
    let (code, join_err) = finish(join);
    let m = monitor.wait_output();
    assert_eq!(out.status.code(), Some(0), "world: {}\njoin: {join_err}", text(&out));
    assert_eq!(code, Some(0), "join: {join_err}");
    assert_eq!(m.status.code(), Some(0), "the connected monitor: {}", text(&m));
    let (s, ms) = (summary(&sum), summary(&msum));
    assert!(ms["ticks"].as_u64() > Some(0) && ms["ticks"].as_u64() <= s["ticks"].as_u64(), "monitor {ms}\nworld {s}");
    assert_eq!(ms["verdict"], "safe", "{ms}");
    assert_eq!(ms["safety_violations"], 0, "{ms}");
    h.assert_clean(&[&mirror]);
}

/// `monitor --connect` with a bad endpoint exits 2 naming the flag; with
/// nobody listening it exits 1 once its wait is over, saying so.
#[test]
fn monitor_connect_refuses_a_bad_endpoint_and_gives_up_on_a_silent_one() {
    let monitor = || common::monitor();
    let o = monitor().args(["--run-name", "x", "--connect", "10.0.0.1:7447", "--headless"]).output().expect("runs");
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("--connect \"10.0.0.1:7447\": expected tls/HOST:PORT"), "{}", text(&o));
    let silent = format!("tcp/127.0.0.1:{}", port_free());
    let o = monitor()
        .args(["--run-name", "x", "--connect", &silent, "--insecure-plaintext-link", "--headless", "--wait-s", "1"])
        .output()
        .expect("runs");
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(text(&o).contains("no bridge answered"), "{}", text(&o));
}

/// One `bridge stage` line of the stress report: (p50, p99, max) [µs].
fn stage_line(report: &str, what: &str) -> (f64, f64, f64) {
    let line =
        report.lines().find(|l| l.trim_start().starts_with(what)).unwrap_or_else(|| panic!("no {what}: {report}"));
    let num = |k: &str| -> f64 {
        let rest = line.split(k).nth(1).unwrap_or_else(|| panic!("{k} in {line}"));
        rest.split_whitespace().next().and_then(|v| v.parse().ok()).unwrap_or_else(|| panic!("{k} in {line}"))
    };
    (num("p50 "), num("p99 "), num("max "))
}

/// `world stress` at 100 Hz with agents 4–7 over the bridge: the report has
/// the bridge's stage beside host A's own round trip (text and `--json`).
#[test]
fn stress_over_the_bridge_at_100_hz_reports_the_bridge_stage() {
    let h = Hosts::new("stress", "s", 7453);
    let run = |json: bool| {
        // The stress scenario's agents barely move in 2 s: safe however late
        // the loaded machine makes their commands.
        let mut c = h.world_a("stress", &scenario("stress.toml"));
        c.args(["--rate-hz", "100", "--duration", "2", "--floor-s", "0.5"]);
        if json {
            c.arg("--json");
        }
        let world = common::hosts::spawn_piped(&mut c);
        let join = h.join("4,5,6,7");
        let out = world.wait_output();
        let (code, join_err) = finish(join);
        assert_eq!(out.status.code(), Some(0), "world: {}\njoin: {join_err}", text(&out));
        assert_eq!(code, Some(0), "join: {join_err}");
        String::from_utf8_lossy(&out.stdout).into_owned()
    };
    let report = run(false);
    eprintln!("{report}");
    let (p50, p99, max) = stage_line(&report, "bridge stage");
    assert!(p50 > 0.0 && p99 >= p50 && max >= p99, "{report}");
    let (l50, _, _) = stage_line(&report, "host A's agents");
    assert!(l50 > 0.0, "{report}");
    assert!(report.contains("safety and the certificate held"), "{report}");
    let row: Value = serde_json::from_str(&run(true)).expect("the JSON report");
    let b = &row["bridge"];
    assert!(b["stage"]["added_round_trip"]["p50"].as_f64() > Some(0.0), "{b}");
    assert!(b["local_round_trip"]["p50"].as_f64() > Some(0.0), "{b}");
    assert!(b["round_trip"]["p50"].as_f64() >= b["local_round_trip"]["p50"].as_f64(), "{b}");
    assert_eq!(row["safety_held"], true, "{row}");
    h.assert_clean(&[]);
}

/// `world stress --remote` with a sweep of delays exits 2: host B joins one run.
#[test]
fn stress_with_remote_agents_refuses_a_sweep() {
    let o = common::world()
        .args(["stress"])
        .arg(scenario("swap.toml"))
        .args(["--rate-hz", "100", "--delay-us", "0,100", "--listen", "tcp/127.0.0.1:1", "--remote", "4,5"])
        .arg("--insecure-plaintext-link")
        .output()
        .expect("world runs");
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("--remote runs one setting"), "{}", text(&o));
}

/// The child processes of `pid`.
fn children_of(pid: u32) -> Vec<u32> {
    let Ok(d) = std::fs::read_dir("/proc") else { return Vec::new() };
    d.filter_map(Result::ok)
        .filter_map(|e| e.file_name().to_str()?.parse::<u32>().ok())
        .filter(|p| {
            let stat = std::fs::read_to_string(format!("/proc/{p}/stat")).unwrap_or_default();
            // pid (comm) state ppid …: the fields after the last ')'.
            stat.rsplit(')').next().and_then(|r| r.split_whitespace().nth(1)).and_then(|v| v.parse().ok()) == Some(pid)
        })
        .collect()
}

/// The connected monitor's bridge killed mid-run: the monitor says its world
/// is gone (exit 1) and removes the mirror's files; the run itself goes on
/// to its end, safe, untouched (it never depended on the watcher).
#[test]
fn killing_the_monitors_bridge_ends_the_monitor_and_leaves_the_run_safe() {
    let h = Hosts::new("watchkill", "w", 7454);
    let (sum, rec, msum) = (h.dir.path("world.json"), h.dir.path("world.csv"), h.dir.path("monitor.json"));
    let (world, monitor, mirror) = watched(&h, &["--duration", "3", "--record", s(&rec), "--summary", s(&sum)], &msum);
    let join = h.join("4,5,6,7");
    // Mid-run: the recording has grown past its first buffers (ticks flow).
    let grown = common::wait_for(std::time::Duration::from_secs(60), || {
        std::fs::metadata(&rec).is_ok_and(|m| m.len() > 64 * 1024)
    });
    assert!(grown, "the run did not start");
    let bridge = children_of(monitor.0.id());
    assert_eq!(bridge.len(), 1, "the monitor's one child is its bridge: {bridge:?}");
    common::signal(bridge[0], "KILL");
    let m = monitor.wait_output();
    assert_eq!(m.status.code(), Some(1), "the monitor whose bridge died: {}", text(&m));
    let out = world.wait_output();
    let (code, join_err) = finish(join);
    assert_eq!(out.status.code(), Some(0), "world: {}\njoin: {join_err}", text(&out));
    assert_eq!(code, Some(0), "join: {join_err}");
    let s = summary(&sum);
    assert_eq!((s["verdict"].as_str(), s["ticks"].as_u64()), (Some("safe"), Some(3001)), "{s}");
    h.assert_clean(&[&mirror]);
}
