//! End-to-end: `world falsify` (docs/falsify.md) as real processes. Paper
//! mode on a small fixed budget finds an unsafe run (exit 3) and writes a
//! counterexample whose printed command, run as a second process, exits 3
//! too; the JSON report has its keys and is the same whatever the thread
//! count; bad input (a SPEC, a mode, a missing file) exits 2 naming the
//! flag. Every process is bounded in time; the scratch folders are removed.

mod common;

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Duration;

use common::{Killed, Scratch, wait_for, world};
use serde_json::Value;

/// The longest any one process here may take (a campaign takes about a second).
const BOUND: Duration = Duration::from_secs(60);

/// The small campaign of the brief: paper mode is unsafe in it.
const SMALL: [&str; 9] = ["falsify", "--runs", "6", "--seed", "11", "--duration", "3", "--safety", "paper"];

/// Runs `cmd` to its end within [`BOUND`] (killed beyond it), its output
/// in files of `dir`; (exit code, stdout, stderr).
fn run(dir: &Scratch, name: &str, cmd: &mut Command) -> (i32, String, String) {
    let (out, err) = (dir.path(&format!("{name}.out")), dir.path(&format!("{name}.err")));
    let file = |p: &Path| std::fs::File::create(p).expect("output file");
    let child = cmd.stdin(Stdio::null()).stdout(file(&out)).stderr(file(&err)).spawn().expect("world starts");
    let mut child = Killed(child);
    let mut status = None;
    let ended = wait_for(BOUND, || {
        status = child.0.try_wait().ok().flatten();
        status.is_some()
    });
    assert!(ended, "{name}: still running after {BOUND:?}");
    let read = |p: &Path| std::fs::read_to_string(p).unwrap_or_default();
    (status.and_then(|s| s.code()).unwrap_or(-1), read(&out), read(&err))
}

fn json(text: &str) -> Value {
    serde_json::from_str(text).unwrap_or_else(|e| panic!("not JSON ({e}): {text}"))
}

#[test]
fn paper_mode_is_falsified_and_the_counterexample_command_reproduces_it() {
    let dir = Scratch::new("falsify-paper");
    let out = dir.path("cases");
    let (code, stdout, stderr) = run(&dir, "campaign", world().args(SMALL).arg("--out").arg(&out));
    assert_eq!(code, 3, "paper mode is unsafe in some run: {stdout}\n{stderr}");
    assert!(stdout.contains("counterexamples (shrunk; each command exits 3):"), "{stdout}");
    let command =
        stdout.lines().map(str::trim).find(|l| l.starts_with("world falsify --reproduce")).expect("a command");
    let words: Vec<&str> = command.split_whitespace().collect();
    assert!(words.iter().any(|w| w.ends_with("case-001.toml")), "{command}");
    let file = words[3];
    assert!(std::fs::read_to_string(file).is_ok_and(|t| t.starts_with("# world falsify counterexample")));
    let (again, text, err) = run(&dir, "reproduce", world().args(&words[1..]));
    assert_eq!(again, 3, "{command}: {text}\n{err}");
    assert!(text.contains("UNSAFE: "), "{text}");
}

/// A campaign where every case has silences: its counterexample is
/// confirmed, its command carries the silence and exits 3, and the same
/// shrunk file without the silence is safe (exit 0): the silence is what
/// breaks it, and `--reproduce` reproduces it.
#[test]
fn a_silent_counterexample_reproduces_only_with_its_silence() {
    let dir = Scratch::new("falsify-silent");
    let out = dir.path("cases");
    let args = ["falsify", "--runs", "4", "--seed", "11", "--duration", "3", "--safety", "paper", "--json"];
    let (code, stdout, stderr) =
        run(&dir, "campaign", world().args(args).args(["--silence-ms", "100", "--out"]).arg(&out));
    assert_eq!(code, 3, "{stderr}");
    let report = json(&stdout);
    let first = &report["counterexamples"][0];
    assert_eq!((first["silence_ms"].as_f64(), first["confirmed"].as_bool()), (Some(100.0), Some(true)), "{first}");
    let command = first["command"].as_str().expect("a command");
    assert!(command.contains(" --silence-ms 100 "), "{command}");
    let words: Vec<&str> = command.split_whitespace().collect();
    let (again, text, err) = run(&dir, "silent", world().args(&words[1..]));
    assert_eq!(again, 3, "{command}: {text}\n{err}");
    let quiet_command = command.replace("--silence-ms 100", "--silence-ms 0");
    let quiet: Vec<&str> = quiet_command.split_whitespace().collect();
    let (code, text, err) = run(&dir, "quiet", world().args(&quiet[1..]));
    assert_eq!(code, 0, "the same file without silences is safe: {text}\n{err}");
}

