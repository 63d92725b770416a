//! The processes' lifecycle, names, paths and permissions: a stop/continue
//! is not Ctrl-C, two worlds of one name, SIGHUP, a dead world, long run
//! names and long TMPDIRs, no leftovers on any exit path, per-user roots.
//! Every wait is bounded; every run cleans up after itself.

mod common;

use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use common::{
    Killed, Scratch, agent, json, leftovers, processes_of, run_name, scenario, signal, wait_for, wait_ticking, world,
};

/// Agent i's pid in the run, once it runs (bounded wait).
fn agent_pid(run: &str, i: usize) -> u32 {
    let mut pid = None;
    let found = wait_for(Duration::from_secs(10), || {
        pid = common::agent_pid(run, &i.to_string());
        pid.is_some()
    });
    assert!(found, "agent {i} of run {run} did not start");
    pid.unwrap()
}

/// A spawned process whose output is read as it comes (no pipe fills up).
struct Proc {
    child: Killed,
    out: std::thread::JoinHandle<Vec<u8>>,
    err: std::thread::JoinHandle<Vec<u8>>,
}

impl Proc {
    fn pid(&self) -> u32 {
        self.child.0.id()
    }
}

fn reader(pipe: Option<impl std::io::Read + Send + 'static>) -> std::thread::JoinHandle<Vec<u8>> {
    std::thread::spawn(move || {
        let mut v = Vec::new();
        if let Some(mut p) = pipe {
            let _ = p.read_to_end(&mut v);
        }
        v
    })
}

/// Spawns `cmd` with stdout and stderr piped, killed on drop.
fn spawn(cmd: &mut Command) -> Proc {
    let mut child = cmd.stdin(Stdio::null()).stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().expect("spawns");
    let (out, err) = (reader(child.stdout.take()), reader(child.stderr.take()));
    Proc { child: Killed(child), out, err }
}

/// Waits (bounded) for the process and returns its output.
fn finish(mut p: Proc, timeout: Duration) -> Output {
    let mut status = None;
    let ended = wait_for(timeout, || {
        status = p.child.0.try_wait().ok().flatten();
        status.is_some()
    });
    let status = status.filter(|_| ended).unwrap_or_else(|| panic!("the process did not end within {timeout:?}"));
    Output { status, stdout: p.out.join().unwrap_or_default(), stderr: p.err.join().unwrap_or_default() }
}

/// The effective user id of this process.
fn my_uid() -> u32 {
    use std::os::unix::fs::MetadataExt;
    std::fs::metadata("/proc/self").expect("/proc/self").uid()
}

fn fault_kinds(summary: &serde_json::Value, agent: u64) -> Vec<String> {
    summary["faults"]
        .as_array()
        .expect("faults")
        .iter()
        .filter(|f| f["agents"].as_array().is_some_and(|a| a.contains(&agent.into())))
        .map(|f| f["kind"].as_str().unwrap_or_default().to_owned())
        .collect()
}

