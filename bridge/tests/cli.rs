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

/// Makes a set of the link's certificates in a fresh folder.
fn certs(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("ssw-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    let (code, err) = bridge(&["certs", d.to_str().expect("utf-8"), "--host", "127.0.0.1", "--days", "2"]);
    assert_eq!(code, Some(0), "{err}");
    d
}

#[test]
fn a_key_of_another_certificate_or_two_authorities_exit_2_naming_the_files() {
    let (a, b) = (certs("a"), certs("b"));
    std::fs::copy(b.join("world/key.pem"), a.join("world/key.pem")).expect("swap the key");
    let world = a.join("world");
    let serve = |dir: &std::path::Path| {
        let d = dir.to_str().expect("utf-8").to_owned();
        bridge(&["serve", "--run-name", "x", "--listen", "tls/127.0.0.1:1", "--ids", "1", "--tls", &d])
    };
    let (code, err) = serve(&world);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("key.pem"), "a key that is not the certificate's names it: {err}");
    let two = [
        std::fs::read_to_string(b.join("ca.pem")).expect("ca"),
        std::fs::read_to_string(b.join("ca.pem")).expect("ca"),
    ];
    std::fs::write(b.join("world/ca.pem"), two.concat()).expect("two authorities");
    let (code, err) = serve(&b.join("world"));
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("ca.pem") && err.contains("more than one certificate"), "{err}");
    for d in [a, b] {
        let _ = std::fs::remove_dir_all(d);
    }
}
