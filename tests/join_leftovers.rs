//! End-to-end, two hosts: a `world join` killed with SIGKILL mid-run skips
//! every drop and leaves its copy of the scenario in host B's user root;
//! the next join of the same local name removes it at its start, even when
//! it gets no further (host A is gone: it can only fail), issue 27 item 6.

mod common;

use std::path::{Path, PathBuf};
use std::time::Duration;

use common::hosts::{Hosts, spawn_quiet};
use common::{scenario, wait_for};

/// The scenario copies (`*.scenario*.toml`) in the user roots under host
/// B's TMPDIR.
fn scenario_copies(tmpdir: &Path) -> Vec<PathBuf> {
    let files = |dir: PathBuf| std::fs::read_dir(dir).into_iter().flatten().filter_map(Result::ok).map(|e| e.path());
    files(tmpdir.to_path_buf())
        .filter(|root| root.file_name().is_some_and(|n| n.to_string_lossy().starts_with("safeswarm-")))
        .flat_map(files)
        .filter(|f| f.file_name().is_some_and(|n| n.to_string_lossy().contains(".scenario")))
        .collect()
}

#[test]
fn a_killed_joins_scenario_copy_is_removed_by_the_next_join_of_its_name() {
    let h = Hosts::new("leftover", "o", 7463);
    let host_b = h.roots[1].0.clone();
    let (sum, rec) = (h.dir.path("world.json"), h.dir.path("world.csv"));
    let world = spawn_quiet(
        h.world_a("run", &scenario("swap.toml"))
            .args(["--duration", "2", "--agent-timeout-ms", "300", "--record"])
            .arg(&rec)
            .arg("--summary")
            .arg(&sum),
    );
    let mut join = h.join("4,5,6,7");
    // Mid-run: the recording has grown past its first buffers (ticks flow).
    let grown = wait_for(Duration::from_secs(60), || std::fs::metadata(&rec).is_ok_and(|m| m.len() > 64 * 1024));
    assert!(grown, "the run did not start");
    assert_eq!(scenario_copies(&host_b).len(), 1, "the running join has its copy");
    join.0.kill().expect("SIGKILL host B's join");
    let _ = join.0.wait();
    let out = world.wait_output();
    assert_eq!(out.status.code(), Some(4), "host A's run ends degraded: {}", common::hosts::text(&out));
    let left = scenario_copies(&host_b);
    assert_eq!(left.len(), 1, "SIGKILL skipped the drop: the copy is left ({left:?})");
    // Host A is gone: this join can only wait for it and fail.
    let second = h.join("4,5,6,7");
    let removed = wait_for(Duration::from_secs(10), || scenario_copies(&host_b).is_empty());
    assert!(removed, "the next join of {:?} left the killed one's copy: {:?}", h.local, scenario_copies(&host_b));
    drop(second);
    h.assert_clean(&[]);
}
