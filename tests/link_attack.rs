//! The link is a door (docs/runtime.md §19 "Who may use the link"): a
//! stranger that reaches host A's port — another user, in another network
//! namespace, with a Zenoh client of its own (`safeswarm-bridge probe`) —
//! learns no run name and no key and gets no command applied; a second
//! join of the same agents is refused; idle connections do not keep the
//! real join out; and the summary counts what was refused. A plaintext
//! link (`--insecure-plaintext-link`) is the control: there the same probe
//! gets the keys, so the probe is able to.
//!
//! The two hosts: tests/common/hosts.rs (as root, network namespaces).

mod common;

use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

use common::hosts::{Hosts, Side, bridge_bin, ended_safe, spawn_piped, spawn_quiet, text};
use common::{scenario, wait_for};
use serde_json::Value;

/// The stranger's user (nobody) when the test runs as root.
const STRANGER: u32 = 65534;

fn root() -> bool {
    safeswarm_os::user_root::uid() == 0
}

/// Runs `f` on a thread in host B's network namespace (or here, on loopback).
fn on_host_b<T: Send + 'static>(h: &Hosts, f: impl FnOnce() -> T + Send + 'static) -> T {
    let ns = h.netns.as_ref().map(|n| PathBuf::from(format!("/run/netns/{}", n.b)));
    std::thread::spawn(move || {
        if let Some(ns) = ns {
            let fd = std::fs::File::open(&ns).expect("host B's namespace");
            // SAFETY: setns on a valid namespace descriptor affects this thread only.
            let rc = unsafe { libc::setns(std::os::fd::AsRawFd::as_raw_fd(&fd), libc::CLONE_NEWNET) };
            assert_eq!(rc, 0, "setns");
        }
        f()
    })
    .join()
    .expect("the thread on host B")
}

/// Host A's `HOST:PORT`.
fn address(h: &Hosts) -> String {
    h.endpoint.split_once('/').map(|(_, a)| a.to_owned()).expect("an endpoint")
}

/// Waits (bounded) until host A's door accepts TCP from host B.
fn wait_for_door(h: &Hosts) {
    let addr = address(h);
    let open = on_host_b(h, move || wait_for(Duration::from_secs(30), || TcpStream::connect(&addr).is_ok()));
    assert!(open, "host A's bridge never listened on {}", h.endpoint);
}

/// `program args…` as the stranger on host B (another user as root).
fn stranger(h: &Hosts, home: &Path, program: &Path) -> Command {
    let mut c = match &h.netns {
        Some(n) => {
            let mut c = common::binary("ip");
            c.args(["netns", "exec", &n.b]);
            c
        }
        None => common::binary("env"),
    };
    if root() {
        let id = STRANGER.to_string();
        c.args(["setpriv", "--reuid", &id, "--regid", &id, "--clear-groups"]);
    }
    c.arg("env").arg(format!("TMPDIR={}", home.display())).arg(program);
    c
}

/// The user roots the stranger's processes fall back to when theirs under
/// its TMPDIR would not fit a socket path (/dev/shm, then /tmp); removed
/// at the end when empty (another test's stranger may still use them).
fn remove_strangers_root() {
    for dir in ["/dev/shm", "/tmp"] {
        let _ = std::fs::remove_dir(format!("{dir}/safeswarm-{STRANGER}"));
    }
}

/// A folder the stranger owns.
fn stranger_home(h: &Hosts) -> PathBuf {
    let home = h.dir.path("stranger");
    std::fs::create_dir_all(&home).expect("stranger's folder");
    if root() {
        // The scratch folder lets the stranger through to its own.
        std::fs::set_permissions(&h.dir.0, std::os::unix::fs::PermissionsExt::from_mode(0o711)).expect("chmod");
        std::os::unix::fs::chown(&home, Some(STRANGER), Some(STRANGER)).expect("chown");
    }
    home
}

/// One probe as the stranger: its findings.
fn probe(h: &Hosts, home: &Path, how: &[&str]) -> Value {
    let o = stranger(h, home, &bridge_bin())
        .args(["probe", "--connect"])
        .arg(h.endpoint.replace("tls/", if how.contains(&"--insecure-plaintext-link") { "tcp/" } else { "tls/" }))
        .args(["--run-name", &h.run, "--ids", "4,5", "--wait-s", "2"])
        .args(how)
        .output()
        .expect("the probe runs");
    assert!(o.status.success(), "probe {how:?}: {}", text(&o));
    serde_json::from_slice(&o.stdout).unwrap_or_else(|e| panic!("probe {how:?}: {e}: {}", text(&o)))
}

/// The stranger's own certificates: `world certs` of another authority.
fn strangers_certs(h: &Hosts, home: &Path) -> PathBuf {
    let own = home.join("own");
    let host = address(h).rsplit_once(':').map(|(a, _)| a.to_owned()).expect("host");
    let o = stranger(h, home, Path::new(env!("CARGO_BIN_EXE_world")))
        .arg("certs")
        .arg(&own)
        .args(["--host", &host])
        .output()
        .expect("world certs runs");
    assert!(o.status.success(), "{}", text(&o));
    own.join("join")
}

fn nothing_learned(found: &Value, how: &str) {
    assert_eq!(found["connected"], false, "{how}: {found}");
    assert_eq!(found["runs"], serde_json::json!([]), "{how}: {found}");
    assert_eq!(found["keys"], 0, "{how}: {found}");
    assert_eq!(found["hello"], "no answer", "{how}: {found}");
}

fn refused(s: &Value) -> &Value {
    &s["bridge"]["stage"]["refused"]
}

