//! `world replay` (docs/runtime.md §23): a lockstep recording replays
//! identical; the same recording with one gain of its embedded scenario
//! edited replays to its first differing tick; a real-time recording's
//! commands are applied again and its states follow from them (and an
//! edited command is caught); bad input is exit 2 naming the file.

mod common;

use std::collections::BTreeMap;
use std::path::Path;
use std::process::Output;

use common::{Scratch, assert_clean, monitor, run_name, scenario, world};

/// The recording's metadata record of what made it.
const RUN_RECORD: &str = "safeswarm.run";

/// `world run swap.toml` of 0.3 s recorded into `file` (`extra`: more flags).
fn record(test: &str, file: &Path, extra: &[&str]) {
    let run = run_name(test);
    let in_process = extra.contains(&"--in-process");
    let named: &[&str] = if in_process { &[] } else { &["--run-name", &run] };
    let o = world()
        .arg("run")
        .arg(scenario("swap.toml"))
        .args(["--duration", "0.3"])
        .args(named)
        .arg("--summary")
        .arg(file.with_extension("json"))
        .arg("--record")
        .arg(file)
        .args(extra)
        .output()
        .expect("world runs");
    assert_eq!(o.status.code(), Some(0), "world run: {}", String::from_utf8_lossy(&o.stderr));
    if !in_process {
        assert_clean(&run);
    }
}

fn replay(file: &Path, extra: &[&str]) -> (i32, String, String) {
    let o: Output = world().arg("replay").arg(file).args(extra).output().expect("world replay runs");
    let text = |b: &[u8]| String::from_utf8_lossy(b).into_owned();
    (o.status.code().unwrap_or(-1), text(&o.stdout), text(&o.stderr))
}

/// Writes a copy of the MCAP `from` to `to`: every message (its data through
/// `message(topic, data)`), then every metadata record but the summary
/// section's indexes (each through `meta(name, keys)`; `None` drops it).
fn rewrite(
    from: &Path,
    to: &Path,
    mut message: impl FnMut(&str, &[u8]) -> Vec<u8>,
    mut meta: impl FnMut(&str, BTreeMap<String, String>) -> Option<BTreeMap<String, String>>,
) {
    let bytes = std::fs::read(from).expect("the recording");
    let mut w =
        mcap::Writer::new(std::io::BufWriter::new(std::fs::File::create(to).expect("the copy"))).expect("writer");
    for m in mcap::MessageStream::new(&bytes).expect("an MCAP") {
        let m = m.expect("a message");
        let data = message(&m.channel.topic, &m.data);
        w.write(&mcap::Message { data: data.into(), ..m }).expect("writes");
    }
    for r in mcap::read::LinearReader::new(&bytes).expect("an MCAP") {
        if let mcap::records::Record::Metadata(m) = r.expect("a record")
            && let Some(keys) = meta(&m.name, m.metadata)
        {
            w.write_metadata(&mcap::records::Metadata { name: m.name, metadata: keys }).expect("writes");
        }
    }
    w.finish().expect("finishes");
}

/// The copy with the run record's key `key` replaced by `edit(value)`.
fn edit_run(from: &Path, to: &Path, key: &str, edit: impl Fn(&str) -> String) {
    rewrite(
        from,
        to,
        |_, d| d.to_vec(),
        |name, mut keys| {
            if name == RUN_RECORD {
                let v = edit(keys.get(key).expect("the key"));
                keys.insert(key.to_owned(), v);
            }
            Some(keys)
        },
    );
}

#[test]
fn a_lockstep_recording_replays_identical_and_an_edited_gain_differs() {
    let dir = Scratch::new("replay-lockstep");
    let rec = dir.path("swap.mcap");
    record("rpls", &rec, &[]);
    let (code, out, err) = replay(&rec, &[]);
    assert_eq!(code, 0, "identical: {out}{err}");
    assert!(out.contains("ran the embedded scenario again") && out.contains("identical: 301 ticks"), "{out}");
    // A copy made by the rewriter, unedited, is still identical: what
    // differs below is the gain, not the copy.
    let same = dir.path("same.mcap");
    edit_run(&rec, &same, "scenario", str::to_owned);
    let (code, out, _) = replay(&same, &[]);
    assert_eq!(code, 0, "the unedited copy: {out}");
    // The swap nominal's k1 = 1.0 (43) made 1.5 in the embedded scenario.
    let edited = dir.path("edited.mcap");
    edit_run(&rec, &edited, "scenario", |text| {
        assert!(text.contains("k1 = 1.0"), "the embedded swap.toml names k1");
        text.replace("k1 = 1.0", "k1 = 1.5")
    });
    let (code, out, err) = replay(&edited, &[]);
    println!("{out}");
    assert_eq!(code, 3, "an edited gain differs: {out}{err}");
    assert!(out.contains("it was edited"), "the hash note: {out}");
    assert!(out.contains("differ: first at tick 0: agent 0's u (/agents)"), "the first tick, agent and field: {out}");
    assert!(out.contains("recorded ") && out.contains(", replayed "), "both values: {out}");
    // --until stops the comparison early: still identical, fewer ticks.
    let (code, out, _) = replay(&rec, &["--until", "100"]);
    assert_eq!(code, 0, "{out}");
    assert!(out.contains("identical: 101 ticks"), "{out}");
}

