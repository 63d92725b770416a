//! Agents on other hosts over Zenoh (docs/runtime.md §19):
//! host A runs `world run --listen --remote`, host B `world join`.
//!
//! The two hosts on one machine: tests/common/hosts.rs.

mod common;

use std::path::Path;
use std::time::Duration;

use common::hosts::{Hosts, bridge_bin, faults, finish, ip, spawn_quiet, summary, text};
use common::{Scratch, scenario, wait_for};
use serde_json::Value;

#[test]
fn lockstep_swap_with_four_remote_agents_equals_the_in_process_run_byte_for_byte() {
    let h = Hosts::new("lockstep", "l", 7447);
    let (inproc, remote, sum) = (h.dir.path("in.csv"), h.dir.path("remote.csv"), h.dir.path("remote.json"));
    let swap = scenario("swap.toml");
    // A long agent timeout: a stall of the loaded machine must not put an
    // agent under its fallback (that would show in the recording's flags).
    let base = ["--duration", "1.5"];
    let o = common::world()
        .arg("run")
        .arg(&swap)
        .args(base)
        .arg("--in-process")
        .arg("--record")
        .arg(&inproc)
        .output()
        .expect("in-process run");
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let world = spawn_quiet(
        h.world_a("run", &swap)
            .args(base)
            .args(["--agent-timeout-ms", "20000"])
            .arg("--record")
            .arg(&remote)
            .arg("--summary")
            .arg(&sum),
    );
    let join = h.join("4,5,6,7");
    let out = world.wait_output();
    let (code, join_err) = finish(join);
    assert_eq!(out.status.code(), Some(0), "world: {}\njoin: {join_err}", text(&out));
    assert_eq!(code, Some(0), "join: {join_err}");
    let (a, b) = (std::fs::read(&inproc).expect("in-process"), std::fs::read(&remote).expect("remote"));
    assert!(a == b, "the recordings differ ({} and {} bytes)", a.len(), b.len());
    let s = summary(&sum);
    assert_eq!(s["rejected_messages"], 0, "{s}");
    assert!(s["bridge"]["stage"]["commands"].as_u64() >= Some(4 * 1500), "{s}");
    h.assert_clean(&[]);
}

/// A real-time run of the swap with 4 remote agents at `rate` Hz for
/// `duration` s of simulated time (dt 1 ms), with a monitor on host B; the
/// world's summary and the monitor's.
fn realtime(h: &Hosts, rate: &str, duration: &str) -> (Value, Value) {
    let (sum, msum) = (h.dir.path(&format!("rt{rate}.json")), h.dir.path(&format!("rt{rate}.monitor.json")));
    let world = spawn_quiet(
        h.world_a("run", &scenario("swap.toml"))
            .args(["--mode", "realtime", "--rate-hz", rate, "--duration", duration])
            .arg("--summary")
            .arg(&sum),
    );
    let join = h.join("4,5,6,7");
    // Past `ip netns exec`, `unshare` and `world join`, all of which exec:
    // the process is the bridge, in host B's namespaces.
    let exe = format!("/proc/{}/exe", join.0.id());
    let bridge = bridge_bin();
    assert!(wait_for(Duration::from_secs(10), || std::fs::read_link(&exe).is_ok_and(|p| p == bridge)));
    let monitor = spawn_quiet(
        h.beside(join.0.id(), Path::new(env!("CARGO_BIN_EXE_monitor")))
            .args(["--run-name", &h.local, "--headless", "--wait-s", "30", "--summary"])
            .arg(&msum),
    );
    let out = world.wait_output();
    let (code, join_err) = finish(join);
    let m = monitor.wait_output();
    assert_eq!(out.status.code(), Some(0), "world: {}\njoin: {join_err}", text(&out));
    assert_eq!(code, Some(0), "join: {join_err}");
    assert_eq!(m.status.code(), Some(0), "the monitor on host B: {}", text(&m));
    (summary(&sum), summary(&msum))
}

