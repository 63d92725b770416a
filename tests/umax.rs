//! End-to-end: bounded actuators (docs/design.md §17) and the monitor's
//! near-Assumption-1 indicator. `u_max` clips every applied control in the
//! world (in process and with agent processes alike), the summary counts
//! `saturated_ticks` and `saturated_unsafe`, a scenario without the field
//! runs exactly as before, bad values are refused naming the file and the
//! field, `world sweep-umax` finds the smallest safe bound, and a headless
//! monitor reports the indicator's flags from the truth (its final report,
//! its summary and its map's frames).

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Duration;

use common::{Killed, Scratch, leftovers, processes_of, run_name, scenario, wait_for, world};
use serde_json::Value;

fn s(p: &Path) -> &str {
    p.to_str().expect("a UTF-8 path")
}

/// Exit code, stdout as JSON (Null if it is not), stderr.
fn run(cmd: &mut Command) -> (i32, Value, String) {
    let out = cmd.output().expect("world runs");
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    (out.status.code().unwrap_or(-1), serde_json::from_slice(&out.stdout).unwrap_or(Value::Null), stderr)
}

/// A copy of the repository's `name` in `dir` as `file`, with the
/// `[safety]` lines of `tail` set in its `[safety]` table.
fn with_tail(dir: &Scratch, name: &str, file: &str, tail: &str) -> PathBuf {
    let text = std::fs::read_to_string(scenario(name)).expect("scenario");
    let path = dir.path(file);
    std::fs::write(&path, common::with_safety(&text, tail)).expect("scenario copy");
    path
}

fn in_process(path: &Path, extra: &[&str]) -> (i32, Value, String) {
    run(world().args(["run", s(path), "--in-process"]).args(extra))
}

fn u(v: &Value, k: &str) -> u64 {
    v[k].as_u64().unwrap_or_else(|| panic!("{k} missing in {v}"))
}

/// The first violation of `kind` in the summary, its tick.
fn first_of(summary: &Value, kind: &str) -> Option<u64> {
    summary["violations"].as_array()?.iter().find(|e| e["kind"] == kind).and_then(|e| e["tick"].as_u64())
}

#[test]
fn a_small_u_max_clips_every_control_and_counts_saturated_unsafe_before_the_swap_breaks() {
    let dir = Scratch::new("umax-clip");
    for (u_max, lost) in [(3.0, false), (2.0, true)] {
        let path = with_tail(&dir, "swap.toml", "swap.toml", &format!("[safety]\nu_max = {u_max:?}"));
        let (code, sum, err) = in_process(&path, &[]);
        assert_eq!(code, 3, "the paper's certificate fails at u_max = {u_max}: {err}");
        let max_u = sum["max_control_norm"].as_f64().expect("max ‖u‖");
        assert!(max_u <= u_max * (1.0 + 1e-12), "u_max = {u_max}: max ‖u‖ = {max_u}");
        let (sat, uns) = (&sum["saturated_ticks"], &sum["saturated_unsafe"]);
        assert!(u(sat, "ticks") > u(uns, "ticks") && u(uns, "ticks") > 0, "{sat} {uns}");
        let first = u(uns, "first_tick");
        let per_agent: Vec<u64> =
            uns["agents"].as_array().expect("agents").iter().map(|a| u(a, "first_tick")).collect();
        assert_eq!(per_agent.iter().min(), Some(&first), "{uns}");
        let broke = first_of(&sum, "certificate").expect("a certificate violation");
        assert!(first <= broke, "u_max = {u_max}: saturated_unsafe from tick {first}, certificate broke at {broke}");
        assert_eq!(sum["safety_lost"], lost, "u_max = {u_max}: {}", sum["safety_violations"]);
        if lost {
            let collided = ["collision", "obstacle_collision", "constraint"].iter().filter_map(|k| first_of(&sum, k));
            assert!(collided.min().is_some_and(|c| first < c), "saturated_unsafe precedes the first safety violation");
        }
    }
}

