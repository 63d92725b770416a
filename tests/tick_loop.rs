//! The one tick loop with the real processes: two agents lying in the same
//! tick are both found invalid (an earlier loop kept one "bad" agent per
//! wait, so the second one read in the same pass was waited for until the
//! agent timeout and declared hung instead).

mod common;

use std::time::Duration;

use common::{Scratch, leftovers, processes_of, run_name, scenario, wait_for, world};
use serde_json::Value;

#[test]
fn two_agents_lying_in_one_tick_are_both_invalid_not_hung() {
    let dir = Scratch::new("tick-loop-two-nan");
    let name = run_name("twonan");
    let summary = dir.path("summary.json");
    let out = world()
        .args(["run", scenario("swap.toml").to_str().expect("utf-8"), "--run-name", &name, "--duration", "1.0"])
        .args(["--inject", "2:nan@300", "--inject", "5:nan@300", "--summary"])
        .arg(&summary)
        .output()
        .expect("world runs");
    let err = String::from_utf8_lossy(&out.stderr);
    let v: Value = serde_json::from_str(&std::fs::read_to_string(&summary).expect("summary")).expect("json");
    let faults: Vec<(String, u64, u64)> = v["faults"]
        .as_array()
        .expect("faults")
        .iter()
        .map(|e| {
            let kind = e["kind"].as_str().unwrap_or_default().to_owned();
            (kind, e["agents"][0].as_u64().unwrap_or(u64::MAX), e["tick"].as_u64().unwrap_or(u64::MAX))
        })
        .collect();
    assert_eq!(out.status.code(), Some(4), "{err}");
    let invalid = |i: u64| ("agent_invalid".to_owned(), i, 300);
    // Faults of one tick are listed by agent, whatever order the commands
    // were read in (the summary is deterministic).
    assert_eq!(faults, vec![invalid(2), invalid(5)], "{err}");
    assert_eq!(v["ticks"], 1001, "the others ran to the end");
    assert_eq!(v["safety_violations"], 0, "the takeover fallback keeps the swap safe");
    assert!(wait_for(Duration::from_secs(3), || leftovers(&name).is_empty()), "left: {:?}", leftovers(&name));
    assert!(processes_of(&name).is_empty(), "alive: {:?}", processes_of(&name));
}