#[test]
fn realtime_runs_at_100_hz_and_1_khz_report_the_bridge_stage_and_host_b_watches() {
    let h = Hosts::new("realtime", "r", 7448);
    // 300 and 3000 ticks: 3 s of wall-clock time each.
    for (rate, duration) in [("100", "0.3"), ("1000", "3")] {
        let (s, m) = realtime(&h, rate, duration);
        let b = &s["bridge"];
        eprintln!("{rate} Hz: {}", serde_json::to_string(b).unwrap_or_default());
        assert_eq!(s["safety_violations"], 0, "{s}");
        for stage in ["added_round_trip", "link_round_trip", "sensing_age", "command_age"] {
            let p = &b["stage"][stage];
            let f = |q: &str| p[q].as_f64().unwrap_or(-1.0);
            assert!(f("p50") > 0.0 && f("p99") >= f("p50") && f("max") >= f("p99"), "{stage}: {b}");
        }
        assert!(b["stage"]["floor"]["pings"].as_u64() > Some(100), "the raw floor was measured: {b}");
        assert!(b["local_round_trip"]["p50"].as_f64() > Some(0.0), "{b}");
        assert!(b["round_trip"]["p50"].as_f64() >= b["local_round_trip"]["p50"].as_f64(), "{b}");
        // Host B's monitor saw the run from its own namespace to its end
        // (exit 0); truth samples may be dropped on a congested link.
        assert!(m["ticks"].as_u64() > Some(0) && m["ticks"].as_u64() <= s["ticks"].as_u64(), "monitor {m}\nworld {s}");
        assert_eq!(m["safety_violations"], 0, "{m}");
    }
    h.assert_clean(&[]);
}

#[test]
fn killing_host_b_bridge_mid_run_falls_back_for_its_agents_only() {
    let h = Hosts::new("kill", "k", 7449);
    let (sum, rec) = (h.dir.path("kill.json"), h.dir.path("kill.csv"));
    let world = spawn_quiet(
        h.world_a("run", &scenario("swap.toml"))
            .args(["--duration", "3", "--agent-timeout-ms", "300"])
            .arg("--record")
            .arg(&rec)
            .arg("--summary")
            .arg(&sum),
    );
    let mut join = h.join("4,5,6,7");
    // Mid-run: the recording has grown past its first buffers (ticks flow).
    let grown = wait_for(Duration::from_secs(60), || std::fs::metadata(&rec).is_ok_and(|m| m.len() > 64 * 1024));
    assert!(grown, "the run did not start");
    join.0.kill().expect("kill host B's bridge");
    let out = world.wait_output();
    let err = text(&out);
    assert_eq!(out.status.code(), Some(4), "{err}");
    let s = summary(&sum);
    assert_eq!(s["verdict"], "degraded", "{s}");
    assert_eq!(s["safety_violations"], 0, "{s}");
    assert_eq!(s["ticks"], 3001, "the run went on to the end: {s}");
    let faults = faults(&s);
    for i in 4..8 {
        assert!(faults.contains(&("agent_hung".into(), i)), "remote agent {i} was not declared hung: {faults:?}");
    }
    assert!(faults.iter().all(|(_, i)| *i >= 4), "a local agent was touched: {faults:?}");
    h.assert_clean(&[]);
}

/// The link goes (`up` false) or comes back: host A's veth end down or up
/// (namespaces), or host B's bridge `pid` stopped or continued (loopback).
fn set_link(h: &Hosts, pid: u32, up: bool) {
    match &h.netns {
        Some(n) => {
            let dev = &n.dev_a;
            assert!(ip(&["-n", &n.a, "link", "set", dev, if up { "up" } else { "down" }]), "veth {dev} up: {up}");
        }
        None => common::signal(pid, if up { "CONT" } else { "STOP" }),
    }
}

#[test]
fn a_link_that_drops_and_comes_back_resumes_the_remote_agents() {
    let h = Hosts::new("flap", "f", 7450);
    let (sum, rec) = (h.dir.path("flap.json"), h.dir.path("flap.csv"));
    // 100 Hz for 20 s: down 2.2 s, hung after 200 missed deadlines (2 s), then
    // back (TCP retransmits within its backoff, about a second here). The
    // link drops once the recording's first buffer (1 MiB, some 650 ticks)
    // reached its file, which leaves over 1000 ticks to resume in.
    let world = spawn_quiet(
        h.world_a("run", &scenario("swap.toml"))
            .args(["--mode", "realtime", "--rate-hz", "100", "--duration", "2.0"])
            .arg("--record")
            .arg(&rec)
            .arg("--summary")
            .arg(&sum),
    );
    let join = h.join("4,5,6,7");
    let grown = wait_for(Duration::from_secs(60), || std::fs::metadata(&rec).is_ok_and(|m| m.len() > 0));
    assert!(grown, "the run did not start");
    set_link(&h, join.0.id(), false);
    // The outage is the test's subject: the link down for 2.2 s.
    std::thread::sleep(Duration::from_millis(2200));
    set_link(&h, join.0.id(), true);
    let out = world.wait_output();
    let (code, join_err) = finish(join);
    let err = text(&out);
    assert_eq!(code, Some(0), "host B's side ended with the run: {join_err}");
    let s = summary(&sum);
    // Degraded (4), or 3 when the 2 s of held commands before the agents
    // were declared hung broke the certificate (as `world stress` shows for
    // delays of 20 ms and more); never a collision.
    let broke = s["certificate_violations"].as_u64() > Some(0);
    assert_eq!(out.status.code(), Some(if broke { 3 } else { 4 }), "{err}\njoin: {join_err}");
    let f = faults(&s);
    for i in 4..8 {
        assert!(f.contains(&("agent_hung".into(), i)), "agent {i} not hung while the link was down: {f:?}");
        assert!(f.contains(&("agent_recovered".into(), i)), "agent {i} did not resume: {f:?}\n{err}");
    }
    assert!(f.iter().all(|(_, i)| *i >= 4), "a local agent was touched: {f:?}");
    assert_eq!(s["safety_violations"], 0, "{s}");
    h.assert_clean(&[]);
}

