//! End-to-end: the agent capacity is memory in process and the wire's
//! 1024 only over the wire (scenario/src/capacity.rs). A run of 2000 agents
//! runs in process, the same run with one process per agent is refused
//! before any process or shared memory exists (exit 2, the field, the
//! count, the limit, and that `--in-process` has none), and a count beyond
//! the in-process limit is refused on load, not run out of memory. The
//! in-process run's recording plots (`monitor plot`'s bound is any run's).

mod common;

use std::path::{Path, PathBuf};
use std::process::Stdio;
use std::time::Duration;

use common::{
    Killed, Scratch, code_json_stderr, leftovers, monitor, processes_of, run_name, scenario, wait_for, world,
};

/// How long a command that must be refused at once may take [s] (it only
/// reads the scenario; 2000 agents placed and checked), and a plot of two
/// ticks of 20 000 agents.
const REFUSAL_WAIT: Duration = Duration::from_secs(60);

/// Agents in these runs: more than the wire's 1024.
const AGENTS: &str = "2000";

/// The stress ring as a file of 2000 agents (placement.count), on a circle
/// wide enough for the ring's spacing (2π·400 m / 2000 = 1.26 m > r0).
fn ring_file(dir: &Scratch) -> PathBuf {
    let text = std::fs::read_to_string(scenario("stress.toml")).expect("stress.toml");
    let text = text.replace("count = 8", &format!("count = {AGENTS}")).replace("radius = 1.6", "radius = 400.0");
    assert!(text.contains(&format!("count = {AGENTS}")), "stress.toml's placement changed");
    let path = dir.path("ring2000.toml");
    std::fs::write(&path, text).expect("scenario written");
    path
}

/// `world ARGS…` that must end by itself within [`REFUSAL_WAIT`] (killed,
/// with whatever it started, if not): exit code and stderr.
fn refused(args: &[&str], run: &str) -> (Option<i32>, String) {
    let child = world().args(args).stdout(Stdio::null()).stderr(Stdio::piped()).spawn().expect("world starts");
    let mut child = Killed(child);
    let ended = wait_for(REFUSAL_WAIT, || child.0.try_wait().ok().flatten().is_some());
    let code = if ended { child.0.wait().ok().and_then(|s| s.code()) } else { None };
    let mut err = String::new();
    if let Some(mut e) = child.0.stderr.take() {
        std::io::Read::read_to_string(&mut e, &mut err).ok();
    }
    drop(child);
    assert!(processes_of(run).is_empty(), "the refused run `{run}` left processes");
    assert!(leftovers(run).is_empty(), "the refused run `{run}` left files: {:?}", leftovers(run));
    (code, err)
}

fn path_str(p: &Path) -> &str {
    p.to_str().unwrap_or_default()
}

#[test]
fn more_agents_than_the_wire_carries_run_in_process() {
    let dir = Scratch::new("scale-in-process");
    let ring = ring_file(&dir);
    let stress = scenario("stress.toml");
    let by_flag = ["run", path_str(&stress), "--agents", AGENTS, "--in-process", "--duration", "0.005"];
    let by_file = ["run", path_str(&ring), "--in-process", "--duration", "0.005"];
    for args in [&by_flag[..], &by_file[..]] {
        let (code, s, err) = code_json_stderr(world().args(args));
        assert_eq!(code, 0, "{args:?}: {err}");
        assert_eq!(s["ticks"], 6, "{args:?}");
        assert_eq!(s["deadline_misses_per_agent"].as_array().map(Vec::len), Some(2000), "{args:?}");
        for field in ["safety_violations", "certificate_violations", "discrete_certificate_violations"] {
            assert_eq!(s[field], 0, "{args:?}: {field}");
        }
        assert_eq!(s["verdict"], "safe", "{args:?}");
    }
}

/// A recording's agents beyond what the distance figure draws pair by pair
/// (1024 agents' pairs): 2 × 10⁸ pairs, gigabytes had it listed them.
const PLOTTED_AGENTS: &str = "20000";

#[test]
fn a_recording_of_more_agents_than_the_wire_carries_plots() {
    let dir = Scratch::new("scale-plot");
    let stress = scenario("stress.toml");
    let rec = dir.path("ring.mcap");
    let args =
        ["run", path_str(&stress), "--agents", PLOTTED_AGENTS, "--in-process", "--duration", "0.001", "--record"];
    let (code, _, err) = code_json_stderr(world().args(args).arg(&rec));
    assert_eq!(code, 0, "{err}");
    let out = dir.path("figures");
    let child = monitor().arg("plot").arg(&rec).arg("--out").arg(&out).stderr(Stdio::null()).spawn();
    let mut child = Killed(child.expect("monitor starts"));
    assert!(wait_for(REFUSAL_WAIT, || child.0.try_wait().ok().flatten().is_some()), "monitor plot ends");
    assert_eq!(child.0.wait().ok().and_then(|s| s.code()), Some(0), "monitor plot of 20 000 agents");
    for f in ["trajectories.png", "distances.svg", "certificate.png"] {
        assert!(out.join(f).is_file(), "{f} drawn");
    }
}

#[test]
fn a_run_over_the_wire_beyond_its_capacity_is_refused_naming_the_field() {
    let dir = Scratch::new("scale-wire");
    let ring = ring_file(&dir);
    let stress = scenario("stress.toml");
    let explicit = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/wire_too_many_agents.toml");
    let run = run_name("scale-wire");
    let cases: [(Vec<&str>, &str); 4] = [
        (vec!["run", path_str(&stress), "--agents", AGENTS], "--agents = 2000"),
        (vec!["run", path_str(&ring)], "placement.count = 2000"),
        (vec!["run", path_str(&explicit)], "agents = 1025"),
        (vec!["stress", path_str(&stress), "--agents", AGENTS, "--rate-hz", "1000"], "--agents = 2000"),
    ];
    for (mut args, field) in cases {
        args.extend(["--run-name", &run, "--duration", "0.005"]);
        let (code, err) = refused(&args, &run);
        assert_eq!(code, Some(2), "{args:?}: {err}");
        for part in [field, "over the wire", "at most 1024 agents", "`--in-process` has no wire"] {
            assert!(err.contains(part), "{args:?}: no `{part}` in: {err}");
        }
    }
}

#[test]
fn a_count_beyond_the_in_process_limit_is_refused_on_load() {
    let stress = scenario("stress.toml");
    let args = ["run", path_str(&stress), "--in-process", "--agents", "1000002"];
    let (code, err) = refused(&args, "scale-memory-has-no-run");
    assert_eq!(code, Some(2), "{err}");
    for part in ["--agents", "1..=1000000", "the in-process limit, set by memory", "1000002"] {
        assert!(err.contains(part), "no `{part}` in: {err}");
    }
}
