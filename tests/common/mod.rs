//! Shared helpers of the end-to-end tests: the binaries, scratch folders,
//! unique run names, and the check that a run left no iceoryx2 files.

#![allow(dead_code)]

use std::os::unix::process::CommandExt as _;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output};
use std::time::{Duration, Instant};

use serde_json::Value;

/// The `world` binary (its child starts with default signal dispositions,
/// see [`default_signals`]).
pub fn world() -> Command {
    binary(env!("CARGO_BIN_EXE_world"))
}

/// The `monitor` binary (default signal dispositions).
pub fn monitor() -> Command {
    binary(env!("CARGO_BIN_EXE_monitor"))
}

/// The `agent` binary (default signal dispositions).
pub fn agent() -> Command {
    binary(env!("CARGO_BIN_EXE_agent"))
}

/// A command for the program at `path` whose child starts with default
/// signal dispositions.
pub fn binary(path: impl AsRef<std::ffi::OsStr>) -> Command {
    let mut cmd = Command::new(path);
    default_signals(&mut cmd);
    cmd
}

/// The signals a test sends or a terminal would: their dispositions are
/// reset in every child the helpers start.
pub const RESET_SIGNALS: [libc::c_int; 3] = [libc::SIGINT, libc::SIGTERM, libc::SIGHUP];

/// Makes `cmd`'s child start with the default disposition of
/// [`RESET_SIGNALS`], whatever this test process inherited: an ignored
/// signal stays ignored across exec, and a test suite started with `&` from
/// a non-interactive shell (SIGINT ignored) or under `nohup` (SIGHUP
/// ignored) would hand that on, so a process the test signals would not stop.
pub fn default_signals(cmd: &mut Command) -> &mut Command {
    // SAFETY: between fork and exec the closure only calls signal(2),
    // which is async-signal-safe, and neither allocates nor takes a lock.
    unsafe {
        cmd.pre_exec(|| {
            for sig in RESET_SIGNALS {
                libc::signal(sig, libc::SIG_DFL);
            }
            Ok(())
        })
    }
}

/// The paper's barrier parameters (§5.1) as a scenario's `[barrier]`
/// table, for the scenarios tests write.
pub const PAPER_BARRIER: &str = "[barrier]
R = 2.0
r = 0.3
r0 = 1.0
eps = 1.0
eps1 = 1.0
alpha = 1.0
gamma = 0.1
kappa = 8.0";

/// A scenario of the repository.
pub fn scenario(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenarios").join(name)
}

/// A unique scratch directory per test, removed on drop.
pub struct Scratch(pub PathBuf);