#[test]
fn bad_remote_flags_and_a_missing_bridge_exit_2_naming_them() {
    let swap = scenario("swap.toml");
    let plain = "--insecure-plaintext-link";
    let cases: [(&[&str], &str); 6] = [
        (&["--listen", "tls/x", "--remote", "4"], "--listen \"tls/x\": expected tls/HOST:PORT"),
        (&["--listen", "tcp/127.0.0.1:1", "--remote", "9", plain], "--remote \"9\": agent 9 is not in the run"),
        (&["--listen", "tcp/127.0.0.1:1", "--remote", "4,4", plain], "listed twice"),
        (&["--listen", "tcp/127.0.0.1:1", "--remote", "4"], "a tcp/ link is in the clear"),
        (&["--listen", "tls/127.0.0.1:1", "--remote", "4"], "a tls/ link needs --tls DIR"),
        (&["--listen", "tls/127.0.0.1:1", "--remote", "4", "--tls", "/nonexistent"], "--tls /nonexistent"),
    ];
    for (args, what) in cases {
        let o = common::world().arg("run").arg(&swap).args(args).output().expect("world runs");
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", text(&o));
        assert!(text(&o).contains(what), "{args:?}: {}", text(&o));
    }
    // A world binary with no bridge beside it says how to build one.
    let dir = Scratch::new("bridge-missing");
    let lone = dir.path("world");
    common::install_executable(Path::new(env!("CARGO_BIN_EXE_world")), &lone, 0o700);
    let join = ["join", "--connect", "tcp/127.0.0.1:1", "--run-name", "x", "--ids", "1", "--insecure-plaintext-link"];
    let o = common::binary(&lone).args(join).output().expect("world runs");
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("cargo build --release -p safeswarm-bridge"), "{}", text(&o));
}

/// Host A's bridge: the process of `run` started as `safeswarm-bridge serve`.
fn serve_pid(run: &str) -> Option<u32> {
    let serves = |p: &u32| {
        std::fs::read(format!("/proc/{p}/cmdline")).is_ok_and(|c| c.split(|&b| b == 0).any(|a| a == b"serve"))
    };
    common::processes_of(run).into_iter().find(serves)
}

/// The world killed mid-run (SIGKILL: no stop is forwarded): host A's
/// bridge finds it gone through its watch on the world's pid (a pidfd,
/// looked at every 50 ms) and exits, as do host A's agents; host B's join
/// ends after its link timeout (5 s here) with exit 1. The name is then
/// reusable on host A.
#[test]
fn a_killed_world_ends_host_a_bridge_and_then_host_b() {
    let h = Hosts::new("worldkill", "wk", 7465);
    let rec = h.dir.path("wk.csv");
    let run = ["--mode", "realtime", "--rate-hz", "100", "--duration", "60"];
    let world = spawn_quiet(h.world_a("run", &scenario("swap.toml")).args(run).arg("--record").arg(&rec));
    let join = h.join("4,5,6,7");
    common::wait_ticking(&rec);
    let bridge = serve_pid(&h.run).expect("host A's bridge runs");
    let mut world = world;
    world.0.kill().expect("kill the world");
    let _ = world.0.wait();
    let host_a_gone = || serve_pid(&h.run).is_none() && common::agent_pid(&h.run, "0").is_none();
    assert!(wait_for(Duration::from_secs(5), host_a_gone), "host A's bridge {bridge} or agents outlived the world");
    let (code, join_err) = finish(join);
    assert_eq!(code, Some(1), "host B's join: {join_err}");
    let reuse = h
        .world(common::hosts::Side::A)
        .arg("run")
        .arg(scenario("swap.toml"))
        .args(["--run-name", &h.run, "--duration", "0.2"])
        .output()
        .expect("a run of the same name");
    assert_eq!(reuse.status.code(), Some(0), "{}", text(&reuse));
    h.assert_clean(&[]);
}