/// No process, no file and no run lock left by `run`.
fn assert_clean(run: &str) {
    common::assert_clean(run);
    let lock = safeswarm_wire::RunName::new(run).unwrap().paths().unwrap().lock;
    assert!(!lock.exists(), "the run lock {} is left", lock.display());
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Item 1: an agent stopped for 400 ms (SIGSTOP, then SIGCONT) in a 1 kHz
/// run misses 200 deadlines, is declared hung, and comes back: recovered,
/// never dead.
#[test]
fn a_stopped_agent_is_late_then_recovered_not_dead() {
    let run = run_name("stopagent");
    let dir = Scratch::new("stopagent");
    let summary = dir.path("s.json");
    let w = spawn(world().arg("run").arg(scenario("swap.toml")).args([
        "--run-name",
        &run,
        "--mode",
        "realtime",
        "--duration",
        "3",
        "--summary",
        summary.to_str().unwrap(),
        "--record",
        dir.path("r.csv").to_str().unwrap(),
    ]));
    let pid = agent_pid(&run, 3);
    // Early in the run, while the agents are far apart.
    wait_ticking(&dir.path("r.csv"));
    signal(pid, "STOP");
    // The pause is the test's subject: 400 ms stopped, 200 deadlines missed.
    std::thread::sleep(Duration::from_millis(400));
    signal(pid, "CONT");
    let out = finish(w, Duration::from_secs(30));
    let s = json(&summary);
    let kinds = fault_kinds(&s, 3);
    assert!(kinds.iter().any(|k| k == "agent_hung"), "{kinds:?}\n{}", stderr(&out));
    assert!(kinds.iter().any(|k| k == "agent_recovered"), "{kinds:?}\n{}", stderr(&out));
    assert!(!kinds.iter().any(|k| k == "agent_dead"), "a paused agent is not dead: {kinds:?}");
    assert_eq!(out.status.code(), Some(4), "degraded by the hang: {}\n{s}", stderr(&out));
    assert_clean(&run);
}

/// Item 1: a (lockstep) world and an attached monitor, each stopped and
/// continued three times for 50 ms, run to the end: the world's verdict is
/// safe, and the monitor sees the run's end (not a Ctrl-C).
#[test]
fn a_stopped_world_and_monitor_carry_on() {
    let run = run_name("stopworld");
    let dir = Scratch::new("stopworld");
    let (ws, ms) = (dir.path("w.json"), dir.path("m.json"));
    let m = spawn(common::monitor().args(["--run-name", &run, "--headless", "--wait-s", "30", "--summary"]).arg(&ms));
    let w = spawn(
        world()
            .arg("run")
            .arg(scenario("swap.toml"))
            .args(["--run-name", &run, "--record"])
            .arg(dir.path("r.csv"))
            .arg("--summary")
            .arg(&ws),
    );
    let (wpid, mpid) = (w.pid(), m.pid());
    wait_ticking(&dir.path("r.csv"));
    // The pauses are the test's subject: 50 ms stopped every 150 ms.
    for _ in 0..3 {
        std::thread::sleep(Duration::from_millis(150));
        signal(wpid, "STOP");
        signal(mpid, "STOP");
        std::thread::sleep(Duration::from_millis(50));
        signal(wpid, "CONT");
        signal(mpid, "CONT");
    }
    let wout = finish(w, Duration::from_secs(30));
    let mout = finish(m, Duration::from_secs(30));
    assert_eq!(wout.status.code(), Some(0), "world: {}", stderr(&wout));
    assert_eq!(json(&ws)["verdict"], "safe");
    assert_eq!(mout.status.code(), Some(0), "monitor: {}", stderr(&mout));
    let (wt, mt) = (json(&ws)["ticks"].as_u64().unwrap(), json(&ms)["ticks"].as_u64().unwrap());
    assert!(mt * 10 >= wt * 8, "the monitor saw {mt} of {wt} ticks: it left early\n{}", stderr(&mout));
    assert_clean(&run);
}

/// Item 1: a lockstep world stopped and continued 20 times for 20 ms
/// runs to the end, safe (its wait for the commands resumes).
#[test]
fn a_stopped_lockstep_world_carries_on() {
    let run = run_name("stoplock");
    let dir = Scratch::new("stoplock");
    let summary = dir.path("s.json");
    let w = spawn(world().arg("run").arg(scenario("swap.toml")).args(["--run-name", &run, "--summary"]).arg(&summary));
    agent_pid(&run, 7);
    // The pauses are the test's subject: 20 ms stopped every 50 ms.
    for _ in 0..20 {
        std::thread::sleep(Duration::from_millis(50));
        signal(w.pid(), "STOP");
        std::thread::sleep(Duration::from_millis(20));
        signal(w.pid(), "CONT");
    }
    let out = finish(w, Duration::from_secs(60));
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let s = json(&summary);
    assert_eq!(s["verdict"], "safe");
    assert_eq!(s["ticks"], 15_001, "the whole run");
    assert_clean(&run);
}

/// Item 3: two worlds started at once with one run name, six times: exactly
/// one runs to the end (exit 0), the other exits 2 naming the winner's pid.
#[test]
fn of_two_worlds_with_one_name_exactly_one_runs() {
    for round in 0..6 {
        let run = run_name(&format!("race{round}"));
        let start =
            |_: u8| spawn(world().arg("run").arg(scenario("swap.toml")).args(["--run-name", &run, "--duration", "1"]));
        let (a, b) = (start(0), start(1));
        let (pa, pb) = (a.pid(), b.pid());
        let (oa, ob) = (finish(a, Duration::from_secs(60)), finish(b, Duration::from_secs(60)));
        let codes = (oa.status.code(), ob.status.code());
        let (winner, loser) = match codes {
            (Some(0), Some(2)) => (pa, &ob),
            (Some(2), Some(0)) => (pb, &oa),
            _ => panic!("round {round}: exit codes {codes:?}\nA: {}\nB: {}", stderr(&oa), stderr(&ob)),
        };
        let msg = stderr(loser);
        assert!(msg.contains(&format!("pid {winner})")), "round {round}: the loser names the winner {winner}: {msg}");
        assert_clean(&run);
    }
}

/// Items 4 and 7: SIGHUP (a closed terminal) ends the world like SIGTERM:
/// the summary is written (verdict interrupted), exit 4 as for Ctrl-C,
/// every process stops and no file is left.
#[test]
fn sighup_ends_the_run_like_sigterm() {
    let run = run_name("sighup");
    let dir = Scratch::new("sighup");
    let summary = dir.path("s.json");
    let mut cmd = world();
    cmd.arg("run").arg(scenario("swap.toml"));
    cmd.args(["--run-name", &run, "--mode", "realtime", "--duration", "20", "--record"]).arg(dir.path("r.csv"));
    cmd.arg("--summary").arg(&summary);
    // A world started with SIGHUP ignored keeps it ignored (`nohup`): world()
    // resets it in the child (common::default_signals), whatever the suite inherited.
    let w = spawn(&mut cmd);
    wait_ticking(&dir.path("r.csv"));
    signal(w.pid(), "HUP");
    let out = finish(w, Duration::from_secs(15));
    assert_eq!(out.status.code(), Some(4), "{}", stderr(&out));
    assert!(stderr(&out).contains("SIGHUP"), "{}", stderr(&out));
    assert_eq!(json(&summary)["verdict"], "interrupted");
    assert_clean(&run);
}

/// Item 5: when the world is SIGKILLed, its agents and an attached monitor
/// notice (each polls the world's liveness every 100 ms), exit 1, and the
/// last one out removes the run's files.
#[test]
fn a_killed_world_leaves_nothing_behind() {
    let run = run_name("deadworld");
    let dir = Scratch::new("deadworld");
    let m = spawn(common::monitor().args(["--run-name", &run, "--headless", "--wait-s", "30"]));
    let w = spawn(world().arg("run").arg(scenario("swap.toml")).args([
        "--run-name",
        &run,
        "--mode",
        "realtime",
        "--duration",
        "30",
        "--record",
        dir.path("r.csv").to_str().unwrap(),
    ]));
    wait_ticking(&dir.path("r.csv"));
    let killed = Instant::now();
    signal(w.pid(), "KILL");
    drop(w);
    let mout = finish(m, Duration::from_secs(10));
    assert!(
        wait_for(Duration::from_secs(10), || processes_of(&run).is_empty()),
        "agents left: {:?}",
        processes_of(&run)
    );
    eprintln!("every process of the dead world's run left within {:?}", killed.elapsed());
    assert_eq!(mout.status.code(), Some(1), "{}", stderr(&mout));
    assert_clean(&run);
}

/// Item 6: a 64-character run name under a 100-byte TMPDIR runs (the
/// socket paths fit), and leaves nothing.
#[test]
fn a_long_name_runs_under_a_long_tmpdir() {
    let dir = Scratch::new("longtmp");
    let tmp = dir.0.join("t".repeat(100));
    std::fs::create_dir_all(&tmp).unwrap();
    let run = format!("{}-{}", run_name("long"), "x".repeat(64)).chars().take(64).collect::<String>();
    assert_eq!(run.len(), 64);
    let out = world()
        .env("TMPDIR", &tmp)
        .arg("run")
        .arg(scenario("swap.toml"))
        .args(["--run-name", &run, "--duration", "0.5"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    assert_clean(&run);
}

/// Item 6: the shipped `world stress scenarios/flock-undirected.toml`
/// (default run name `stress-flock-undirected`) runs and finds the
/// runaway (exit 3), under a long TMPDIR too.
#[test]
fn stress_of_flock_undirected_runs() {
    let dir = Scratch::new("stressflock");
    let tmp = dir.0.join("d".repeat(90));
    std::fs::create_dir_all(&tmp).unwrap();
    let out = world()
        .env("TMPDIR", &tmp)
        .arg("stress")
        .arg(scenario("flock-undirected.toml"))
        .args(["--rate-hz", "1000", "--duration", "0.3", "--floor-s", "0", "--json"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(3), "{}", stderr(&out));
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON report");
    assert!(report["runaway"].is_object(), "{report}");
    assert_clean("stress-flock-undirected");
}

/// Item 7: a monitor whose wait runs out, and one stopped by SIGINT while
/// it waits, leave no file.
#[test]
fn a_waiting_monitor_leaves_nothing() {
    let run = run_name("monwait");
    let out = common::monitor().args(["--run-name", &run, "--headless", "--wait-s", "0.3"]).output().unwrap();
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    assert!(stderr(&out).contains("no world is running"), "{}", stderr(&out));
    assert_clean(&run);

    let m = spawn(common::monitor().args(["--run-name", &run, "--headless", "--wait-s", "30"]));
    assert!(wait_for(Duration::from_secs(5), || !leftovers(&run).is_empty()), "the monitor did not attach");
    signal(m.pid(), "INT");
    let out = finish(m, Duration::from_secs(10));
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    assert_clean(&run);
}

/// Items 7 and 14: an agent given an unknown run name says how long it
/// really waited, and leaves no file.
#[test]
fn an_agent_of_no_run_says_so_and_leaves_nothing() {
    let run = run_name("noworld");
    let start = Instant::now();
    // With a key on stdin, as a world hands it (a made-up one: no world
    // will check it).
    let mut a = agent()
        .args(["--run-name", &run, "--id", "0", "--key-from-stdin"])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::io::Write::write_all(&mut a.stdin.take().unwrap(), &[7u8; 16]).unwrap();
    let out = finish(
        Proc { out: reader(a.stdout.take()), err: reader(a.stderr.take()), child: Killed(a) },
        Duration::from_secs(30),
    );
    let waited = start.elapsed();
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    let msg = stderr(&out);
    assert!(msg.contains("no world is running") && msg.contains("no world process in the run"), "{msg}");
    assert!(!msg.contains("10s"), "it did not wait 10 s ({waited:?}): {msg}");
    assert!(!msg.contains("[W]") && !msg.contains("global_config"), "iceoryx2 noise: {msg}");
    assert_clean(&run);
}

/// Item 7: a world that fails during setup (too few file descriptors for
/// its services: `ulimit -n 50`) removes what it created.
#[test]
fn a_world_failing_at_setup_leaves_nothing() {
    let run = run_name("setupfail");
    let out = common::binary("prlimit")
        .arg("--nofile=50")
        .arg(env!("CARGO_BIN_EXE_world"))
        .arg("run")
        .arg(scenario("swap.toml"))
        .args(["--run-name", &run, "--duration", "0.2"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    assert!(stderr(&out).contains("iceoryx2 service"), "{}", stderr(&out));
    assert_clean(&run);
}

/// Items 9 and 14: the run's files live in a 0700 directory of the user's
/// own, the shared memory is owner-only (also iceoryx2's `global_mgmt`),
/// and a run that kills and restarts an agent prints no iceoryx2 noise.
#[test]
fn run_files_are_private_to_their_user() {
    use std::os::unix::fs::{MetadataExt, PermissionsExt};
    let run = run_name("private");
    let dir = Scratch::new("private");
    let w = spawn(world().arg("run").arg(scenario("swap.toml")).args([
        "--run-name",
        &run,
        "--mode",
        "realtime",
        "--duration",
        "2",
        "--restart-dead",
        "--record",
        dir.path("r.csv").to_str().unwrap(),
    ]));
    let pid = agent_pid(&run, 2);
    wait_ticking(&dir.path("r.csv"));
    let files = leftovers(&run);
    let root = files.iter().find(|f| !common::is_shm_file(f)).expect("the run's directory").clone();
    let parent = Path::new(&root).parent().unwrap().to_owned();
    for d in [Path::new(&root), parent.as_path()] {
        let m = std::fs::symlink_metadata(d).unwrap();
        assert_eq!(m.permissions().mode() & 0o777, 0o700, "{}", d.display());
        assert_eq!(m.uid(), my_uid(), "{}", d.display());
    }
    let shm: Vec<&String> = files.iter().filter(|f| common::is_shm_file(f)).collect();
    assert!(shm.iter().any(|f| f.ends_with("global_mgmt")), "{shm:?}");
    for f in &shm {
        let mode = std::fs::metadata(f).map(|m| m.permissions().mode() & 0o777).unwrap_or(0);
        assert_eq!(mode & 0o077, 0, "{f} has mode {mode:o}");
    }
    signal(pid, "KILL");
    let out = finish(w, Duration::from_secs(30));
    assert_eq!(out.status.code(), Some(4), "{}", stderr(&out));
    assert!(!stderr(&out).contains("[W]"), "iceoryx2 noise: {}", stderr(&out));
    assert_clean(&run);
}

/// The world's agents do not look through the run's files themselves (at
/// N = 256 their looks made the start O(N²)): the world looks once they
/// have connected. A file of another user made while they connect (here
/// by agent 1's program, a script, just before it starts the agent) ends
/// the run with exit 2 naming the file and its owner, and nothing is left.
#[test]
fn a_file_of_another_user_made_while_the_agents_connect_is_refused() {
    if !root_or_skip() {
        return;
    }
    let run = run_name("squat");
    let dir = Scratch::new("squat");
    let squat = squat_path(&run);
    let sc = common::cross_with_agent_1_script(&dir, &format!("touch {squat} && chown 65534 {squat}"));
    let out = world().arg("run").arg(&sc).args(["--run-name", &run, "--duration", "0.2"]).output().unwrap();
    assert_squat_named(&out, 2, &squat, &run);
}

/// An agent the world restarts after its look looks itself: agent 1's
/// program makes a file of another user only when it is started a second
/// time (the restart after the agent's injected exit), and the restarted
/// agent refuses to run naming it (its later restarts exit at once).
#[test]
fn a_restarted_agent_looks_for_another_users_files_itself() {
    if !root_or_skip() {
        return;
    }
    let run = run_name("squat-again");
    let dir = Scratch::new("squat-again");
    let squat = squat_path(&run);
    let starts = dir.path("starts");
    let count = format!("n=$(cat {0} 2>/dev/null || echo 0); echo $((n + 1)) > {0}", starts.display());
    let second = format!("[ $n -ge 2 ] && exit 1\n[ $n -eq 1 ] && touch {squat} && chown 65534 {squat}");
    let sc = common::cross_with_agent_1_script(&dir, &format!("{count}\n{second}"));
    let args = ["--run-name", &run, "--duration", "0.3", "--inject", "1:exit@50", "--restart-dead"];
    let out = world().arg("run").arg(&sc).args(args).output().unwrap();
    assert_squat_named(&out, 4, &squat, &run);
}

/// Removes the planted file `squat`, then: the run ended with `code`, its
/// stderr names the file and its owner, and nothing of run `run` is left.
fn assert_squat_named(out: &Output, code: i32, squat: &str, run: &str) {
    let _ = std::fs::remove_file(squat);
    assert_eq!(out.status.code(), Some(code), "{}", stderr(out));
    assert!(stderr(out).contains(&format!("{squat} belongs to uid 65534")), "{}", stderr(out));
    assert!(processes_of(run).is_empty());
    assert_clean(run);
}

/// Whether the tests run as root (making a file of another user needs it);
/// says the test is skipped otherwise.
fn root_or_skip() -> bool {
    let root = my_uid() == 0;
    if !root {
        eprintln!("skipped: a file of another user needs root to make");
    }
    root
}

/// A file of the run's shared-memory prefix, in /dev/shm.
fn squat_path(run: &str) -> String {
    format!("/dev/shm/{}squat", safeswarm_wire::RunName::new(run).unwrap().shm_prefix())
}

/// Item 9: a run directory planted as a symbolic link, or left open to
/// others, is refused with exit 2 naming it; nothing is written through it.
#[test]
fn an_unsafe_user_root_is_refused() {
    use std::os::unix::fs::PermissionsExt;
    // Short paths, so that the TMPDIR candidate fits the socket-path budget
    // and is the one chosen.
    let dir = Scratch(Path::new("/tmp").join(format!("u{}", std::process::id())));
    std::fs::create_dir_all(&dir.0).unwrap();
    let root = dir.0.join(format!("safeswarm-{}", my_uid()));
    let elsewhere = dir.path("elsewhere");
    std::fs::create_dir(&elsewhere).unwrap();
    std::os::unix::fs::symlink(&elsewhere, &root).unwrap();
    let run = format!("u{}", std::process::id());
    let go = || {
        world()
            .env("TMPDIR", &dir.0)
            .env_remove("XDG_RUNTIME_DIR")
            .arg("run")
            .arg(scenario("swap.toml"))
            .args(["--run-name", &run, "--duration", "0.2"])
            .output()
            .unwrap()
    };
    let out = go();
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(
        stderr(&out).contains("symbolic link") && stderr(&out).contains(root.to_str().unwrap()),
        "{}",
        stderr(&out)
    );
    assert_eq!(std::fs::read_dir(&elsewhere).unwrap().count(), 0, "written through the link");
    std::fs::remove_file(&root).unwrap();
    std::fs::create_dir(&root).unwrap();
    std::fs::set_permissions(&root, std::fs::Permissions::from_mode(0o755)).unwrap();
    let out = go();
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(stderr(&out).contains("mode 0755"), "{}", stderr(&out));
    assert!(processes_of(&run).is_empty());
}

/// Runs `args` as `nobody` (via setpriv), when the tests run as root.
fn as_nobody(args: &[&str]) -> Option<Output> {
    if my_uid() != 0 {
        eprintln!("skipped: the two-user checks need root (to run as nobody with setpriv)");
        return None;
    }
    let Ok(out) = common::binary("setpriv")
        .args(["--reuid=nobody", "--regid=nogroup", "--clear-groups"])
        .args(args)
        .env_remove("XDG_RUNTIME_DIR")
        .env("TMPDIR", "/tmp")
        .output()
    else {
        eprintln!("skipped: setpriv is not available");
        return None;
    };
    Some(out)
}

/// A folder under /tmp that every user can read (0755), with copies of the
/// world binary and of scenarios (the checkout may be private); removed on
/// drop.
struct Public(std::path::PathBuf);

impl Public {
    fn new(test: &str) -> Self {
        use std::os::unix::fs::PermissionsExt as _;
        let dir = Path::new("/tmp").join(format!("safeswarm-public-{test}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o755)).unwrap();
        Self(dir)
    }

    /// A copy of the world binary (mode 0755).
    fn world(&self) -> std::path::PathBuf {
        let exe = self.0.join("world");
        common::install_executable(Path::new(env!("CARGO_BIN_EXE_world")), &exe, 0o755);
        exe
    }

    /// A copy of a repository scenario (mode 0644).
    fn scenario(&self, name: &str) -> std::path::PathBuf {
        use std::os::unix::fs::PermissionsExt as _;
        let f = self.0.join(name);
        std::fs::copy(scenario(name), &f).unwrap();
        std::fs::set_permissions(&f, std::fs::Permissions::from_mode(0o644)).unwrap();
        f
    }
}

impl Drop for Public {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Item 9: another user (nobody) cannot open a root run's shared memory
/// or list its directory, and runs a run of the same name of its own,
/// undisturbed and without disturbing it.
#[test]
fn another_user_can_neither_join_nor_wedge_a_run() {
    if as_nobody(&["true"]).is_none() {
        return;
    }
    // nobody needs a world binary and a scenario it can reach: the checkout
    // and the target folder may sit in a private (0700) folder.
    let public = Public::new("twousers");
    let (exe, swap) = (public.world(), public.scenario("swap.toml"));
    let run = run_name("twousers");
    let dir = Scratch::new("twousers");
    let summary = dir.path("s.json");
    let w = spawn(
        world()
            .arg("run")
            .arg(scenario("swap.toml"))
            .args(["--run-name", &run, "--mode", "realtime", "--duration", "3", "--summary"])
            .arg(&summary),
    );
    agent_pid(&run, 7);
    let files = leftovers(&run);
    let mgmt = files.iter().find(|f| f.ends_with("global_mgmt")).expect("global_mgmt").clone();
    let root = files.iter().find(|f| !common::is_shm_file(f)).expect("the run's directory").clone();
    let write = as_nobody(&["sh", "-c", &format!("printf xxxxxxxxxxxxxxxx > {mgmt}")]).unwrap();
    assert!(!write.status.success(), "nobody wrote the run's global_mgmt");
    let list = as_nobody(&["ls", &root]).unwrap();
    assert!(!list.status.success(), "nobody listed the run's directory");
    let theirs =
        as_nobody(&[exe.to_str().unwrap(), "run", swap.to_str().unwrap(), "--run-name", &run, "--duration", "0.3"])
            .unwrap();
    assert_eq!(theirs.status.code(), Some(0), "nobody's own run: {}", stderr(&theirs));
    let out = finish(w, Duration::from_secs(30));
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    assert_eq!(json(&summary)["verdict"], "safe");
    assert_clean(&run);

    // Squatting: a file named like nobody's run's shared memory but owned by
    // root (nobody cannot remove it) makes nobody's world refuse, exit 2.
    let id = Command::new("id").args(["-u", "nobody"]).output().unwrap();
    let nobody = String::from_utf8_lossy(&id.stdout).trim().to_owned();
    let tag = safeswarm_wire::RunName::new(&run).unwrap().tag();
    let squat = Path::new("/dev/shm").join(format!("ssw.{tag}.{nobody}.squat"));
    std::fs::write(&squat, b"").unwrap();
    let refused =
        as_nobody(&[exe.to_str().unwrap(), "run", swap.to_str().unwrap(), "--run-name", &run, "--duration", "0.3"])
            .unwrap();
    std::fs::remove_file(&squat).unwrap();
    assert_eq!(refused.status.code(), Some(2), "{}", stderr(&refused));
    assert!(
        stderr(&refused).contains(squat.to_str().unwrap()) && stderr(&refused).contains("uid 0"),
        "{}",
        stderr(&refused)
    );
}
