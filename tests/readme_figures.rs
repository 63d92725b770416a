//! The README's table of the paper's experiments: every figure in its
//! "ours" column is what the command beside it prints today, to the digits
//! printed (a figure cannot go stale). The commands are the table's own
//! (`W run scenarios/… --in-process`, the summary on stdout).

mod common;

use std::path::PathBuf;

use common::{scenario, world};
use serde_json::Value;

/// The "ours" cell (third column) of the README's row that starts with `row`.
fn ours(row: &str) -> String {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("README.md");
    let text = std::fs::read_to_string(&path).expect("README.md");
    let line = text
        .lines()
        .find(|l| l.starts_with(&format!("| {row} |")))
        .unwrap_or_else(|| panic!("README.md has no table row `| {row} |`"));
    line.split('|').nth(3).expect("a third column").trim().to_owned()
}

/// The numbers of a cell, as printed (their text, to compare digits).
fn numbers(cell: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut cur = String::new();
    for ch in cell.chars().chain([' ']) {
        if ch.is_ascii_digit() || (ch == '.' && !cur.is_empty()) {
            cur.push(ch);
        } else if !cur.is_empty() {
            out.push(std::mem::take(&mut cur).trim_end_matches('.').to_owned());
        }
    }
    out
}

/// `x` printed with the decimals of `printed`.
fn as_printed(x: f64, printed: &str) -> String {
    let decimals = printed.split_once('.').map_or(0, |(_, d)| d.len());
    format!("{x:.decimals$}")
}

/// The summary of `W run scenarios/NAME --in-process`.
fn summary(name: &str) -> Value {
    let out = world().arg("run").arg(scenario(name)).arg("--in-process").output().expect("world runs");
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).expect("the summary on stdout")
}

/// Each row's printed figures against the summary's fields, in order.
fn check(row: &str, s: &Value, fields: &[&str]) {
    let printed = numbers(&ours(row));
    assert_eq!(printed.len(), fields.len(), "README row `{row}`: figures {printed:?} for fields {fields:?}");
    for (p, f) in printed.iter().zip(fields) {
        let got = s[f].as_f64().unwrap_or_else(|| panic!("summary field {f}: {s}"));
        assert_eq!(&as_printed(got, p), p, "README row `{row}` says {p}; `world run` says {f} = {got}");
    }
}

#[test]
fn the_readmes_swap_figures_are_what_the_swap_prints() {
    let s = summary("swap.toml");
    check("swap: min agent–agent / agent–obstacle distance", &s, &["min_agent_distance", "min_obstacle_distance"]);
    check("swap: min c_i, max ‖u_i‖, goal error at 15 s", &s, &["min_c", "max_control_norm", "max_goal_error"]);
    check("swap: certificate margin > 0", &s, &["min_certificate_margin"]);
}

#[test]
fn the_readmes_flock_figures_are_what_the_flock_prints() {
    let s = summary("flock.toml");
    check(
        "flock: 0.5 < d_ij < 3.5 on E(0) (Fig. 3), min pair distance",
        &s,
        &["min_link_distance", "max_link_distance"],
    );
    check("flock: min c_i, max ‖u_i‖ (Fig. 5)", &s, &["min_c", "max_control_norm"]);
}
