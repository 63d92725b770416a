//! Hostile recordings: a real recording (CSV with its sidecar, and MCAP) is
//! corrupted the ways an adversary found (docs/runtime.md §12, "Reading a
//! recording"), and `monitor plot` and `monitor view` must refuse each copy
//! with exit 2 naming the field, promptly: no panic (101), no abort (134), no
//! hang and no page served.

mod common;

use std::fs::File;
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use common::{Killed, Scratch, monitor, scenario, wait_for, world};
use serde_json::Value;

/// Longest a refusal may take [s]: far beyond a refusal (milliseconds), short
/// of the old code's hang (over 300 s).
const LIMIT: Duration = Duration::from_secs(60);

/// The address space a child may map [bytes] (2 GiB): the old code's huge
/// allocations fail fast (exit 134) instead of exhausting the machine.
const MEMORY_LIMIT: libc::rlim_t = 2 << 30;

/// How a bounded run of `monitor` ended.
#[derive(Debug)]
enum Ended {
    /// It exited with this code (None: killed by a signal).
    Exited(Option<i32>, String),
    /// `monitor view` started serving the page (killed then).
    Served(String),
    /// Still running after [`LIMIT`] (killed then).
    Hung(String),
}

/// Runs `cmd` with its memory limited and stderr in `err`, for at most [`LIMIT`].
fn bounded(mut cmd: Command, err: &Path) -> Ended {
    let file = File::create(err).expect("stderr file");
    cmd.stdout(Stdio::null()).stderr(file);
    // SAFETY: only setrlimit(2), async-signal-safe, between fork and exec.
    unsafe {
        cmd.pre_exec(|| {
            let limit = libc::rlimit { rlim_cur: MEMORY_LIMIT, rlim_max: MEMORY_LIMIT };
            libc::setrlimit(libc::RLIMIT_AS, &limit);
            Ok(())
        });
    }
    let mut child = Killed(cmd.spawn().expect("monitor starts"));
    let text = || std::fs::read_to_string(err).unwrap_or_default();
    let mut status = None;
    let ended = wait_for(LIMIT, || {
        status = child.0.try_wait().expect("wait");
        status.is_some() || text().contains("at http://")
    });
    match status {
        Some(s) => Ended::Exited(s.code(), text()),
        None if ended => Ended::Served(text()),
        None => Ended::Hung(text()),
    }
}

impl Ended {
    /// In brief: the exit code or what happened, and the first line of stderr.
    fn brief(&self) -> String {
        let (what, err) = match self {
            Ended::Exited(code, e) => (format!("exit {code:?}"), e),
            Ended::Served(e) => ("served the page".into(), e),
            Ended::Hung(e) => (format!("still running after {} s", LIMIT.as_secs()), e),
        };
        let first = err.lines().find(|l| !l.trim().is_empty()).unwrap_or_default();
        format!("{what}: {first}")
    }
}

/// `monitor plot RECORDING` and `monitor view RECORDING` must each exit 2
/// with `field` in the message; pushes onto `failures` each that does not.
fn refused(dir: &Scratch, recording: &Path, field: &str, failures: &mut Vec<String>) {
    let mut plot = monitor();
    plot.arg("plot").arg(recording).arg("--out").arg(dir.path("figures"));
    let mut view = monitor();
    view.arg("view").arg(recording).args(["--web", "127.0.0.1:0"]);
    for (what, cmd) in [("plot", plot), ("view", view)] {
        let start = Instant::now();
        let ended = bounded(cmd, &dir.path("stderr.txt"));
        match &ended {
            Ended::Exited(Some(2), e) if e.contains(field) => {}
            _ => failures.push(format!(
                "monitor {what} {}: expected exit 2 naming {field:?}, got {} ({:.1} s)",
                recording.file_name().unwrap_or_default().to_string_lossy(),
                ended.brief(),
                start.elapsed().as_secs_f64()
            )),
        }
    }
}

/// Fails the test with every failure, one a line.
fn none(failures: &[String]) {
    assert!(failures.is_empty(), "{} failures:\n{}", failures.len(), failures.join("\n"));
}

/// A real 0.5 s swap recording at `path` (CSV and sidecar, or MCAP).
fn record(path: &Path) {
    let out = world()
        .arg("run")
        .arg(scenario("swap.toml"))
        .args(["--in-process", "--duration", "0.5", "--record"])
        .arg(path)
        .output()
        .expect("world runs");
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
}

fn sidecar(csv: &Path) -> PathBuf {
    PathBuf::from(format!("{}.meta.json", csv.display()))
}

/// A copy of the CSV recording `csv` as `name`, its sidecar edited by
/// `meta` and its data lines (header excluded) by `line`.
fn csv_copy(csv: &Path, name: &str, meta: impl Fn(&mut Value), line: impl Fn(&str) -> String) -> PathBuf {
    let to = csv.with_file_name(name);
    let text = std::fs::read_to_string(csv).expect("the CSV");
    let mut lines = text.lines();
    let mut out = format!("{}\n", lines.next().expect("a header"));
    for l in lines {
        out.push_str(&line(l));
        out.push('\n');
    }
    std::fs::write(&to, out).expect("write the CSV copy");
    let mut v: Value = serde_json::from_str(&std::fs::read_to_string(sidecar(csv)).expect("sidecar")).expect("json");
    meta(&mut v);
    std::fs::write(sidecar(&to), v.to_string()).expect("write the sidecar copy");
    to
}

