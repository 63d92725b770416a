//! The README's command synopsis against the programs' own `--help`, so the
//! synopsis cannot drift from the binaries (issue 30, item 6).
//!
//! Every command (`world run`, `monitor`, `monitor plot`, `agent`,
//! `safeswarm-bridge serve`, …) has one block in README.md between
//! `<!-- synopsis: COMMAND -->` and `<!-- /synopsis -->`. For each
//! subcommand a program's `--help` lists, the test asserts that the block
//! exists, that it names every long flag `COMMAND --help` lists, and that
//! every flag it names is one the program accepts: a flag the help hides
//! (a test-only one such as `world run --inject`) counts when the program
//! parses it, i.e. does not answer "unexpected argument".

mod common;

use std::collections::BTreeSet;
use std::fs::File;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Duration;

use common::{Killed, Scratch, wait_for};

/// How long one `--help` may take [s] before the test fails (default 30).
const HELP_TIMEOUT_S: u64 = 30;

/// The flags every clap program has and the README need not repeat.
const IMPLICIT: [&str; 2] = ["--help", "--version"];

/// A program and the name the README's markers give it.
struct Program {
    label: &'static str,
    exe: PathBuf,
}

fn programs() -> Vec<Program> {
    vec![
        Program { label: "world", exe: env!("CARGO_BIN_EXE_world").into() },
        Program { label: "monitor", exe: env!("CARGO_BIN_EXE_monitor").into() },
        Program { label: "agent", exe: env!("CARGO_BIN_EXE_agent").into() },
        Program { label: "safeswarm-bridge", exe: common::hosts::bridge_bin() },
    ]
}

/// Runs `exe args…` with a bounded wait; returns (exit code, stdout, stderr).
fn run(scratch: &Scratch, exe: &Path, args: &[&str]) -> (Option<i32>, String, String) {
    let (out, err) = (scratch.path("stdout"), scratch.path("stderr"));
    let child = Command::new(exe)
        .args(args)
        .stdin(Stdio::null())
        .stdout(File::create(&out).expect("stdout file"))
        .stderr(File::create(&err).expect("stderr file"))
        .spawn()
        .unwrap_or_else(|e| panic!("{}: {e}", exe.display()));
    let mut child = Killed(child);
    let mut code = None;
    let done = wait_for(Duration::from_secs(HELP_TIMEOUT_S), || match child.0.try_wait() {
        Ok(Some(s)) => {
            code = s.code();
            true
        }
        _ => false,
    });
    assert!(done, "{} {args:?} did not end within {HELP_TIMEOUT_S} s", exe.display());
    let read = |p: &Path| std::fs::read_to_string(p).unwrap_or_default();
    (code, read(&out), read(&err))
}

/// The subcommands a program's `--help` lists under "Commands:" (not `help`).
fn subcommands(help: &str) -> Vec<String> {
    let section = help.lines().skip_while(|l| !l.starts_with("Commands:")).skip(1);
    section
        .take_while(|l| !l.trim().is_empty())
        .filter(|l| l.starts_with("  ") && !l.starts_with("   "))
        .filter_map(|l| l.split_whitespace().next())
        .filter(|s| *s != "help")
        .map(str::to_owned)
        .collect()
}

/// The long flags of a `--help` text: clap indents an option line by two
/// (`  -h, --help`) or six spaces (`      --rt`); a wrapped description is
/// indented further, or not at all when it wraps the command's about text.
fn help_flags(help: &str) -> BTreeSet<String> {
    let mut flags = BTreeSet::new();
    for line in help.lines() {
        let rest = line.trim_start();
        if !(2..=6).contains(&(line.len() - rest.len())) || !rest.starts_with('-') {
            continue;
        }
        let rest = if rest.starts_with("--") { rest } else { rest.get(4..).unwrap_or("") };
        if let Some(f) = long_flags(rest).into_iter().next().filter(|_| rest.starts_with("--")) {
            flags.insert(f);
        }
    }
    flags.retain(|f| !IMPLICIT.contains(&f.as_str()));
    flags
}

/// Every `--xyz` token of a text.
fn long_flags(text: &str) -> BTreeSet<String> {
    let mut flags = BTreeSet::new();
    let b = text.as_bytes();
    let mut i = 0;
    while i + 2 < b.len() {
        let starts = b[i] == b'-' && b[i + 1] == b'-' && b[i + 2].is_ascii_lowercase();
        if starts && (i == 0 || !(b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'-')) {
            let end = (i + 2..b.len()).find(|&j| !(b[j].is_ascii_alphanumeric() || b[j] == b'-')).unwrap_or(b.len());
            flags.insert(text[i..end].trim_end_matches('-').to_owned());
            i = end;
        } else {
            i += 1;
        }
    }
    flags
}