#[test]
fn without_u_max_nothing_is_clipped_and_the_recording_is_unchanged() {
    let dir = Scratch::new("umax-absent");
    let record = |path: &Path, csv: &str| {
        let out = dir.path(csv);
        let (code, sum, err) = in_process(path, &["--duration", "3", "--record", s(&out)]);
        assert_eq!(code, 0, "{err}");
        let meta = std::fs::read(dir.path(&format!("{csv}.meta.json"))).expect("meta");
        (sum, std::fs::read(&out).expect("recording"), meta)
    };
    let (plain, plain_csv, plain_meta) = record(&scenario("swap.toml"), "plain.csv");
    assert_eq!(plain["saturated_ticks"]["ticks"], 0);
    assert!(plain["saturated_ticks"]["agents"].as_array().is_some_and(Vec::is_empty));
    assert_eq!(plain["saturated_unsafe"]["ticks"], 0);
    // An empty [safety] table, and a bound no control of the swap reaches
    // (max ‖u‖ 23.7): the same run, byte for byte.
    let empty = with_tail(&dir, "swap.toml", "empty.toml", "[safety]\nmode = \"paper\"");
    let far = with_tail(&dir, "swap.toml", "far.toml", "[safety]\nu_max = 1e9");
    for (path, csv) in [(&empty, "empty.csv"), (&far, "far.csv")] {
        let (sum, bytes, meta) = record(path, csv);
        assert!(bytes == plain_csv, "{csv}: the recording differs from the swap's without the field");
        assert!(meta == plain_meta, "{csv}: the sidecar differs");
        assert_eq!(sum["saturated_ticks"]["ticks"], 0, "{csv}");
        assert_eq!(sum["max_control_norm"], plain["max_control_norm"], "{csv}");
    }
}

#[test]
fn a_bad_u_max_is_refused_with_exit_2_naming_the_file_and_the_field() {
    let dir = Scratch::new("umax-bad");
    let cases = [
        ("swap.toml", "[safety]\nu_max = 0.0", "safety.u_max"),
        ("swap.toml", "[safety]\nu_max = -1.0", "safety.u_max"),
        ("swap.toml", "[safety]\nu_max = nan", "safety.u_max"),
        ("swap.toml", "[safety]\nu_max = inf", "safety.u_max"),
        ("swap.toml", "[safety]\nu_max = \"fast\"", "u_max"),
    ];
    for (k, (name, tail, field)) in cases.iter().enumerate() {
        let path = with_tail(&dir, name, &format!("bad{k}.toml"), tail);
        let (code, _, err) = in_process(&path, &[]);
        assert_eq!(code, 2, "{tail}: {err}");
        assert!(err.contains(&format!("bad{k}.toml")) && err.contains(field), "{tail}: {err}");
    }
    // An agent's own bound is named with its index.
    let text = std::fs::read_to_string(scenario("two-agents.toml")).expect("two-agents");
    let bad = text.replacen("[[agents]]\n", "[[agents]]\nu_max = -2.0\n", 1);
    assert_ne!(bad, text, "two-agents.toml has [[agents]]");
    let path = dir.path("agent.toml");
    std::fs::write(&path, bad).expect("scenario copy");
    let (code, _, err) = in_process(&path, &[]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("agent.toml") && err.contains("agents[0].u_max") && err.contains("> 0"), "{err}");
    // And a sweep's value.
    let (code, _, err) = run(world().args(["sweep-umax", s(&scenario("swap.toml")), "--values", "5,0"]));
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--values") && err.contains("> 0"), "{err}");
}

#[test]
fn the_sweep_finds_the_smallest_safe_u_max_of_the_swap() {
    let swap = scenario("swap.toml");
    let (code, r, err) = run(world().args(["sweep-umax", s(&swap), "--values", "5,2,3", "--json"]));
    assert_eq!(code, 0, "{err}");
    assert_eq!(r["mode"], "paper");
    let rows = r["rows"].as_array().expect("rows");
    let bounds: Vec<f64> = rows.iter().map(|x| x["u_max"].as_f64().expect("u_max")).collect();
    assert_eq!(bounds, [2.0, 3.0, 5.0], "smallest first");
    assert_eq!(rows.iter().map(|x| x["safe"].as_bool()).collect::<Vec<_>>(), [Some(false), Some(true), Some(true)]);
    assert!(rows[0]["safety_violations"].as_u64() > Some(0));
    assert!(rows.iter().all(|x| x["saturated_unsafe"].as_u64() > Some(0)), "{r}");
    assert_eq!(r["smallest_safe"], 3.0);
    let (code, r, err) =
        run(world().args(["sweep-umax", s(&swap), "--values", "1,2", "--safety", "sampled", "--json"]));
    assert_eq!(code, 3, "no bound of the list is safe: {err}");
    assert_eq!((r["mode"].as_str(), r["smallest_safe"].is_null()), (Some("sampled"), true));
}

