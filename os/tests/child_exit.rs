//! `any_child_exited` against real children (os/src/child_exit.rs).

use std::process::Command;
use std::time::{Duration, Instant};

use safeswarm_os::child_exit::any_child_exited;

/// Waits (bounded) until `any_child_exited` says `want`.
fn until(want: bool) -> bool {
    let deadline = Instant::now() + Duration::from_secs(10);
    while any_child_exited() != want {
        if Instant::now() > deadline {
            return false;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    true
}

// Its own test binary and one test: another test's child would be this
// process's child too, so the states are checked in one sequence on
// children only this test makes.
#[test]
fn an_exited_child_is_seen_until_it_is_reaped_and_a_live_one_is_not() {
    assert!(!any_child_exited(), "no children at all");
    let mut sleeper = Command::new("sleep").arg("30").spawn().expect("spawn sleep");
    assert!(!any_child_exited(), "a running child has not exited");
    let mut done = Command::new("true").spawn().expect("spawn true");
    assert!(until(true), "an exited child is seen");
    assert!(any_child_exited(), "and still seen: nothing was reaped");
    assert!(done.wait().expect("reap").success(), "its status is still there for its owner");
    assert!(!any_child_exited(), "reaped: nothing left");
    sleeper.kill().expect("kill");
    assert!(until(true), "a killed child is seen");
    let _ = sleeper.wait();
    assert!(!any_child_exited());
}
