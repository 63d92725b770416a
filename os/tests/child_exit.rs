//! `any_child_exited` and `exited_child` against real children
//! (os/src/child_exit.rs).

use std::process::Command;
use std::time::{Duration, Instant};

use safeswarm_os::child_exit::{any_child_exited, exited_child};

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
    assert_eq!(exited_child(), Some(done.id()), "named by its pid, the live one not");
    assert!(any_child_exited(), "and still seen: nothing was reaped");
    assert!(done.wait().expect("reap").success(), "its status is still there for its owner");
    assert!(!any_child_exited(), "reaped: nothing left");
    assert_eq!(exited_child(), None, "no exited child to name");
    sleeper.kill().expect("kill");
    assert!(until(true), "a killed child is seen");
    assert_eq!(exited_child(), Some(sleeper.id()));
    let _ = sleeper.wait();
    assert!(!any_child_exited());
}
