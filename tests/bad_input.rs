//! End-to-end: every bad scenario and STATE.json in `tests/fixtures/bad/` is
//! rejected by the real `world` binary with exit code 2 and one short
//! message that names the file, the place and the rule (issue 6).
//!
//! To add a case: put the file in `tests/fixtures/bad/` (begin a TOML file
//! with a `# Bad input: …` line saying what is wrong) and add a row to
//! [`CASES`]. A row whose file does not exist tests a missing file.

mod common;

use std::path::{Path, PathBuf};
use std::process::Output;

use common::{Scratch, scenario, world};

/// How a fixture is fed to `world`.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Via {
    /// `world run FIXTURE --in-process` and `world check FIXTURE`.
    Scenario,
    /// `world eval scenarios/swap.toml --state FIXTURE`.
    State,
}

/// One row: a fixture and the substrings its message must contain (the
/// place, the rule, the value).
struct Case {
    file: &'static str,
    via: Via,
    expect: &'static [&'static str],
}

const fn toml(file: &'static str, expect: &'static [&'static str]) -> Case {
    Case { file, via: Via::Scenario, expect }
}

const fn json(file: &'static str, expect: &'static [&'static str]) -> Case {
    Case { file, via: Via::State, expect }
}

#[rustfmt::skip]
const CASES: &[Case] = &[
    // Unreadable, empty, not TOML.
    toml("nonexistent.toml",            &["cannot read the file", "No such file"]),
    toml("not_utf8.toml",               &["cannot read the file", "valid UTF-8"]),
    toml("empty.toml",                  &["the file is empty"]),
    toml("comments_only.toml",          &["required field(s) missing: `dim`, `simulation`, `barrier`, `defaults`"]),
    toml("malformed_toml.toml",         &["line 7", "dim = = 2", "extra `=`"]),
    toml("unclosed_table.toml",         &["line 13", "[barrier", "unclosed table"]),
    toml("duplicate_key.toml",          &["line 16", "r = 0.4", "duplicate key"]),
    toml("huge_float.toml",             &["line 14", "R = 1e400", "overflowed"]),
    // Not the schema: unknown, missing, mistyped fields and variants.
    toml("unknown_field.toml",          &["line 21", "unknown field `kapa`", "`kappa`"]),
    toml("unknown_table.toml",          &["[simulaton]", "unknown field `simulaton`"]),
    toml("unknown_agent_field.toml",    &["position = [-1.0, -4.0]", "unknown field `position`"]),
    toml("missing_field.toml",          &["1 required field(s) missing: `barrier.kappa`"]),
    toml("missing_table.toml",          &["required field(s) missing: `defaults`"]),
    toml("missing_fields_many.toml",    &["5 required field(s) missing: `simulation.duration`, `barrier.gamma`, \
                                           `barrier.kappa`, `defaults.nominal.k1`, `defaults.nominal.k2`"]),
    toml("deeply_nested.toml",          &["line 2", "cannot recurse further", "[[[[…"]),
    toml("wrong_type_string.toml",      &["gamma = \"0.1\"", "invalid type: string \"0.1\", expected f64"]),
    toml("wrong_type_count.toml",       &["[placement]", "string \"8\", expected usize in `count`"]),
    toml("wrong_type_gain.toml",        &["nominal = { kind = \"swap\", k1 = true", "expected f64 in `k1`"]),
    toml("wrong_type_vector.toml",      &["p = -2.0", "expected a sequence"]),
    toml("negative_count.toml",         &["[placement]", "integer `-8`, expected usize in `count`"]),
    toml("unknown_dynamics.toml",       &["dynamics = {", "unknown variant `unicycle`", "`quadratic_drag`"]),
    toml("unknown_controller.toml",     &["nominal = {", "unknown variant `pid`", "`flocking`"]),
    toml("unknown_constraint.toml",     &["constraint = {", "unknown variant `box`", "`disc`"]),
    // Values out of range, non-finite, mis-sized.
    toml("dim_4.toml",                  &["dim: must be 2 or 3 (got 4)"]),
    toml("negative_duration.toml",      &["simulation.duration: must be finite and > 0 (got -15)"]),
    toml("negative_radius.toml",        &["placement.radius: must be finite and > 0 (got -1.6)"]),
    toml("negative_drag.toml",          &["defaults.dynamics.drag: must be finite and ≥ 0 (got -0.1)"]),
    toml("zero_gamma.toml",             &["barrier.gamma: must be finite and > 0 (got 0)"]),
    toml("nan_dt.toml",                 &["simulation.dt: must be finite and > 0 (got NaN)"]),
    toml("inf_kappa.toml",              &["barrier.kappa: must be finite and > 0 (got inf)"]),
    toml("nan_position.toml",           &["agents[3].p: every component must be finite", "NaN"]),
    toml("neg_inf_velocity.toml",       &["agents[1].q: every component must be finite", "-inf"]),
    toml("wrong_vector_length.toml",    &["agents[3].p: must have 2 components (dim = 2)"]),
    toml("dt_exceeds_duration.toml",    &["simulation.dt: must not exceed the duration", "dt = 20"]),
    // Finite but too large to run (a runaway or an overflow at tick 0).
    toml("huge_gamma.toml",             &["barrier.gamma: must be at most 1e6 in magnitude (got 1e308)"]),
    toml("huge_kappa.toml",             &["barrier.kappa: must be at most 1e6 in magnitude (got 1e308)"]),
    toml("huge_k1.toml",                &["defaults.nominal.k1: must be at most 1e6 in magnitude (got 1e308)"]),
    toml("huge_drag.toml",              &["defaults.dynamics.drag: must be at most 1e6 in magnitude (got 1e308)"]),
    toml("random_huge_extent.toml",     &["placement.extent: must be at most 1e6 in magnitude (got 1e308)"]),
    // The barrier's ordering r < r0 < R, r < r1 < R.
    toml("r_equals_r0.toml",            &["barrier.r0: must satisfy r < r0 < R", "r = 1, r0 = 1"]),
    toml("r_above_r0.toml",             &["barrier.r0: must satisfy r < r0 < R", "r = 1.5, r0 = 1"]),
    toml("r0_equals_R.toml",            &["barrier.r0: must satisfy r < r0 < R", "r0 = 2, R = 2"]),
    toml("r0_above_R.toml",             &["barrier.r0: must satisfy r < r0 < R", "r0 = 3, R = 2"]),
    toml("r1_beyond_R.toml",            &["barrier.r1: must satisfy r < r1 < R", "r1 = 4, R = 3.5"]),
    // Capacities and structure.
    toml("too_many_agents.toml",        &["placement.count: at most 1000000 agents", "set by memory) (got 1000002)"]),
    toml("too_many_obstacles.toml",     &["obstacles: at most", "(capacity) (got 65)"]),
    toml("odd_circle_count.toml",       &["placement.count: must be even", "(got 7)"]),
    toml("no_agents.toml",              &["agents: at least one agent is required"]),
    toml("informed_without_leader.toml", &["agents[7].informed: an informed agent needs a [leader]"]),
    toml("link_to_missing_agent.toml",  &["connectivity.links[7]: must join two different agents", "[7, 8]"]),
    // The initial state outside the safe set.
    toml("duplicate_positions.toml",    &["agents[0] and agents[7]: must start inside C_ij", "d = 0,"]),
    toml("too_close.toml",              &["agents[4] and agents[5]: must start inside C_ij", "r = 0.5"]),
    toml("closing_too_fast.toml",       &["agents[5] and agents[6]: must start inside C_ij", "z¹ = -"]),
    toml("agent_on_obstacle.toml",      &["agents[0] and obstacles[2]: must start inside C_ij"]),
    toml("outside_constraint.toml",     &["agents[7]: must start inside its constraint", "c = -1"]),
    toml("link_beyond_R.toml",          &["connectivity link [1, 3]: must start inside the preserved set", "R = 3.5"]),
    // STATE.json against scenarios/swap.toml (8 agents, 3 obstacles, 2-D).
    json("nonexistent.json",            &["cannot read the file", "No such file"]),
    json("state_empty.json",            &["the file is empty"]),
    json("state_malformed.json",        &["EOF while parsing", "line 42"]),
    json("state_nan.json",              &["line 10 column 5", "every number must be finite"]),
    json("state_out_of_range.json",     &["line 2 column 11", "out of range", "every number must be finite"]),
    json("state_not_an_object.json",    &["the top level: must be an object with fields t, agents"]),
    json("state_wrong_shape.json",      &["agents: must be an array of {\"p\": [..], \"q\": [..]} objects"]),
    json("state_wrong_agent_count.json", &["agents: must list the scenario's 8 agents (got 7)"]),
    json("state_wrong_obstacle_count.json", &["obstacles: must list the scenario's 3 obstacles (got 2)"]),
    json("state_wrong_dim.json",        &["agents[2].p: must be an array of 2 finite numbers", "[0.0,1.6,0.0]"]),
    json("state_missing_q.json",        &["agents[5].q: is required"]),
    json("state_unknown_field.json",    &["agents[4].velocity: unknown field, expected one of p, q"]),
    json("state_string_time.json",      &["t: must be a finite number (got \"0\")"]),
    json("state_string_component.json", &["agents[6].p: must be an array of 2 finite numbers", "\"x\""]),
    json("state_duplicate_key.json",    &["duplicate key `t`", "line 3"]),
    json("state_negative_time.json",    &["t: must be ≥ 0", "(got -1)"]),
    json("state_leader_without_leader.json", &["leader: the scenario has no [leader]"]),
    json("state_huge_position.json",    &["agents[2].p: must be an array of 2 finite numbers, each at most 1e6"]),
];

/// A message longer than this is not "one short paragraph".
const MAX_CHARS: usize = 600;
/// Enough for a TOML error's snippet (heading, gutter, line, caret, message).
const MAX_LINES: usize = 6;

fn fixtures() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/bad")
}

/// Runs `world` with `args` inside `dir`, with backtraces enabled so that a
/// panic would show.
fn world_in(dir: &Scratch, args: &[&Path]) -> Output {
    world().args(args).current_dir(&dir.0).env("RUST_BACKTRACE", "1").output().expect("world runs")
}

/// What is wrong with one invocation's outcome, if anything.
fn judge(case: &Case, command: &str, out: &Output) -> Vec<String> {
    let err = String::from_utf8_lossy(&out.stderr);
    let mut wrong = Vec::new();
    let mut need = |ok: bool, what: &str| {
        if !ok {
            wrong.push(format!("{} via `{command}`: {what}\n--- stderr:\n{err}---", case.file));
        }
    };
    need(out.status.code() == Some(2), &format!("exit {:?}, expected 2", out.status.code()));
    need(out.stdout.is_empty(), "wrote to stdout");
    need(err.contains(case.file), "does not name the file");
    for s in case.expect {
        need(err.contains(s), &format!("lacks `{s}`"));
    }
    let lower = err.to_lowercase();
    need(!lower.contains("panicked") && !lower.contains("backtrace"), "panicked or printed a backtrace");
    let lines: Vec<&str> = err.trim_end().lines().collect();
    need(err.chars().count() < MAX_CHARS, &format!("{} chars, at most {MAX_CHARS}", err.chars().count()));
    need(lines.len() <= MAX_LINES && lines.iter().all(|l| !l.trim().is_empty()), "not one short paragraph");
    wrong
}

/// Runs every case fed `via`, each through its commands, and reports all failures at once.
fn check_all(via: Via, dir: &Scratch) {
    let summary = dir.path("summary.json");
    let swap = scenario("swap.toml");
    let mut wrong = Vec::new();
    let mut ran = 0;
    for case in CASES.iter().filter(|c| c.via == via) {
        let f = fixtures().join(case.file);
        let commands: Vec<(&str, Vec<&Path>)> = match via {
            Via::Scenario => vec![
                ("run --in-process", vec!["run".as_ref(), &f, "--in-process".as_ref(), "--summary".as_ref(), &summary]),
                ("check", vec!["check".as_ref(), &f]),
            ],
            Via::State => vec![("eval --state", vec!["eval".as_ref(), &swap, "--state".as_ref(), &f])],
        };
        for (command, args) in commands {
            wrong.extend(judge(case, command, &world_in(dir, &args)));
            ran += 1;
        }
    }
    assert!(!summary.exists(), "a rejected run wrote its summary");
    assert!(wrong.is_empty(), "{} of {ran} invocations failed:\n{}", wrong.len(), wrong.join("\n"));
}

#[test]
fn bad_scenarios_exit_2_with_file_place_and_rule() {
    check_all(Via::Scenario, &Scratch::new("bad-input-scenarios"));
}

#[test]
fn bad_state_files_exit_2_with_file_place_and_rule() {
    check_all(Via::State, &Scratch::new("bad-input-states"));
}

#[test]
fn every_fixture_has_a_row_and_every_row_a_fixture() {
    let rows: Vec<&str> = CASES.iter().map(|c| c.file).collect();
    let mut files: Vec<String> = std::fs::read_dir(fixtures())
        .expect("tests/fixtures/bad")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    files.sort();
    let unlisted: Vec<&String> = files.iter().filter(|f| !rows.contains(&f.as_str())).collect();
    assert!(unlisted.is_empty(), "fixtures without a row in CASES: {unlisted:?}");
    for row in rows {
        let exists = fixtures().join(row).exists();
        assert_eq!(exists, !row.starts_with("nonexistent"), "{row}: only `nonexistent*` rows name missing files");
    }
    let mut seen = std::collections::HashSet::new();
    assert!(CASES.iter().all(|c| seen.insert(c.file)), "a file has two rows");
}

/// Longest any rejected invocation may take: a hang (a FIFO opened, a
/// device read forever, a sleep at 1e-9 Hz) fails the test instead of
/// wedging it.
const TIMEOUT: std::time::Duration = std::time::Duration::from_secs(20);

/// Runs `cmd` (stdin, stdout and stderr as set by the caller), killing it
/// after [`TIMEOUT`]; None if it had to be killed.
fn output_within(mut cmd: std::process::Command) -> Option<Output> {
    use std::process::Stdio;
    let mut child = cmd.stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().expect("spawns");
    if !common::wait_for(TIMEOUT, || child.try_wait().expect("try_wait").is_some()) {
        let _ = child.kill();
        let _ = child.wait();
        return None;
    }
    Some(child.wait_with_output().expect("output"))
}

/// One rejected command line: the arguments (`{dir}` is the scratch
/// directory) and what the message must contain (the file or flag, the rule).
struct Invocation {
    monitor: bool,
    args: &'static [&'static str],
    expect: &'static [&'static str],
}