impl Scratch {
    pub fn new(test: &str) -> Self {
        let dir = std::env::temp_dir().join(format!("safeswarm-test-{test}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("scratch dir");
        Self(dir)
    }
    pub fn path(&self, f: &str) -> PathBuf {
        self.0.join(f)
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// A run name no other test (or test process) uses.
pub fn run_name(test: &str) -> String {
    format!("t{}-{test}", std::process::id())
}

/// Files the run left in /dev/shm and its root directory, if any (the
/// namespace's own rule for where they are: the hashed tag, the user root).
pub fn leftovers(run: &str) -> Vec<String> {
    let name = safeswarm_wire::RunName::new(run).expect("a valid run name");
    let (shm, root) = safeswarm_wire::naming::namespace_files(&name);
    let mut v: Vec<String> = shm.iter().map(|p| p.to_string_lossy().into_owned()).collect();
    if let Some(root) = root.filter(|r| r.exists()) {
        v.push(root.to_string_lossy().into_owned());
    }
    v
}

/// Whether `f` (one of [`leftovers`]) is a shared-memory file (directly in
/// /dev/shm), not the run's directory (which may be under /dev/shm too).
pub fn is_shm_file(f: &str) -> bool {
    std::path::Path::new(f).parent() == Some(std::path::Path::new("/dev/shm"))
}

/// Processes (other than this one) whose command line names the run.
pub fn processes_of(run: &str) -> Vec<u32> {
    let me = std::process::id();
    let mut v = Vec::new();
    if let Ok(d) = std::fs::read_dir("/proc") {
        for e in d.filter_map(Result::ok) {
            let Ok(pid) = e.file_name().to_string_lossy().parse::<u32>() else { continue };
            if pid == me {
                continue;
            }
            let Ok(cmd) = std::fs::read(e.path().join("cmdline")) else { continue };
            let named = has_flag(&cmd, "run-name", run);
            let zombie = std::fs::read_to_string(e.path().join("stat")).is_ok_and(|s| s.contains(") Z "));
            if named && !zombie {
                v.push(pid);
            }
        }
    }
    v
}

/// Whether a NUL-separated command line (`/proc/PID/cmdline`) passes `--NAME
/// VALUE` or `--NAME=VALUE` (how a world hands values to its children).
pub fn has_flag(cmdline: &[u8], name: &str, value: &str) -> bool {
    let args: Vec<&[u8]> = cmdline.split(|&b| b == 0).collect();
    let (flag, joined) = (format!("--{name}"), format!("--{name}={value}"));
    args.contains(&joined.as_bytes()) || args.windows(2).any(|w| w[0] == flag.as_bytes() && w[1] == value.as_bytes())
}

/// Waits until `cond` holds or `timeout` passes; returns whether it held.
pub fn wait_for(timeout: Duration, mut cond: impl FnMut() -> bool) -> bool {
    let start = Instant::now();
    while start.elapsed() < timeout {
        if cond() {
            return true;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    cond()
}

/// How long a child still running when its [`Killed`] is dropped (a test
/// that failed, or ended before it) has to stop on SIGTERM before the
/// SIGKILL [s].
pub const DROP_GRACE_S: u64 = 5;

/// A child stopped (and reaped) when the test ends, however it ends: asked
/// with SIGTERM first, so that a world or monitor removes its run's files
/// even when the test failed, then killed.
pub struct Killed(pub Child);

impl Killed {
    /// Asks the process to stop (SIGTERM: a world or monitor then removes
    /// its run's files) and waits up to 10 s before the SIGKILL of drop.
    pub fn terminate(mut self) {
        self.ask_to_stop(Duration::from_secs(10));
    }

    /// SIGTERM, unless the process has ended, then up to `grace` for it to
    /// end; whether it ended.
    fn ask_to_stop(&mut self, grace: Duration) -> bool {
        if matches!(self.0.try_wait(), Ok(Some(_))) {
            return true;
        }
        if let Ok(pid) = i32::try_from(self.0.id()) {
            // SAFETY: kill(2) touches no memory of ours; `pid` is this
            // handle's child, which try_wait just found running and which
            // nothing but this handle reaps, so the pid is not reused yet.
            unsafe { libc::kill(pid, libc::SIGTERM) };
        }
        wait_for(grace, || matches!(self.0.try_wait(), Ok(Some(_))))
    }
}

impl Drop for Killed {
    fn drop(&mut self) {
        if !self.ask_to_stop(Duration::from_secs(DROP_GRACE_S)) {
            let _ = self.0.kill();
        }
        let _ = self.0.wait();
    }
}

/// A real-time swap run of `duration` seconds under `run` in the background
/// (output discarded), with `extra` arguments; killed when dropped.
pub fn spawn_realtime(run: &str, duration: &str, extra: &[&str]) -> Killed {
    let child = world()
        .arg("run")
        .arg(scenario("swap.toml"))
        .args(["--run-name", run, "--mode", "realtime", "--duration", duration])
        .args(extra)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .expect("world starts");
    Killed(child)
}

/// A summary (or other JSON) file the test expects: panics, naming it,
/// when it is missing or not JSON.
pub fn json(path: &Path) -> Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: not JSON: {e}", path.display()))
}

/// A command's exit code (-1 when a signal ended it) and its stderr.
pub fn code_and_stderr(cmd: &mut Command) -> (i32, String) {
    let out: Output = cmd.output().expect("binary runs");
    (out.status.code().unwrap_or(-1), String::from_utf8_lossy(&out.stderr).into_owned())
}

/// A command's exit code (-1 when a signal ended it), its stdout read as
/// JSON (`Null` when it is not), and its stderr.
pub fn code_json_stderr(cmd: &mut Command) -> (i32, Value, String) {
    let out = cmd.output().expect("binary runs");
    let json = serde_json::from_slice(&out.stdout).unwrap_or(Value::Null);
    (out.status.code().unwrap_or(-1), json, String::from_utf8_lossy(&out.stderr).into_owned())
}

/// Asserts (waiting up to 5 s for the processes, 3 s for the files) that
/// run `run` left no process and no iceoryx2 file.
pub fn assert_clean(run: &str) {
    let gone = wait_for(Duration::from_secs(5), || processes_of(run).is_empty());
    assert!(gone, "processes of run {run} still alive: {:?}", processes_of(run));
    let clean = wait_for(Duration::from_secs(3), || leftovers(run).is_empty());
    assert!(clean, "iceoryx2 files left by run {run}: {:?}", leftovers(run));
}

/// The agent rows of a CSV recording: (tick, agent, every column as a
/// number, NaN where it is not one).
pub fn agent_rows(csv: &Path) -> Vec<(u64, i64, Vec<f64>)> {
    let text = std::fs::read_to_string(csv).unwrap_or_else(|e| panic!("{}: {e}", csv.display()));
    let row = |l: &str| {
        let c: Vec<&str> = l.split(',').collect();
        let x = |s: &str| s.parse::<f64>().unwrap_or(f64::NAN);
        (c[0].parse().expect("tick"), c[2].parse().expect("agent"), c.iter().map(|s| x(s)).collect())
    };
    text.lines().skip(1).map(row).filter(|r: &(u64, i64, Vec<f64>)| r.1 >= 0).collect()
}

/// How long a run may take to start ticking [s].
pub const TICKING_TIMEOUT_S: u64 = 30;

/// Waits (up to [`TICKING_TIMEOUT_S`]) until the run recording to the CSV
/// `record` is ticking: the file has data. The recorder writes through a
/// 1 MiB buffer, so data means the agents have said hello and a few
/// hundred ticks of an 8-agent run have been integrated.
pub fn wait_ticking(record: &Path) {
    let ticking =
        wait_for(Duration::from_secs(TICKING_TIMEOUT_S), || std::fs::metadata(record).is_ok_and(|m| m.len() > 0));
    assert!(ticking, "the run recording to {} did not start ticking", record.display());
}

/// Sends a signal to a process.
pub fn signal(pid: u32, sig: &str) {
    let _ = Command::new("kill").arg(format!("-{sig}")).arg(pid.to_string()).status();
}

/// A copy of the repository's scenario `name` in `dir` with `lines` added
/// at the top of its `[simulation]` table (e.g. `fault_fallback = "brake"`).
pub fn scenario_with_simulation(dir: &Scratch, name: &str, lines: &str) -> PathBuf {
    let text = std::fs::read_to_string(scenario(name)).expect("scenario");
    assert!(text.contains("\n[simulation]\n"), "{name} has a [simulation] table");
    let text = text.replacen("\n[simulation]\n", &format!("\n[simulation]\n{lines}\n"), 1);
    let path = dir.path(name);
    std::fs::write(&path, text).expect("scenario copy");
    path
}

/// The process id of agent `id` of run `run`, once it runs.
pub fn agent_pid(run: &str, id: &str) -> Option<u32> {
    processes_of(run)
        .into_iter()
        .find(|p| std::fs::read(format!("/proc/{p}/cmdline")).is_ok_and(|c| has_flag(&c, "id", id)))
}

/// Two hosts on one machine (network namespaces, or loopback TCP) for the
/// tests of agents on other hosts.
pub mod hosts;
pub mod three_hosts;

/// Copies `from` to an executable `to` (mode `mode`) without this process
/// ever holding `to` open for writing: `install` writes it in a child. A
/// file the test process wrote itself can be open, for an instant, in a
/// child another test thread is forking, and exec'ing it then fails with
/// ETXTBSY ("Text file busy").
pub fn install_executable(from: &Path, to: &Path, mode: u32) {
    let status =
        Command::new("install").arg("-m").arg(format!("{mode:o}")).arg(from).arg(to).status().expect("install(1) runs");
    assert!(status.success(), "install {} {}: {status}", from.display(), to.display());
}

/// A script with `text` as an executable `to` (mode 0700), written as by
/// [`install_executable`] (the source beside it is never executed).
pub fn install_script(text: &str, to: &Path) {
    let source = to.with_extension("source");
    std::fs::write(&source, text).expect("script source");
    install_executable(&source, to, 0o700);
}

/// scenarios/cross.toml with agent 1 started by a script (`theirs`, in
/// `dir`) that runs the shell lines `before` and then starts the agent
/// program: a user's program, to the world.
pub fn cross_with_agent_1_script(dir: &Scratch, before: &str) -> PathBuf {
    let script = format!("#!/bin/bash\n{before}\nexec -a agent \"{}\" \"$@\"\n", env!("CARGO_BIN_EXE_world"));
    install_script(&script, &dir.path("theirs"));
    let text = std::fs::read_to_string(scenario("cross.toml")).expect("scenario");
    let at = text.match_indices("[[agents]]\n").nth(1).expect("a second agent").0;
    let text = format!("{}[[agents]]\nagent_bin = \"theirs\"\n{}", &text[..at], &text[at + 11..]);
    let sc = dir.path("cross-theirs.toml");
    std::fs::write(&sc, text).expect("scenario copy");
    sc
}

/// The recorded (û_x, û_y) of `agent` at tick 0.
pub fn nominal_at_start(csv: &Path, agent: usize) -> (f64, f64) {
    let text = std::fs::read_to_string(csv).expect("recording");
    let row = text.lines().nth(1 + agent).expect("tick 0 rows");
    let cols: Vec<f64> = row.split(',').take(11).map(|v| v.parse().expect("a number")).collect();
    assert_eq!((cols[0], cols[2]), (0.0, agent as f64), "row {row}");
    (cols[9], cols[10])
}

/// `text` (a scenario) with the `[safety]` lines `lines` (`key = value`,
/// one a line) set: each replaces the table's line of the same key, or is
/// added to the table; the table is appended when the file has none.
pub fn with_safety(text: &str, lines: &str) -> String {
    let key = |l: &str| l.split('=').next().unwrap_or_default().trim().to_owned();
    let new: Vec<&str> = lines.lines().filter(|l| !l.trim().is_empty() && l.trim() != "[safety]").collect();
    let mut out: Vec<String> = Vec::new();
    let mut in_safety = false;
    let mut found = false;
    for line in text.lines() {
        let header = line.trim_start().starts_with('[');
        if header {
            in_safety = line.trim() == "[safety]";
        }
        if in_safety && !header && new.iter().any(|n| key(n) == key(line)) && line.contains('=') {
            continue;
        }
        out.push(line.to_owned());
        if in_safety && header {
            found = true;
            out.extend(new.iter().map(|n| (*n).to_owned()));
        }
    }
    if !found {
        out.push(String::new());
        out.push("[safety]".into());
        out.extend(new.iter().map(|n| (*n).to_owned()));
    }
    out.join("\n") + "\n"
}
