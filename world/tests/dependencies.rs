//! The world builds on the verifier, never on the monitor: none of the
//! monitor's terminal or plotting crates may reach it, even indirectly.

use std::process::Command;

/// Crates of the live view and the plots.
const MONITOR_ONLY: [&str; 4] = ["safeswarm-monitor", "ratatui", "crossterm", "plotters"];

#[test]
fn the_world_depends_on_no_monitor_crate() {
    let out = Command::new(env!("CARGO"))
        .args(["tree", "--offline", "--locked", "-p", "safeswarm-world", "-e", "normal", "--prefix", "none"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("cargo tree runs");
    assert!(out.status.success(), "cargo tree failed: {}", String::from_utf8_lossy(&out.stderr));
    let tree = String::from_utf8(out.stdout).expect("cargo tree prints UTF-8");
    let names: Vec<&str> = tree.lines().filter_map(|l| l.split_whitespace().next()).collect();
    assert!(names.contains(&"safeswarm-verify"), "the world should use the verifier:\n{tree}");
    for name in MONITOR_ONLY {
        assert!(!names.contains(&name), "{name} reaches the world:\n{tree}");
    }
}

/// The crates of the Zenoh link, which only the bridge program links.
const BRIDGE_ONLY: [&str; 2] = ["zenoh", "safeswarm-bridge"];

#[test]
fn neither_the_world_nor_the_root_binaries_link_zenoh() {
    // The root package owns the world, agent and monitor binaries.
    for package in ["safeswarm-world", "safeswarm"] {
        let out = Command::new(env!("CARGO"))
            .args(["tree", "--offline", "--locked", "-p", package, "-e", "normal", "--prefix", "none"])
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .output()
            .expect("cargo tree runs");
        assert!(out.status.success(), "cargo tree failed: {}", String::from_utf8_lossy(&out.stderr));
        let tree = String::from_utf8(out.stdout).expect("cargo tree prints UTF-8");
        let names: Vec<&str> = tree.lines().filter_map(|l| l.split_whitespace().next()).collect();
        assert!(names.contains(&"iceoryx2"), "{package} should use iceoryx2:\n{tree}");
        for name in BRIDGE_ONLY {
            assert!(!names.contains(&name), "{name} reaches {package}:\n{tree}");
        }
    }
}
