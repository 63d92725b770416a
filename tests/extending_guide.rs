//! docs/extending.md §2 as printed: its two programs are the examples the
//! workspace builds (`examples/to_goal.rs`, `examples/own_loop.rs`) to the
//! byte, and the loop of one's own records exactly what the library's loop
//! records. `.ci/extending-walk` builds the same text outside the workspace.

mod common;

use std::path::{Path, PathBuf};
use std::time::Duration;

use common::{Scratch, leftovers, run_name, scenario, wait_for, world};

/// docs/extending.md.
fn guide() -> String {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("docs").join("extending.md");
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// The fenced block of §2 tagged `file=PATH`, without its fences.
fn block(guide: &str, path: &str) -> String {
    let opening = format!("```rust file={path}\n");
    let start =
        guide.find(&opening).unwrap_or_else(|| panic!("docs/extending.md: no block `{opening}`")) + opening.len();
    let len = guide[start..].find("\n```\n").expect("the block is closed");
    format!("{}\n", &guide[start..start + len])
}

/// An example's source without its leading `//!` comment and the blank line after it.
fn example_body(name: &str) -> String {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("examples").join(format!("{name}.rs"));
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let body: Vec<&str> = text.lines().skip_while(|l| l.starts_with("//!")).skip_while(|l| l.is_empty()).collect();
    format!("{}\n", body.join("\n"))
}

#[test]
fn the_guides_programs_are_the_examples_to_the_byte() {
    let g = guide();
    let programs = [
        ("examples/filter_alone.rs", "filter_alone"),
        ("my-agent/src/main.rs", "to_goal"),
        ("my-agent/src/bin/own_loop.rs", "own_loop"),
    ];
    for (file, example) in programs {
        assert_eq!(block(&g, file), example_body(example), "docs/extending.md's {file} is not examples/{example}.rs");
    }
}

/// §3's excerpt of `examples/custom_model/main.rs`: each of its lines (a
/// trailing `//` comment cut) is a line of the file, in the file's order.
#[test]
fn the_guides_excerpt_is_in_the_example_it_cites() {
    let g = guide();
    let opening = "```rust excerpt=examples/custom_model/main.rs\n";
    let start = g.find(opening).expect("docs/extending.md §3's excerpt") + opening.len();
    let excerpt = &g[start..start + g[start..].find("\n```\n").expect("closed")];
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("examples/custom_model/main.rs");
    let file = std::fs::read_to_string(&path).expect("the example");
    let mut lines = file.lines();
    for want in excerpt.lines().map(|l| l.split(" // ").next().unwrap_or(l).trim_end()).filter(|l| !l.is_empty()) {
        assert!(lines.any(|l| l == want), "docs/extending.md §3: `{want}` is not (in order) in {}", path.display());
    }
}

/// An example program built beside the binaries (`cargo test` builds the examples).
fn example(name: &str) -> PathBuf {
    let bin = Path::new(env!("CARGO_BIN_EXE_world"));
    let exe = bin.parent().expect("the target folder").join("examples").join(name);
    assert!(exe.is_file(), "{} missing: `cargo test --workspace` builds the examples", exe.display());
    exe
}

/// The swap under the guarded mode for 1 s with `program` as every agent; the recording.
fn recorded(dir: &Scratch, program: &str) -> Vec<u8> {
    let (csv, name) = (dir.path(&format!("{program}.csv")), run_name(&format!("guide-{program}")));
    let out = world()
        .args(["run", scenario("swap.toml").to_str().unwrap_or_default(), "--safety", "guarded"])
        .args(["--duration", "1", "--run-name", &name, "--summary", dir.path("s.json").to_str().unwrap_or_default()])
        .arg("--agent-bin")
        .arg(example(program))
        .arg("--record")
        .arg(&csv)
        .output()
        .expect("world runs");
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(wait_for(Duration::from_secs(3), || leftovers(&name).is_empty()), "leftovers {:?}", leftovers(&name));
    std::fs::read(&csv).expect("recording written")
}

#[test]
fn a_loop_of_ones_own_records_what_the_librarys_loop_records() {
    let dir = Scratch::new("guide-loops");
    let (library, own) = (recorded(&dir, "to_goal"), recorded(&dir, "own_loop"));
    assert!(!library.is_empty());
    assert!(library == own, "examples/own_loop.rs recorded other bytes than examples/to_goal.rs");
}