#[test]
fn agent_processes_are_clipped_by_the_world_as_in_process() {
    let dir = Scratch::new("umax-procs");
    let path = with_tail(&dir, "swap.toml", "swap.toml", "[safety]\nu_max = 3.0");
    // Exit 3: the paper's certificate fails while the bound holds u back.
    let (code, inproc, err) = in_process(&path, &["--duration", "1", "--record", s(&dir.path("in.csv"))]);
    assert_eq!(code, 3, "{err}");
    assert!(inproc["saturated_unsafe"]["ticks"].as_u64() > Some(0), "{inproc}");
    let name = run_name("umax-procs");
    let summary = dir.path("multi.json");
    let (code, _, err) = run(world()
        .args(["run", s(&path), "--run-name", &name, "--duration", "1", "--summary", s(&summary)])
        .args(["--record", s(&dir.path("multi.csv"))]));
    assert_eq!(code, 3, "{err}");
    let multi: Value = serde_json::from_slice(&std::fs::read(&summary).expect("summary")).expect("JSON");
    for k in ["saturated_ticks", "saturated_unsafe", "max_control_norm", "min_agent_distance", "certificate_violations"]
    {
        assert_eq!(multi[k], inproc[k], "{k}");
    }
    let (a, b) = (std::fs::read(dir.path("in.csv")).expect("csv"), std::fs::read(dir.path("multi.csv")).expect("csv"));
    assert!(a == b, "the lockstep recording differs from the in-process one");
    assert!(leftovers(&name).is_empty(), "{:?}", leftovers(&name));
}

/// What a monitor said: its stderr, its summary, and the last map frame
/// its `--web` stream sent.
struct Monitored {
    stderr: String,
    summary: Value,
    frame: Value,
}

/// The last `{"frame": …}` of the map's event stream at `url` until the
/// monitor closes it.
fn last_frame(url: &str) -> std::thread::JoinHandle<Value> {
    let addr = url.trim_start_matches("http://").to_owned();
    std::thread::spawn(move || {
        let mut stream = std::net::TcpStream::connect(&addr).expect("the map's server");
        stream.set_read_timeout(Some(Duration::from_secs(60))).expect("a read timeout");
        std::io::Write::write_all(&mut stream, b"GET /stream HTTP/1.1\r\nHost: x\r\n\r\n").expect("request");
        let mut last = Value::Null;
        for line in std::io::BufRead::lines(std::io::BufReader::new(stream)).map_while(Result::ok) {
            let frame = line.strip_prefix("data: ").and_then(|d| serde_json::from_str::<Value>(d).ok());
            if let Some(f) = frame.filter(|f| !f["frame"].is_null()) {
                last = f["frame"].clone();
            }
        }
        last
    })
}