#[test]
fn a_stranger_at_the_port_learns_nothing_and_moves_nothing_and_a_second_join_is_refused() {
    let h = Hosts::new("attack", "x", 7460);
    let home = stranger_home(&h);
    let foreign = strangers_certs(&h, &home);
    let sum = h.dir.path("world.json");
    // The second join below must find the first one's run still going: it
    // comes after the catcher's 4 s and a probe, so the lockstep run is the
    // swap's whole 15 s of simulated time (15 001 ticks, each a round trip
    // over the link), not 4 s, which the batched bridge ran in under 3 s of
    // wall time, ending before the second join asked.
    let world = spawn_quiet(
        h.world_a("run", &scenario("swap.toml"))
            .args(["--duration", "15", "--agent-timeout-ms", "20000", "--summary"])
            .arg(&sum),
    );
    wait_for_door(&h);
    nothing_learned(&probe(&h, &home, &["--insecure-plaintext-link"]), "plain TCP on the TLS port");
    let tls = foreign.display().to_string();
    nothing_learned(&probe(&h, &home, &["--tls", &tls]), "another authority's certificate");
    // A holder of the join certificate as a Zenoh client, standing in for
    // host A (a complete queryable on everything) while the real join asks:
    // host A's door session refuses its queryable, so it catches nothing.
    let catcher = spawn_piped(
        h.command(Side::B, &bridge_bin())
            .args(["probe", "--connect", &h.endpoint, "--run-name", &h.run, "--ids", "6", "--wait-s", "4"])
            .arg("--tls")
            .arg(h.side("join"))
            .arg("--as-client"),
    );
    // The probe says nothing until it ends, so no line or file tells when
    // its queryable is declared: 1.5 s of its 4 s is the margin for that
    // (a late catcher would only make the assertion below easier to pass).
    std::thread::sleep(Duration::from_millis(1500));
    let join = h.join("4,5,6,7");
    let caught = catcher.wait_output();
    let caught: Value = serde_json::from_slice(&caught.stdout).unwrap_or_else(|e| panic!("{e}: {}", text(&caught)));
    assert_eq!(caught["caught"], 0, "another join's hello reached a certificate holder: {caught}");
    // A monitor's certificate: a session, but no key and no command path.
    let watch = h.side("watch").display().to_string();
    let o = h
        .command(Side::B, &bridge_bin())
        .args(["probe", "--connect", &h.endpoint, "--run-name", &h.run, "--ids", "4,5", "--tls", &watch])
        .output()
        .expect("the probe runs");
    let found: Value = serde_json::from_slice(&o.stdout).unwrap_or_else(|e| panic!("{e}: {}", text(&o)));
    assert_eq!((&found["keys"], &found["hello"]), (&Value::from(0), &Value::from("no answer")), "{found}");
    // A second join of agent 5 (the legitimate join holds it).
    let second = h
        .world(Side::B)
        .args(["join", "--connect", &h.endpoint, "--run-name", &h.run, "--ids", "5", "--tls"])
        .arg(h.side("join"))
        .args(["--local-name", &format!("{}-2", h.local)])
        .output()
        .expect("the second join runs");
    assert_eq!(second.status.code(), Some(2), "{}", text(&second));
    assert!(text(&second).contains("agents [5] have already joined"), "{}", text(&second));
    let (s, err) = ended_safe(world, join, &sum);
    assert!(refused(&s)["tls_connections"].as_u64() >= Some(2), "{}", refused(&s));
    assert!(refused(&s)["joins"].as_u64() >= Some(1), "{}", refused(&s));
    assert!(err.contains("refused a join"), "{err}");
    remove_strangers_root();
    h.assert_clean(&[&format!("{}-2", h.local)]);
}

#[test]
fn idle_connections_at_the_port_do_not_keep_the_join_out() {
    let h = Hosts::new("idle", "i", 7461);
    let sum = h.dir.path("world.json");
    let world = spawn_quiet(
        h.world_a("run", &scenario("swap.toml"))
            .args(["--duration", "2", "--agent-timeout-ms", "20000", "--summary"])
            .arg(&sum),
    );
    wait_for_door(&h);
    let addr = address(&h);
    // 150 connections from host B that never say a word, held to the end.
    let idle: Vec<TcpStream> = on_host_b(&h, move || (0..150).filter_map(|_| TcpStream::connect(&addr).ok()).collect());
    assert!(idle.len() >= 100, "only {} idle connections opened", idle.len());
    let join = h.join("4,5,6,7");
    let (s, _) = ended_safe(world, join, &sum);
    drop(idle);
    assert!(refused(&s)["tls_connections"].as_u64() >= Some(100), "{}", refused(&s));
    h.assert_clean(&[]);
}

#[test]
fn the_same_probe_gets_the_keys_of_a_plaintext_link() {
    let h = Hosts::new("plain", "p", 7462);
    let home = stranger_home(&h);
    let plain = h.endpoint.replace("tls/", "tcp/");
    let world = spawn_quiet(h.world(Side::A).arg("run").arg(scenario("swap.toml")).args([
        "--run-name",
        &h.run,
        "--listen",
        &plain,
        "--remote",
        "4,5,6,7",
        "--insecure-plaintext-link",
        "--duration",
        "1",
    ]));
    wait_for_door(&h);
    let found = probe(&h, &home, &["--insecure-plaintext-link"]);
    assert_eq!(found["connected"], true, "{found}");
    assert_eq!(found["runs"], serde_json::json!([h.run]), "the run's name leaks: {found}");
    assert_eq!(found["keys"], 2, "the keys leak: {found}");
    // SAFETY: signalling our own child, not yet reaped.
    unsafe { libc::kill(world.0.id() as i32, libc::SIGTERM) };
    let _ = world.wait_output();
    remove_strangers_root();
    h.assert_clean(&[]);
}
