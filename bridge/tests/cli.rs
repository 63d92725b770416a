//! The bridge program's command line: bad input exits 2 with a message
//! naming the flag and the rule, before any link or namespace is touched.
//! (Being an integration test of this package, it also makes
//! `cargo test --workspace` build the program, which tests/bridge.rs of
//! the root package runs.)

use std::process::Command;

fn bridge(args: &[&str]) -> (Option<i32>, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_safeswarm-bridge")).args(args).output().expect("the bridge runs");
    (out.status.code(), String::from_utf8_lossy(&out.stderr).into_owned())
}

#[test]
fn bad_endpoints_ids_and_names_exit_2_naming_the_flag() {
    let cases: [(&[&str], &str); 10] = [
        (&["serve", "--run-name", "x", "--listen", "tcp/h:1", "--ids", "1"], "--insecure-plaintext-link"),
        (&["serve", "--run-name", "x", "--listen", "tls/h:1", "--ids", "1"], "needs --tls DIR"),
        (&["certs", "/nonexistent-ssw/x"], "--host"),
        (
            &["watch", "--run-name", "x", "--connect", "tcp/h:1", "--local-name", "a.b", "--insecure-plaintext-link"],
            "run name",
        ),
        (&["watch", "--run-name", "x", "--connect", "tcp/h", "--local-name", "y"], "--connect"),
        (
            &["join", "--run-name", "x", "--connect", "10.0.0.1:7447", "--ids", "1", "--agent-exe", "/bin/true"],
            "--connect",
        ),
        (
            &[
                "join",
                "--run-name",
                "x",
                "--connect",
                "tcp/h:1",
                "--ids",
                "1,1",
                "--agent-exe",
                "/bin/true",
                "--insecure-plaintext-link",
            ],
            "listed twice",
        ),
        (
            &[
                "join",
                "--run-name",
                "a.b",
                "--connect",
                "tcp/h:1",
                "--ids",
                "1",
                "--agent-exe",
                "/bin/true",
                "--insecure-plaintext-link",
            ],
            "run name",
        ),
        (&["serve", "--run-name", "x", "--listen", "tcp/h:1", "--ids", "q", "--insecure-plaintext-link"], "--ids"),
        (
            &[
                "join",
                "--run-name",
                "x",
                "--connect",
                "tcp/h:1",
                "--ids",
                "1",
                "--agent-exe",
                "/bin/true",
                "--link-timeout-s",
                "0",
                "--insecure-plaintext-link",
            ],
            "--link-timeout-s",
        ),
    ];
    for (args, what) in cases {
        let (code, err) = bridge(args);
        assert_eq!(code, Some(2), "{args:?}: {err}");
        assert!(err.contains(what), "{args:?} should name {what}: {err}");
    }
}

#[test]
fn a_join_with_no_world_to_join_gives_up_within_its_timeout() {
    let port = std::net::TcpListener::bind("127.0.0.1:0").and_then(|l| l.local_addr()).map(|a| a.port()).expect("port");
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let args = ["join", "--run-name", "nobody", "--connect", &endpoint, "--ids", "0", "--agent-exe", "/bin/true"];
    let args = [&args[..], &["--insecure-plaintext-link"]].concat();
    let (code, err) = bridge(&[&args[..], &["--connect-timeout-s", "1"]].concat());
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains("no bridge answered") && err.contains("world run --listen"), "{err}");
}