/// The README's synopsis block of `command`, if it has one.
fn block<'a>(readme: &'a str, command: &str) -> Option<&'a str> {
    let open = format!("<!-- synopsis: {command} -->");
    let start = readme.find(&open)? + open.len();
    let len = readme[start..].find("<!-- /synopsis -->")?;
    Some(&readme[start..start + len])
}

/// Every command a README marker names.
fn marked(readme: &str) -> BTreeSet<String> {
    readme.split("<!-- synopsis: ").skip(1).filter_map(|s| s.split(" -->").next()).map(str::to_owned).collect()
}

/// Whether `exe sub… FLAG=x --help` parses FLAG (a hidden flag does).
fn accepts(scratch: &Scratch, exe: &Path, sub: &[&str], flag: &str) -> bool {
    let probe = format!("{flag}=x");
    let args: Vec<&str> = sub.iter().copied().chain([probe.as_str(), "--help"]).collect();
    let (_, _, err) = run(scratch, exe, &args);
    !err.contains(&format!("unexpected argument '{flag}"))
}

/// What is wrong with one command's block, if anything.
fn check_command(scratch: &Scratch, readme: &str, p: &Program, sub: &[&str]) -> Vec<String> {
    let command = std::iter::once(p.label).chain(sub.iter().copied()).collect::<Vec<_>>().join(" ");
    let args: Vec<&str> = sub.iter().copied().chain(["--help"]).collect();
    let (code, help, err) = run(scratch, &p.exe, &args);
    assert_eq!(code, Some(0), "{command} --help: {err}");
    let Some(text) = block(readme, &command) else {
        return vec![format!("{command}: no README block `<!-- synopsis: {command} -->` … `<!-- /synopsis -->`")];
    };
    let (want, named) = (help_flags(&help), long_flags(text));
    let mut wrong: Vec<String> =
        want.difference(&named).map(|f| format!("{command}: --help has {f}, the README's synopsis does not")).collect();
    for f in named.difference(&want) {
        if !accepts(scratch, &p.exe, sub, f) {
            wrong.push(format!("{command}: the README's synopsis names {f}, which {command} does not accept"));
        }
    }
    wrong
}

#[test]
fn the_readme_synopsis_names_every_flag_of_every_command_and_no_other() {
    let scratch = Scratch::new("readme-synopsis");
    let readme = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("README.md")).expect("README.md");
    let (mut wrong, mut seen) = (Vec::new(), BTreeSet::new());
    for p in programs() {
        let (_, top, _) = run(&scratch, &p.exe, &["--help"]);
        let subs = subcommands(&top);
        if subs.is_empty() || !help_flags(&top).is_empty() {
            wrong.extend(check_command(&scratch, &readme, &p, &[]));
            seen.insert(p.label.to_owned());
        }
        for s in &subs {
            wrong.extend(check_command(&scratch, &readme, &p, &[s.as_str()]));
            seen.insert(format!("{} {s}", p.label));
        }
    }
    for extra in marked(&readme).difference(&seen) {
        wrong.push(format!("the README has a synopsis of `{extra}`, which no program's --help lists"));
    }
    assert!(wrong.is_empty(), "README.md's synopsis and --help disagree ({}):\n{}", wrong.len(), wrong.join("\n"));
}

#[test]
fn the_flag_readers_find_what_they_should() {
    let help = "About (`world run --listen\n--remote`)\nOptions:\n      --run-name <RUN_NAME>\n          text about --not-a-flag)\n  -h, --help\n      --rt\n";
    assert_eq!(help_flags(help), BTreeSet::from(["--run-name".to_owned(), "--rt".to_owned()]));
    let text = "world run X [--in-process] [--mode M] `--x-y=1` a--b --tls DIR/world";
    let want = ["--in-process", "--mode", "--x-y", "--tls"].map(str::to_owned);
    assert_eq!(long_flags(text), BTreeSet::from(want));
    let cmds = "Commands:\n  run    Run\n         wrapped\n  help   Print\n\nOptions:\n";
    assert_eq!(subcommands(cmds), vec!["run".to_owned()]);
}