const fn run_args(args: &'static [&'static str], expect: &'static [&'static str]) -> Invocation {
    Invocation { monitor: false, args, expect }
}

#[rustfmt::skip]
const INVOCATIONS: &[Invocation] = &[
    // Not regular files: each would block in open() or read forever.
    run_args(&["check", "{dir}/fifo.toml"],                 &["{dir}/fifo.toml", "a FIFO", "only a regular file"]),
    run_args(&["check", "/dev/zero"],                       &["/dev/zero", "a character device"]),
    run_args(&["run", "/dev/urandom", "--in-process"],      &["/dev/urandom", "a character device"]),
    run_args(&["check", "/dev/stdin"],                      &["/dev/stdin", "only a regular file"]),
    run_args(&["eval", "{swap}", "--state", "/dev/zero"],   &["state file /dev/zero", "a character device"]),
    run_args(&["check", "{dir}"],                           &["a directory"]),
    run_args(&["check", "{dir}/big.toml"],                  &["big.toml", "larger than 4194304 bytes"]),
    run_args(&["check", "{long}"],                          &["at most 1024"]),
    // Numbers that would not run.
    run_args(&["run", "{swap}", "--mode", "realtime", "--rate-hz", "1e-9"], &["--rate-hz must be in [1, 100000] Hz (got 1e-9)"]),
    run_args(&["run", "{swap}", "--agent-timeout-ms", "0"], &["--agent-timeout-ms must be in [10, 600000] ms (got 0)"]),
    run_args(&["run", "{swap}", "--floor-ticks", "100000000000"], &["--floor-ticks must be at most 10000000"]),
    run_args(&["stress", "{swap}", "--rate-hz", "0.5"],     &["--rate-hz must be in [1, 100000]"]),
    run_args(&["run", "{swap}", "--in-process", "--duration", "1e300"], &["duration/dt must be at most 1e9 ticks"]),
    Invocation { monitor: true, args: &["--wait-s", "1e300"], expect: &["--wait-s must be in [0, 86400] s (got 1e300)"] },
    Invocation { monitor: true, args: &["--summary", "/dev/null/no/s.json"], expect: &["--summary", "cannot be written"] },
    Invocation { monitor: true, args: &["--record", "{dir}"], expect: &["--record", "is a directory"] },
    // A 100 000-character value: the message is cut, not echoed whole.
    run_args(&["run", "{swap}", "--inject", "{huge}"],     &["--inject", "expected AGENT:FAULT@TICK", "…"]),
    // Outputs that cannot be written: refused before the run.
    run_args(&["run", "{swap}", "--summary", "/dev/null/no/s.json"], &["--summary", "/dev/null/no/s.json", "cannot be written"]),
    run_args(&["run", "{swap}", "--in-process", "--record", "/dev/null/no/r.csv"], &["--record", "r.csv", "cannot be written"]),
    run_args(&["run", "{swap}", "--in-process", "--summary", "{dir}"], &["--summary", "is a directory"]),
];

