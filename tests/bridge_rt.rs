//! Real time over the bridge (docs/runtime.md §19, "Real time"): under
//! `world stress --rt` host A's bridge asks for its own priority on every
//! CPU but the world's (before, it inherited the world's CPU and priority
//! and took turns with the world's clock); `world join --rt` puts host B's
//! bridge and its agents under real time too.

mod common;

use std::time::Duration;

use common::hosts::{Hosts, bridge_bin, finish, spawn_piped, text};
use common::{has_flag, processes_of, scenario, wait_for};
use safeswarm_os::rt;
use serde_json::Value;

/// Whether this machine grants `SCHED_FIFO` at the bridge's priority:
/// asked for by a thread of this test, which then ends (root alone does
/// not tell: a container may withhold the capability, `ulimit -r` may
/// grant it to anyone).
fn may_use_fifo() -> bool {
    std::thread::spawn(|| {
        let p = libc::sched_param { sched_priority: rt::BRIDGE_PRIORITY };
        // SAFETY: pid 0 is this short-lived thread; `p` is a valid sched_param.
        (unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &raw const p) }) == 0
    })
    .join()
    .unwrap_or(false)
}

/// Every thread of process `pid`, as the kernel holds it (a thread that
/// ended between the listing and the look is left out).
fn threads(pid: u32) -> Vec<rt::Grant> {
    let tasks = std::fs::read_dir(format!("/proc/{pid}/task")).map(|d| d.filter_map(Result::ok).collect::<Vec<_>>());
    let tids = tasks.unwrap_or_default().into_iter().filter_map(|e| e.file_name().to_string_lossy().parse().ok());
    tids.map(rt::inspect).filter(|g| !g.policy.starts_with("unknown")).collect()
}

/// Host B's agent processes (ids 4–7 of `run`).
fn host_b_agents(run: &str) -> Vec<u32> {
    let of = |pid: &u32| std::fs::read(format!("/proc/{pid}/cmdline")).unwrap_or_default();
    let remote = |cmd: &[u8]| (4..8).any(|i| has_flag(cmd, "id", &i.to_string()));
    processes_of(run).into_iter().filter(|p| remote(&of(p))).collect()
}

/// Policy and priority, as the kernel names them.
fn at(g: &rt::Grant) -> (&str, i32) {
    (g.policy.as_str(), g.priority)
}

#[test]
fn real_time_bridges_run_at_their_own_priority_off_the_worlds_cpu() {
    let h = Hosts::new("rtbridge", "q", 7464);
    let mut c = h.world_a("stress", &scenario("stress.toml"));
    c.args(["--rate-hz", "200", "--duration", "3", "--floor-s", "0", "--rt", "--json"]);
    let world = spawn_piped(&mut c);
    let join = h.join_with("4,5,6,7", &["--rt"]);
    let fifo = may_use_fifo();
    let (bridge_prio, agent_prio) = if fifo {
        (("SCHED_FIFO", rt::BRIDGE_PRIORITY), ("SCHED_FIFO", rt::AGENT_PRIORITY))
    } else {
        (("SCHED_OTHER", 0), ("SCHED_OTHER", 0))
    };
    // Past `ip netns exec`, `unshare` and `world join`, which all exec: the
    // process is host B's bridge. Every thread of it (Zenoh's and the
    // door's included, made after its request) and each of its agents.
    let pid = join.0.id();
    let exe = format!("/proc/{pid}/exe");
    assert!(wait_for(Duration::from_secs(20), || std::fs::read_link(&exe).is_ok_and(|p| p == bridge_bin())));
    let b_ready = || {
        let agents = host_b_agents(&h.local);
        agents.len() == 4 && agents.iter().all(|&a| at(&rt::inspect(a)) == agent_prio)
    };
    assert!(wait_for(Duration::from_secs(30), b_ready), "host B's agents: {:?}", host_b_agents(&h.local));
    let ts = threads(pid);
    assert!(ts.len() > 3 && ts.iter().all(|t| at(t) == bridge_prio), "host B's bridge: {ts:?}");
    let out = world.wait_output();
    let (code, join_err) = finish(join);
    assert_eq!(out.status.code(), Some(0), "world: {}\njoin: {join_err}", text(&out));
    assert_eq!(code, Some(0), "join: {join_err}");
    let v: Value = serde_json::from_slice(&out.stdout).expect("the JSON report");
    assert_eq!(v["safety_held"], true, "{v}");
    let r = &v["rt"];
    let cpus = |g: &Value| -> Vec<usize> { serde_json::from_value(g["cpus"].clone()).expect("CPUs") };
    let (world_cpus, bridge) = (cpus(&r["world"]), &r["bridge"]);
    assert_eq!(cpus(bridge), rt::bridge_cpus(&rt::available_cpus(), &world_cpus), "{r}");
    if rt::available_cpus().len() >= 2 {
        assert!(cpus(bridge).iter().all(|c| !world_cpus.contains(c)), "host A's bridge on the world's CPU: {r}");
    }
    assert_eq!(
        (bridge["policy"].as_str(), bridge["priority"].as_i64()),
        (Some(bridge_prio.0), Some(bridge_prio.1.into()))
    );
    h.assert_clean(&[]);
}
