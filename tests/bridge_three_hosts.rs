//! Three hosts (docs/runtime.md §19): host A runs agents 0–3, host B
//! joins with 4 and 5, host C with 6 and 7; each join's batches carry its
//! agents only. The hosts on one machine: tests/common/three_hosts.rs.

mod common;

use std::time::Duration;

use common::hosts::{faults, finish, summary, text};
use common::three_hosts::ThreeHosts;
use common::{scenario, wait_for};

#[test]
fn lockstep_swap_over_two_joins_equals_the_in_process_run_byte_for_byte() {
    let h = ThreeHosts::new("lock3", "l", 7461);
    let (inproc, remote, sum) = (h.dir.path("in.csv"), h.dir.path("remote.csv"), h.dir.path("remote.json"));
    let swap = scenario("swap.toml");
    let base = ["--duration", "1.5"];
    let o = common::world().arg("run").arg(&swap).args(base).arg("--in-process").arg("--record").arg(&inproc).output();
    let o = o.expect("in-process run");
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    // A long agent timeout: a stall of the loaded machine must not put an
    // agent under its fallback (that would show in the recording's flags).
    let world = common::hosts::spawn_quiet(
        h.world_a("run", &swap, "4,5,6,7")
            .args(base)
            .args(["--agent-timeout-ms", "20000"])
            .arg("--record")
            .arg(&remote)
            .arg("--summary")
            .arg(&sum),
    );
    let (b, c) = (h.join(1, "4,5"), h.join(2, "6,7"));
    let out = world.wait_output();
    let ((code_b, err_b), (code_c, err_c)) = (finish(b), finish(c));
    assert_eq!(out.status.code(), Some(0), "world: {}\nB: {err_b}\nC: {err_c}", text(&out));
    assert_eq!((code_b, code_c), (Some(0), Some(0)), "B: {err_b}\nC: {err_c}");
    // Every command of both joins was applied at its tick: the truth is the
    // in-process run's, byte for byte.
    let (a, r) = (std::fs::read(&inproc).expect("in-process"), std::fs::read(&remote).expect("remote"));
    assert!(a == r, "the recordings differ ({} and {} bytes)", a.len(), r.len());
    let s = summary(&sum);
    assert_eq!((s["verdict"].as_str(), s["rejected_messages"].as_u64()), (Some("safe"), Some(0)), "{s}");
    let stage = &s["bridge"]["stage"];
    let (commands, batches) = (stage["commands"].as_u64().unwrap_or(0), stage["batches"].as_u64().unwrap_or(0));
    assert!(commands >= 4 * 1500, "{s}");
    // One batch per host and tick: two commands each, but for the hellos
    // and a stalled agent's command now and then, which go alone.
    assert!(batches > 0 && 4 * batches <= 3 * commands, "{batches} batches for {commands} commands");
    assert_eq!(s["bridge"]["stage"]["refused"]["messages"], 0, "no batch was refused: {s}");
    h.assert_clean();
}

#[test]
fn killing_host_c_bridge_leaves_host_a_and_b_safe_and_applied() {
    let h = ThreeHosts::new("kill3", "k", 7462);
    let (sum, rec) = (h.dir.path("kill.json"), h.dir.path("kill.csv"));
    // Real time at 100 Hz, 1501 ticks (dt 1 ms, 15 s of wall-clock time):
    // killed once the recording's first buffer (some 650 ticks) reached its
    // file, host C's agents are declared hung 200 missed deadlines later.
    let world = common::hosts::spawn_quiet(
        h.world_a("run", &scenario("swap.toml"), "4,5,6,7")
            .args(["--mode", "realtime", "--rate-hz", "100", "--duration", "1.5"])
            .arg("--record")
            .arg(&rec)
            .arg("--summary")
            .arg(&sum),
    );
    let (b, mut c) = (h.join(1, "4,5"), h.join(2, "6,7"));
    assert!(ThreeHosts::is_bridge(&c), "host C's join did not start its bridge");
    // Mid-run: the recording has reached its file (ticks flow).
    let grown = wait_for(Duration::from_secs(60), || std::fs::metadata(&rec).is_ok_and(|m| m.len() > 0));
    assert!(grown, "the run did not start");
    c.0.kill().expect("kill host C's bridge");
    let out = world.wait_output();
    let (code_b, err_b) = finish(b);
    let err = text(&out);
    let s = summary(&sum);
    assert_eq!(code_b, Some(0), "host B's side ended with the run: {err_b}");
    assert_eq!(s["safety_violations"], 0, "{s}");
    assert_eq!(s["rejected_messages"], 0, "{s}");
    assert_eq!(s["ticks"], 1501, "the run went on to the end: {s}");
    // 3 when the held commands of C's agents until they were declared hung
    // broke the certificate; never a collision.
    let broke = s["certificate_violations"].as_u64() > Some(0);
    assert_eq!(out.status.code(), Some(if broke { 3 } else { 4 }), "{err}");
    let f = faults(&s);
    for i in [6, 7] {
        assert!(f.contains(&("agent_hung".into(), i)), "host C's agent {i} was not declared hung: {f:?}");
    }
    assert!(f.iter().all(|(_, i)| *i >= 6), "an agent of host A or B was touched: {f:?}");
    // Host B's agents' commands were applied: most of their deadlines met.
    let misses = &s["deadline_misses_per_agent"];
    for i in [4, 5] {
        let m = misses[i].as_u64().unwrap_or(u64::MAX);
        assert!(m < 750, "host B's agent {i} missed {m} of 1501 deadlines: {s}");
    }
    h.assert_clean();
}