/// The scratch files the invocations name: a FIFO, a 5 MB scenario, and a
/// scenario whose absolute path is over 1024 bytes.
fn inputs(dir: &Scratch) -> String {
    let fifo = dir.path("fifo.toml");
    let made = std::process::Command::new("mkfifo").arg(&fifo).status().expect("mkfifo runs");
    assert!(made.success(), "mkfifo {}", fifo.display());
    std::fs::write(dir.path("big.toml"), vec![b'#'; 5 << 20]).expect("big file");
    let mut long = dir.0.clone();
    for k in 0..6 {
        long.push(format!("{k}{}", "d".repeat(200)));
    }
    std::fs::create_dir_all(&long).expect("long path");
    long.push("swap.toml");
    std::fs::copy(scenario("swap.toml"), &long).expect("copy");
    long.to_string_lossy().into_owned()
}

#[test]
fn bad_command_lines_and_special_files_exit_2_at_once() {
    let dir = Scratch::new("bad-input-invocations");
    let long = inputs(&dir);
    let swap = scenario("swap.toml").to_string_lossy().into_owned();
    let d = dir.0.to_string_lossy().into_owned();
    let huge = "x".repeat(100_000);
    let fill =
        |s: &str| s.replace("{dir}", &d).replace("{swap}", &swap).replace("{long}", &long).replace("{huge}", &huge);
    let mut wrong = Vec::new();
    for inv in INVOCATIONS {
        let mut cmd = if inv.monitor { common::monitor() } else { world() };
        cmd.args(inv.args.iter().map(|a| fill(a))).current_dir(&dir.0).env("RUST_BACKTRACE", "1");
        let shown = inv.args.join(" ");
        let Some(out) = output_within(cmd) else {
            wrong.push(format!("`{shown}`: still running after {TIMEOUT:?} (a hang)"));
            continue;
        };
        let err = String::from_utf8_lossy(&out.stderr);
        let lines = err.trim_end().lines().count();
        let mut need = |ok: bool, what: String| {
            if !ok {
                wrong.push(format!("`{shown}`: {what}\n--- stderr:\n{err}---"));
            }
        };
        need(out.status.code() == Some(2), format!("exit {:?}, expected 2", out.status.code()));
        need(out.stdout.is_empty(), "wrote to stdout".into());
        for s in inv.expect {
            need(err.contains(&fill(s)), format!("lacks `{}`", fill(s)));
        }
        need(!err.to_lowercase().contains("panicked"), "panicked".into());
        need(
            lines <= MAX_LINES && err.chars().count() < 4 * MAX_CHARS,
            format!("{lines} lines: not one short paragraph"),
        );
    }
    let left: Vec<_> = ["s.json", "r.csv", "r.csv.meta.json"].iter().filter(|f| dir.path(f).exists()).collect();
    assert!(left.is_empty(), "files written by rejected runs: {left:?}");
    assert!(wrong.is_empty(), "{} of {} invocations failed:\n{}", wrong.len(), INVOCATIONS.len(), wrong.join("\n"));
}