#[test]
fn a_realtime_recording_replays_its_commands_and_an_edited_command_is_caught() {
    let dir = Scratch::new("replay-realtime");
    let rec = dir.path("rt.mcap");
    record("rprt", &rec, &["--mode", "realtime"]);
    let (code, out, err) = replay(&rec, &[]);
    assert_eq!(code, 0, "the recorded states follow from the recorded commands: {out}{err}");
    assert!(out.contains("applied the recorded commands"), "{out}");
    assert!(out.contains("re-verified: 301 ticks, 0 safety / 0 certificate violations"), "{out}");
    assert!(out.contains("identical: 301 ticks"), "{out}");
    // A writer killed mid-chunk: the file cut at 70 % replays up to its
    // last complete tick, identical.
    let bytes = std::fs::read(&rec).expect("the recording");
    let cut = dir.path("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() * 7 / 10]).expect("writes");
    let (code, out, err) = replay(&cut, &[]);
    assert_eq!(code, 0, "a cut recording: {out}{err}");
    assert!(out.contains("ends in an incomplete record") && out.contains("identical: "), "{out}");
    // Agent 2's recorded u at tick 50 pushed: the recorded figures of that
    // tick (‖δ‖ = ‖u − û‖) and the states after it no longer follow.
    let pushed = dir.path("pushed.mcap");
    rewrite(
        &rec,
        &pushed,
        |topic, data| {
            let mut v: serde_json::Value = serde_json::from_slice(data).expect("JSON");
            if topic == "/agents" && v["tick"] == 50 && v["agent"] == 2 {
                v["u"][0] = serde_json::json!(v["u"][0].as_f64().expect("u") + 1.0);
            }
            serde_json::to_vec(&v).expect("JSON")
        },
        |_, keys| Some(keys),
    );
    let (code, out, err) = replay(&pushed, &[]);
    println!("{out}");
    assert_eq!(code, 3, "an edited command: {out}{err}");
    assert!(out.contains("differ: first at tick 50: agent 2's "), "{out}");
}

#[test]
fn bad_input_is_exit_2_naming_the_file_and_the_versions() {
    let dir = Scratch::new("replay-bad");
    let csv = dir.path("swap.csv");
    record("rpbd", &csv, &["--in-process"]);
    let (code, _, err) = replay(&csv, &[]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("swap.csv: not an MCAP file"), "{err}");
    let garbage = dir.path("garbage.mcap");
    std::fs::write(&garbage, b"\x89MCAP0\r\n and then nothing an MCAP holds").expect("writes");
    let (code, _, err) = replay(&garbage, &[]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("garbage.mcap: "), "{err}");
    // A recording of format 1 (no run record) and one that says format 1.
    let rec = dir.path("swap.mcap");
    record("rpbm", &rec, &["--in-process"]);
    let old = dir.path("old.mcap");
    rewrite(&rec, &old, |_, d| d.to_vec(), |name, keys| (name != RUN_RECORD).then_some(keys));
    let (code, _, err) = replay(&old, &[]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("old.mcap: ") && err.contains("format 1") && err.contains("format 2"), "{err}");
    let older = dir.path("older.mcap");
    edit_run(&rec, &older, "format_version", |_| "1".into());
    let (code, _, err) = replay(&older, &[]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("older.mcap: the recording is of recording format 1") && err.contains("reads format 2"),
        "{err}"
    );
    // `monitor plot` reads the new recordings and those of format 1, and
    // refuses a format it does not know, naming both versions.
    for (file, code) in [(&rec, 0), (&old, 0)] {
        let o = monitor().arg("plot").arg(file).arg("--out").arg(dir.path("fig")).output().expect("monitor runs");
        assert_eq!(o.status.code(), Some(code), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let newer = dir.path("newer.mcap");
    edit_run(&rec, &newer, "format_version", |_| "3".into());
    let o = monitor().arg("plot").arg(&newer).arg("--out").arg(dir.path("fig")).output().expect("monitor runs");
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("newer.mcap") && err.contains("format \"3\"") && err.contains("formats 1 to 2"), "{err}");
    let missing = dir.path("missing.mcap");
    let (code, _, err) = replay(&missing, &[]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("missing.mcap"), "{err}");
}
