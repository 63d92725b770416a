//! Who may join a run (issue 10, item 8): an agent started by hand with a
//! live run's name and a real id is rejected and never integrated; so is a
//! genuine command altered under its copied MAC; an agent started without
//! credentials exits 2 and says why.

mod common;

use std::io::Write as _;
use std::process::Stdio;
use std::time::Duration;

use common::{Killed, Scratch, agent, agent_pid, assert_clean, run_name, scenario, wait_for, world};

/// The in-process recording of the swap for `duration` seconds: what every
/// multi-process lockstep run must record byte for byte.
fn reference(dir: &Scratch, duration: &str) -> Vec<u8> {
    let rec = dir.path("reference.csv");
    let out = world()
        .args(["run", scenario("swap.toml").to_str().unwrap(), "--in-process", "--duration", duration])
        .arg("--record")
        .arg(&rec)
        .output()
        .expect("world runs");
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    std::fs::read(&rec).expect("reference recording")
}

/// An impostor: the real `agent` binary for agent `id` of `run`, given a
/// key the world never issued, with `extra` arguments; its stderr goes to
/// `err`.
fn impostor(run: &str, id: &str, extra: &[&str], err: &std::path::Path) -> Killed {
    let mut child = agent()
        .args(["--run-name", run, "--id", id, "--key-from-stdin"])
        .args(extra)
        .stdin(Stdio::piped())
        .stdout(Stdio::null())
        .stderr(std::fs::File::create(err).expect("stderr file"))
        .spawn()
        .expect("impostor starts");
    let mut stdin = child.stdin.take().expect("stdin");
    stdin.write_all(&[0x5a; 16]).expect("fake key");
    drop(stdin);
    Killed(child)
}

#[test]
fn an_impostor_agent_is_rejected_and_never_integrated() {
    let dir = Scratch::new("impostor");
    let expected = reference(&dir, "15");
    let run = run_name("impostor");
    let (rec, sum, err) = (dir.path("run.csv"), dir.path("run.json"), dir.path("world.err"));
    let mut w = Killed(
        world()
            .args(["run", scenario("swap.toml").to_str().unwrap(), "--run-name", &run, "--duration", "15"])
            .arg("--record")
            .arg(&rec)
            .arg("--summary")
            .arg(&sum)
            .stdout(Stdio::null())
            .stderr(std::fs::File::create(&err).expect("stderr file"))
            .spawn()
            .expect("world starts"),
    );
    assert!(wait_for(Duration::from_secs(30), || agent_pid(&run, "3").is_some()), "agent 3 never started");
    // Without credentials the binary refuses at once, naming why.
    let bare = agent().args(["--run-name", &run, "--id", "3"]).output().expect("agent runs");
    assert_eq!(bare.status.code(), Some(2));
    let bare_err = String::from_utf8_lossy(&bare.stderr);
    assert!(bare_err.contains("not started by a world: no credentials"), "{bare_err}");
    // With a made-up key it joins the services and is not believed: one
    // that commands u = (500, −500) whatever it senses, and a plain agent
    // binary, which refuses the world's samples (not sealed with its key).
    let mut fake = impostor(&run, "3", &["--inject", "hijack@0"], &dir.path("hijack.err"));
    let fake_pid = fake.0.id();
    let mut plain = impostor(&run, "5", &[], &dir.path("plain.err"));
    assert!(wait_for(Duration::from_secs(120), || matches!(w.0.try_wait(), Ok(Some(_)))), "the run did not end");
    let code = w.0.try_wait().ok().flatten().and_then(|s| s.code());
    let log = std::fs::read_to_string(&err).unwrap_or_default();
    assert_eq!(code, Some(0), "an impostor alone does not degrade the run: {log}");
    let v = common::hosts::summary(&sum);
    assert!(v["rejected_messages"].as_u64() >= Some(1), "rejected_messages = {}", v["rejected_messages"]);
    assert_eq!(v["faults"].as_array().map(Vec::len), Some(0), "{}", v["faults"]);
    let named = format!("rejected a command on agent 3's service sent as pid {fake_pid}");
    assert_eq!(log.matches(&named).count(), 1, "logged once, not per message: {log}");
    assert!(std::fs::read(&rec).expect("recording") == expected, "the impostor's commands changed the trajectory");
    let plain_err = std::fs::read_to_string(dir.path("plain.err")).unwrap_or_default();
    assert!(
        plain_err.contains("ignored a sensing sample") && plain_err.contains("the world did not seal"),
        "{plain_err}"
    );
    for f in [&mut fake, &mut plain] {
        assert!(wait_for(Duration::from_secs(5), || matches!(f.0.try_wait(), Ok(Some(_)))), "an impostor still runs");
    }
    assert_clean(&run);
}

#[test]
fn an_altered_command_under_a_copied_mac_is_rejected() {
    // Agent 3 sends, at tick 400 and before its true command, that command
    // with u = (500, −500) and the true command's MAC bytes.
    altered_command_is_rejected("tamper", "1.5", 400);
}

/// The world looks at the service of an agent that answers in its slot
/// every third tick (agent 3 at the ticks k with k + 3 a multiple of 3:
/// 1497, then 1500): one sent at tick 1498 of a run that ends at tick
/// 1499 is still counted, when the run ends.
#[test]
fn an_altered_command_just_before_the_end_is_counted() {
    altered_command_is_rejected("tamper-end", "1.499", 1498);
}

/// Agent 3 of a swap of `duration` s (dt 1 ms) sends, at tick `at` and
/// before its true command, that command altered under the true command's
/// MAC: counted once, named, and not integrated.
fn altered_command_is_rejected(test: &str, duration: &str, at: u64) {
    let dir = Scratch::new(&format!("impostor-{test}"));
    let expected = reference(&dir, duration);
    let run = run_name(test);
    let (rec, sum) = (dir.path("run.csv"), dir.path("run.json"));
    let out = world()
        .args(["run", scenario("swap.toml").to_str().unwrap(), "--run-name", &run, "--duration", duration])
        .args(["--inject", &format!("3:tamper@{at}")])
        .arg("--record")
        .arg(&rec)
        .arg("--summary")
        .arg(&sum)
        .output()
        .expect("world runs");
    let log = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{log}");
    let v = common::hosts::summary(&sum);
    assert_eq!(v["rejected_messages"].as_u64(), Some(1), "{v}");
    assert!(log.contains("its MAC does not match its contents"), "{log}");
    assert!(std::fs::read(&rec).expect("recording") == expected, "the altered command was integrated");
    assert_clean(&run);
}