#[test]
fn a_closed_or_full_stdout_is_one_line_not_a_panic() {
    use std::process::Stdio;
    let dir = Scratch::new("bad-input-stdout");
    let swap = scenario("swap.toml");
    let full = || std::fs::OpenOptions::new().write(true).open("/dev/full").expect("/dev/full");
    // The summary file is written first; only the (absent) stdout part fails.
    let sum = dir.path("s.json");
    let state = dir.path("state.json");
    let agents: Vec<String> = (0..8)
        .map(|k| {
            let a = f64::from(k) * std::f64::consts::FRAC_PI_4;
            format!(r#"{{"p": [{}, {}], "q": [0, 0]}}"#, 1.6 * a.cos(), 1.6 * a.sin())
        })
        .collect();
    std::fs::write(&state, format!(r#"{{"t": 0, "agents": [{}]}}"#, agents.join(", "))).expect("state");
    let cases: Vec<(&str, Vec<&std::ffi::OsStr>)> = vec![
        ("check --json", vec!["check".as_ref(), swap.as_os_str(), "--json".as_ref()]),
        ("eval", vec!["eval".as_ref(), swap.as_os_str(), "--state".as_ref(), state.as_os_str()]),
        (
            "run --in-process",
            vec!["run".as_ref(), swap.as_os_str(), "--in-process".as_ref(), "--duration".as_ref(), "0.1".as_ref()],
        ),
    ];
    for (what, args) in cases {
        let mut cmd = world();
        cmd.args(&args).env("RUST_BACKTRACE", "1");
        let child = cmd.stdout(Stdio::from(full())).stderr(Stdio::piped()).spawn().expect("spawns");
        let out = child.wait_with_output().expect("ends");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{what}: {err}");
        assert!(err.contains("stdout is closed or full") && !err.contains("panicked"), "{what}: {err}");
    }
    // `| head` that has already left: the pipe's read end is closed.
    let (reader, writer) = std::io::pipe().expect("pipe");
    drop(reader);
    let out = world()
        .args(["check".as_ref(), swap.as_os_str(), "--json".as_ref()])
        .stdout(writer)
        .env("RUST_BACKTRACE", "1")
        .output()
        .expect("runs");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("stdout is closed or full (Broken pipe") && !err.contains("panicked"), "{err}");
    let out = world()
        .args(["run".as_ref(), swap.as_os_str(), "--in-process".as_ref(), "--duration".as_ref(), "0.1".as_ref()])
        .arg("--summary")
        .arg(&sum)
        .stdout(Stdio::from(full()))
        .output()
        .expect("runs");
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(std::fs::read_to_string(&sum).is_ok_and(|t| t.contains("\"verdict\"")), "the summary file was written");
}