#[test]
fn the_json_report_has_its_keys_and_does_not_depend_on_the_thread_count() {
    let dir = Scratch::new("falsify-json");
    let report = |threads: &str| {
        let out = dir.path(&format!("cases-{threads}"));
        let args = ["--json", "--threads", threads];
        let (code, stdout, stderr) = run(&dir, threads, world().args(SMALL).args(args).arg("--out").arg(&out));
        assert_eq!(code, 3, "{stderr}");
        let mut v = json(&stdout.replace(&out.display().to_string(), "DIR"));
        v["wall_time_s"] = Value::Null;
        v
    };
    let one = report("1");
    let keys = ["runs", "unsafe", "missed_goals", "nominal_kinds", "delays_ms", "silences_ms", "counterexamples"];
    for key in keys.into_iter().chain(["per_mode", "per_mode_silence", "seed"]) {
        assert!(!one[key].is_null(), "{key} missing in {one}");
    }
    assert_eq!((one["runs"].as_u64(), one["seed"].as_u64()), (Some(6), Some(11)));
    assert!(one["unsafe"].as_u64().is_some_and(|u| u > 0));
    let first = &one["counterexamples"][0];
    for key in ["file", "command", "mode", "nominal", "delay_ms", "silence_ms", "first_violation"] {
        assert!(!first[key].is_null(), "{key} missing in {first}");
    }
    assert_eq!(first["mode"], "paper");
    assert!(one["per_mode"]["paper"]["0"]["runs"].as_u64().is_some(), "mode → delay → counts");
    // Six cases over four delays: the first four without silences, the
    // last two with silences of up to 100 ms (the defaults).
    let silences = &one["per_mode_silence"]["paper"];
    assert_eq!((silences["0"]["runs"].as_u64(), silences["100"]["runs"].as_u64()), (Some(4), Some(2)), "{silences}");
    let silence_of = |k: usize| one["cases"][k]["silence_ms"].as_f64();
    assert_eq!((silence_of(3), silence_of(4)), (Some(0.0), Some(100.0)));
    assert_eq!(one, report("2"), "the same campaign with two threads");
}

#[test]
fn bad_input_exits_2_naming_the_flag() {
    let dir = Scratch::new("falsify-bad");
    let missing = dir.path("missing.toml");
    let m = missing.to_str().expect("UTF-8");
    let table: [(&[&str], &str); 9] = [
        (&["falsify", "--reproduce", m, "--nominal", "chase:speed=3"], "--nominal `chase:speed=3`"),
        (&["falsify", "--reproduce", m, "--nominal", "sprint"], "is not an adversary kind"),
        (&["falsify", "--runs", "1", "--safety", "paper,careful"], "--safety: "),
        (&["falsify", "--reproduce", m], "--reproduce: "),
        (&["falsify", "--runs", "1", "--delay-ms", "0,-5"], "--delay-ms: "),
        (&["falsify", "--runs", "1", "--silence-ms", "100,20000"], "--silence-ms: every silence must be"),
        (&["falsify", "--runs", "1", "--silence-ms", "-1"], "--silence-ms: every silence must be"),
        (
            &["falsify", "--runs", "1", "--silence-ms", "0.4"],
            "--silence-ms: a nonzero value must be at least half a tick",
        ),
        (&["falsify", "--reproduce", m, "--silence-ms", "0,100"], "--silence-ms: --reproduce runs one case"),
    ];
    for (k, (args, says)) in table.iter().enumerate() {
        let (code, _, stderr) = run(&dir, &format!("bad-{k}"), world().args(*args));
        assert_eq!(code, 2, "{args:?}: {stderr}");
        assert!(stderr.contains(says), "{args:?}: {stderr}");
    }
}

/// The same kind of budget in the guarded mode, the default (docs/design.md
/// §21): no run is unsafe at any delay or silence, exit 0, and the JSON
/// says so; paper mode on the same cases is unsafe (the campaign can fail).
#[test]
fn the_guarded_mode_survives_a_campaign_that_breaks_the_papers() {
    let dir = Scratch::new("falsify-guarded");
    let out = dir.path("out");
    let args = [
        "falsify",
        "--runs",
        "12",
        "--seed",
        "11",
        "--duration",
        "3",
        "--json",
        "--out",
        out.to_str().unwrap_or_default(),
    ];
    let (code, stdout, err) = run(&dir, "guarded", world().args(args).args(["--safety", "guarded"]));
    assert_eq!(code, 0, "{err}\n{stdout}");
    let report = json(&stdout);
    assert_eq!(report["unsafe"], 0, "{report}");
    assert_eq!(report["runs"], 12, "{report}");
    assert_eq!(report["per_mode_silence"]["guarded"]["100"]["runs"], 4, "cases 4–7 have silences: {report}");
    assert!(report["counterexamples"].as_array().is_some_and(Vec::is_empty), "{report}");
    let (code, stdout, err) = run(&dir, "paper", world().args(args).args(["--safety", "paper"]));
    assert_eq!(code, 3, "{err}");
    assert!(json(&stdout)["unsafe"].as_u64().is_some_and(|u| u > 0), "{stdout}");
}