/// A headless monitor with the map on run `name`, then a lockstep `world
/// run` of `file` for `duration` s under it; what the monitor said, and the
/// world's summary.
fn monitored(dir: &Scratch, file: &str, duration: &str) -> (Monitored, Value) {
    let name = run_name(&format!("umax-mon-{}", file.trim_end_matches(".toml").replace('.', "")));
    let (msum, wsum) = (dir.path(&format!("{file}.monitor.json")), dir.path(&format!("{file}.world.json")));
    let mut m = Killed(
        common::monitor()
            .args(["--run-name", &name, "--headless", "--web", "127.0.0.1:0", "--wait-s", "60"])
            .args(["--summary", s(&msum)])
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .expect("monitor starts"),
    );
    let pipe = m.0.stderr.take().expect("piped stderr");
    let (tx, rx) = std::sync::mpsc::channel();
    let reader = std::thread::spawn(move || {
        let mut text = String::new();
        for line in std::io::BufRead::lines(std::io::BufReader::new(pipe)).map_while(Result::ok) {
            if let Some(at) = line.find("http://") {
                let _ =
                    tx.send(line[at..].split_whitespace().next().unwrap_or_default().trim_end_matches('/').to_owned());
            }
            text.push_str(&line);
            text.push('\n');
        }
        text
    });
    let url = rx.recv_timeout(Duration::from_secs(60)).expect("the monitor says where it serves the map");
    let frames = last_frame(&url);
    let (code, _, err) = run(world()
        .args(["run", s(&scenario(file)), "--run-name", &name, "--duration", duration])
        .args(["--summary", s(&wsum)]));
    assert!(code == 0 || code == 3, "{file}: {err}");
    let mut status = None;
    assert!(wait_for(Duration::from_secs(60), || {
        status = m.0.try_wait().ok().flatten();
        status.is_some()
    }));
    let stderr = reader.join().expect("the monitor's stderr");
    assert_eq!(status.and_then(|s| s.code()), Some(if code == 0 { 0 } else { 3 }), "{stderr}");
    assert!(leftovers(&name).is_empty() && processes_of(&name).is_empty(), "{name} left something");
    let read = |p: &Path| serde_json::from_slice::<Value>(&std::fs::read(p).expect("summary")).expect("JSON");
    let frame = frames.join().expect("the map's stream");
    (Monitored { stderr, summary: read(&msum), frame }, read(&wsum))
}

#[test]
fn the_monitor_reports_the_near_assumption1_flag_for_the_r18_swap_and_not_for_the_paper_swap() {
    let dir = Scratch::new("umax-monitor");
    let (mon, wor) = monitored(&dir, "swap-r1.8.toml", "11");
    let near = &mon.summary["near_assumption1"];
    let first = u(near, "first_tick");
    let broke = first_of(&wor, "constraint").expect("the r = 1.8 swap breaks c_6");
    assert!(first < broke, "flagged at {first}, broke at {broke}");
    let flagged = near["agents"].as_array().expect("flagged agents");
    let agents: Vec<String> =
        flagged.iter().map(|a| format!("{} from tick {}", u(a, "agent"), u(a, "first_tick"))).collect();
    assert!(!agents.is_empty());
    let line = format!("near Assumption 1: {} agent-ticks flagged, agents {}", u(near, "ticks"), agents.join(", "));
    assert!(mon.stderr.contains(&line), "the final report says {line:?}:\n{}", mon.stderr);
    assert_eq!(mon.summary["near_assumption1"], wor["near_assumption1"], "the monitor saw what the world saw");
    // The map's last frame (streamed at its own pace, so it may come from
    // before the run's last ticks): the agents flagged by its tick, each
    // with its first tick, and the others not yet.
    let at = u(&mon.frame, "tick");
    let by_then = flagged.iter().filter(|a| u(a, "first_tick") <= at).count();
    assert_eq!(mon.frame["near_assumption1_agents"].as_u64(), Some(by_then as u64), "{}", mon.frame);
    for a in flagged {
        let drawn = &mon.frame["agents"][u(a, "agent") as usize];
        let want = if u(a, "first_tick") <= at { a["first_tick"].clone() } else { Value::Null };
        assert_eq!(drawn["near_since"], want, "at tick {at}: {drawn}");
    }
    let (mon, _) = monitored(&dir, "swap.toml", "15");
    assert_eq!(mon.summary["near_assumption1"]["ticks"], 0, "{}", mon.summary["near_assumption1"]);
    assert!(mon.stderr.contains("monitor: near Assumption 1: no agent flagged"), "{}", mon.stderr);
    assert_eq!(mon.frame["near_assumption1_agents"], 0, "{}", mon.frame);
    let agents = mon.frame["agents"].as_array().expect("the map's agents");
    assert!(agents.len() == 8 && agents.iter().all(|a| a["near_assumption1"] == false && a["near_since"].is_null()));
}
