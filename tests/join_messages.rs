//! `world join` as a person meets it (README "Beyond one host"): the
//! two-host example tried on one machine names the fix (`--local-name`)
//! and holds none of the agents' keys, so the retry with the fix joins; a
//! join that works says what it did when it starts and when the run ends.

mod common;

use common::hosts::{Hosts, Side, finish, spawn_quiet, summary};
use common::scenario;

#[test]
fn a_join_beside_its_world_names_local_name_and_the_retry_joins_and_reports() {
    let h = Hosts::new("same-host", "sh", 7461);
    let sum = h.dir.path("world.json");
    let world = spawn_quiet(
        h.world_a("run", &scenario("swap.toml"))
            .args(["--duration", "1", "--agent-timeout-ms", "20000", "--summary"])
            .arg(&sum),
    );
    // As the example prints it, but on host A itself: the run's name is the world's.
    let mut same = h.world(Side::A);
    same.args(["join", "--connect", &h.endpoint, "--run-name", &h.run, "--ids", "4,5,6,7", "--tls"])
        .arg(h.side("join"));
    let (code, err) = finish(spawn_quiet(&mut same));
    assert_eq!(code, Some(2), "a join under its world's own name is bad input: {err}");
    assert!(err.contains("with --local-name"), "the message names the fix: {err}");

    let join = h.join("4,5,6,7");
    let out = world.wait_output();
    let (code, join_err) = finish(join);
    assert_eq!(code, Some(0), "the retry with --local-name joins (no key was held): {join_err}");
    assert_eq!(out.status.code(), Some(0), "world: {}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(summary(&sum)["verdict"], "safe");
    assert!(join_err.contains(&format!("safeswarm-bridge: joined run {}", h.run)), "it says it joined: {join_err}");
    assert!(
        join_err.contains("ended; agents 4,5,6,7: every one exited cleanly"),
        "it says how the run ended: {join_err}"
    );
    h.assert_clean(&[]);
}