/// `line` with its `px` and `py` fields (4th and 5th) set to 1e308.
fn far_away(line: &str) -> String {
    let mut f: Vec<&str> = line.split(',').collect();
    if f[2] != "-1" {
        (f[3], f[4]) = ("1e308", "1e308");
    }
    f.join(",")
}

/// A copy of the MCAP recording `mcap` whose `safeswarm` metadata says
/// `n_agents`: the JSON is rewritten compact and padded with spaces to its
/// old length, so every record keeps its length and offset.
fn mcap_copy(mcap: &Path, name: &str, n_agents: u64) -> PathBuf {
    let mut bytes = std::fs::read(mcap).expect("the MCAP");
    let key = b"\x04\x00\x00\x00meta";
    let at = bytes.windows(key.len()).position(|w| w == key).expect("the metadata record") + key.len();
    let len = u32::from_le_bytes(bytes[at..at + 4].try_into().expect("4 bytes")) as usize;
    let json = &mut bytes[at + 4..at + 4 + len];
    let mut v: Value = serde_json::from_slice(json).expect("the metadata JSON");
    v["n_agents"] = n_agents.into();
    let text = format!("{:len$}", v.to_string());
    assert_eq!(text.len(), len, "the compact JSON fits");
    json.copy_from_slice(text.as_bytes());
    let to = mcap.with_file_name(name);
    std::fs::write(&to, bytes).expect("write the MCAP copy");
    to
}

#[test]
fn an_untouched_recording_plots() {
    let dir = Scratch::new("hostile-good");
    let csv = dir.path("x.csv");
    record(&csv);
    let ended = bounded(
        {
            let mut c = monitor();
            c.arg("plot").arg(&csv).arg("--out").arg(dir.path("figures"));
            c
        },
        &dir.path("stderr.txt"),
    );
    assert!(matches!(ended, Ended::Exited(Some(0), _)), "{ended:?}");
}

#[test]
fn a_sidecar_s_n_agents_beyond_the_capacity_or_the_file_is_refused() {
    let dir = Scratch::new("hostile-n");
    let csv = dir.path("x.csv");
    record(&csv);
    let mut failures = Vec::new();
    for (name, n) in [("huge.csv", 1u64 << 61), ("many.csv", 10_000_000)] {
        let copy = csv_copy(&csv, name, |v| v["n_agents"] = n.into(), str::to_owned);
        refused(&dir, &copy, &format!("n_agents {n} exceeds the capacity 1000000"), &mut failures);
    }
    // Within the capacity (an in-process run records that many), beyond the file.
    let copy = csv_copy(&csv, "within.csv", |v| v["n_agents"] = 100_000.into(), str::to_owned);
    refused(&dir, &copy, "n_agents 100000 is more than", &mut failures);
    // 1e7 agents on 48 data lines: beyond the capacity, and beyond the file.
    let short = |name: &str, n: u64| {
        let text = std::fs::read_to_string(&csv).expect("the CSV");
        let head: String = text.lines().take(49).map(|l| format!("{l}\n")).collect();
        let to = dir.path(name);
        std::fs::write(&to, head).expect("write");
        let mut v: Value =
            serde_json::from_str(&std::fs::read_to_string(sidecar(&csv)).expect("sidecar")).expect("json");
        v["n_agents"] = n.into();
        std::fs::write(sidecar(&to), v.to_string()).expect("write");
        to
    };
    refused(&dir, &short("short.csv", 10_000_000), "n_agents 10000000 exceeds the capacity 1000000", &mut failures);
    refused(&dir, &short("fewer.csv", 1000), "n_agents 1000 is more than", &mut failures);
    none(&failures);
}

#[test]
fn radii_and_positions_beyond_the_plot_bound_are_refused() {
    let dir = Scratch::new("hostile-far");
    let csv = dir.path("x.csv");
    record(&csv);
    let radii = |v: &mut Value| {
        v["r"] = 1e308.into();
        v["R"] = 1e308.into();
    };
    let mut failures = Vec::new();
    refused(&dir, &csv_copy(&csv, "radii.csv", radii, str::to_owned), "r must be", &mut failures);
    refused(&dir, &csv_copy(&csv, "far.csv", |_| {}, far_away), "far.csv:2: column 4 (`px`)", &mut failures);
    none(&failures);
}

#[test]
fn an_mcap_s_n_agents_beyond_the_capacity_is_refused() {
    let dir = Scratch::new("hostile-mcap");
    let mcap = dir.path("x.mcap");
    record(&mcap);
    let mut failures = Vec::new();
    for n in [1u64 << 61, 1_000_001, 10_000_000] {
        let copy = mcap_copy(&mcap, "huge.mcap", n);
        refused(&dir, &copy, &format!("n_agents {n} exceeds the capacity 1000000"), &mut failures);
    }
    let within = mcap_copy(&mcap, "within.mcap", 100_000);
    refused(&dir, &within, "n_agents 100000 is more than", &mut failures);
    none(&failures);
}
