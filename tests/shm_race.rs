//! Another user racing the creation of a run's shared memory (issue 26): a
//! process of uid 65534 that watches /dev/shm with inotify and opens every
//! file of the runs the moment it appears or changes mode opens none, and
//! the runs end normally. Needs root (to become uid 65534); skipped otherwise.

mod common;

use std::io::Read;
use std::os::fd::{AsRawFd, FromRawFd, OwnedFd};
use std::process::Stdio;
use std::time::Duration;

use common::{Killed, Scratch, leftovers, run_name, scenario, wait_for, world};

/// Runs, each under a fresh name, so each creates its namespace anew.
const RUNS: usize = 6;
/// Simulated length of each run [s]: 300 lockstep ticks at dt = 1 ms.
const RUN_DURATION: &str = "0.3";
/// Longest a run may take before the test fails [s].
const RUN_TIMEOUT: Duration = Duration::from_secs(120);
/// Longest the watcher may take to start watching [ms].
const READY_TIMEOUT_MS: i32 = 10_000;
/// The other user (and group): nobody.
const NOBODY: u32 = 65534;
/// inotify events the watcher reacts to.
const EVENTS: u32 = libc::IN_CREATE | libc::IN_ATTRIB | libc::IN_MODIFY;

#[test]
fn another_user_never_opens_a_runs_shared_memory() {
    // SAFETY: geteuid has no preconditions.
    if unsafe { libc::geteuid() } != 0 {
        eprintln!("skipped: becoming another user (uid {NOBODY}) needs root");
        return;
    }
    let dir = Scratch::new("shm-race");
    let base = format!("ssw.{}", run_name("r"));
    let names: Vec<String> = (0..RUNS).map(|i| run_name(&format!("r{i}"))).collect();
    for n in &names {
        let prefix = safeswarm_wire::RunName::new(n).expect("a valid name").shm_prefix();
        assert!(prefix.starts_with(&base), "{prefix} does not start with {base}: the watcher would miss it");
    }
    let (mut watcher, reports) = Watcher::start(base.as_bytes());
    for n in &names {
        run_one(&dir, n);
    }
    watcher.stop();
    let lines = reports.join().expect("the report reader ends at end of file");
    let opened: Vec<&String> = lines.iter().filter(|l| !l.starts_with("seen ")).collect();
    let seen: Vec<&String> = lines.iter().filter(|l| l.starts_with("seen ")).collect();
    let mut exposed = 0;
    for n in &names {
        let prefix = safeswarm_wire::RunName::new(n).expect("a valid name").shm_prefix();
        assert!(seen.iter().any(|l| l.contains(&prefix)), "the watcher saw no file of run {n}");
        exposed += usize::from(opened.iter().any(|l| l.contains(&prefix)));
    }
    let mut files: Vec<&String> = opened.clone();
    files.sort();
    files.dedup();
    eprintln!(
        "watcher: {} events on the runs' files; {} successful opens of {} (kind, file) pairs; runs exposed: {exposed} of {RUNS}",
        seen.len(),
        opened.len(),
        files.len()
    );
    assert!(opened.is_empty(), "uid {NOBODY} opened the shared memory of {exposed} of {RUNS} runs: {files:#?}");
}

/// One lockstep run of swap.toml (8 agents) under `name`: it must end with
/// exit code 0 within [`RUN_TIMEOUT`] and leave no file.
fn run_one(dir: &Scratch, name: &str) {
    let log = dir.path(&format!("{name}.stderr"));
    let stderr = std::fs::File::create(&log).expect("a log file");
    let child = world()
        .arg("run")
        .arg(scenario("swap.toml"))
        .args(["--run-name", name, "--duration", RUN_DURATION])
        .stdout(Stdio::null())
        .stderr(stderr)
        .spawn()
        .expect("world starts");
    let mut child = Killed(child);
    let mut status = None;
    let ended = wait_for(RUN_TIMEOUT, || {
        status = child.0.try_wait().expect("wait for the world");
        status.is_some()
    });
    let status = status.filter(|_| ended).unwrap_or_else(|| panic!("run {name} did not end within {RUN_TIMEOUT:?}"));
    let text = std::fs::read_to_string(&log).unwrap_or_default();
    assert!(status.success(), "run {name}: {status}\n{text}");
    assert!(leftovers(name).is_empty(), "run {name} left {:?}", leftovers(name));
}

/// The forked watcher of uid 65534, killed and reaped on drop.
struct Watcher {
    pid: libc::pid_t,
}

impl Watcher {
    /// Forks the watcher of the files named `prefix…` and waits until it
    /// watches; returns it and the thread collecting its report lines.
    fn start(prefix: &[u8]) -> (Self, std::thread::JoinHandle<Vec<String>>) {
        let (read, write) = pipe();
        let mut name = [0u8; 128];
        assert!(prefix.len() < name.len(), "prefix too long");
        name[..prefix.len()].copy_from_slice(prefix);
        // SAFETY: the child runs only async-signal-safe system calls on
        // memory prepared here ([`watch`]) and ends with _exit.
        let pid = unsafe { libc::fork() };
        assert!(pid >= 0, "fork failed");
        if pid == 0 {
            watch(&name[..prefix.len()], write.as_raw_fd());
        }
        drop(write);
        let watcher = Self { pid };
        let mut read = std::fs::File::from(read);
        wait_ready(&mut read);
        let reports = std::thread::spawn(move || {
            let mut text = String::new();
            let _ = read.read_to_string(&mut text);
            text.lines().map(str::to_owned).collect()
        });
        (watcher, reports)
    }

    /// Kills and reaps the watcher (once).
    fn stop(&mut self) {
        if self.pid > 0 {
            let mut status = 0;
            // SAFETY: pid is our own unreaped child; SIGKILL ends it at once.
            unsafe {
                libc::kill(self.pid, libc::SIGKILL);
                libc::waitpid(self.pid, &raw mut status, 0);
            }
            self.pid = 0;
        }
    }
}

impl Drop for Watcher {
    fn drop(&mut self) {
        self.stop();
    }
}

/// A pipe whose ends are closed on exec (the worlds do not inherit them).
fn pipe() -> (OwnedFd, OwnedFd) {
    let mut fds = [0; 2];
    // SAFETY: fds has room for the two descriptors.
    assert_eq!(unsafe { libc::pipe2(fds.as_mut_ptr(), libc::O_CLOEXEC) }, 0, "pipe2 failed");
    // SAFETY: both descriptors are fresh and owned by nobody else.
    unsafe { (OwnedFd::from_raw_fd(fds[0]), OwnedFd::from_raw_fd(fds[1])) }
}

/// Waits (bounded) for the watcher's "ready" line.
fn wait_ready(read: &mut std::fs::File) {
    let mut poll = libc::pollfd { fd: read.as_raw_fd(), events: libc::POLLIN, revents: 0 };
    // SAFETY: one valid pollfd.
    let n = unsafe { libc::poll(&raw mut poll, 1, READY_TIMEOUT_MS) };
    assert_eq!(n, 1, "the watcher did not start within {READY_TIMEOUT_MS} ms");
    let mut line = [0u8; 6];
    let got = read.read(&mut line).unwrap_or(0);
    assert_eq!(&line[..got], b"ready\n", "the watcher failed to become uid {NOBODY} or to watch /dev/shm");
}

/// The watcher (a forked child): becomes uid/gid 65534 with no groups,
/// watches /dev/shm, and on every event on a file named `prefix…` opens it
/// read-write and read-only, writing `seen NAME`, `read-write NAME` or
/// `read-only NAME` lines to `report`. Never returns.
fn watch(prefix: &[u8], report: i32) -> ! {
    // SAFETY: async-signal-safe system calls on valid pointers only (no
    // allocation, no lock) in the child of a fork.
    unsafe {
        libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGKILL);
        if libc::setgroups(0, std::ptr::null()) != 0 || libc::setgid(NOBODY) != 0 || libc::setuid(NOBODY) != 0 {
            libc::_exit(3);
        }
        let shm = c"/dev/shm".as_ptr();
        let inotify = libc::inotify_init1(libc::IN_CLOEXEC);
        let dir = libc::open(shm, libc::O_RDONLY | libc::O_DIRECTORY | libc::O_CLOEXEC);
        if inotify < 0 || dir < 0 || libc::inotify_add_watch(inotify, shm, EVENTS) < 0 {
            libc::_exit(4);
        }
        libc::write(report, b"ready\n".as_ptr().cast(), 6);
        let mut buf = [0u64; 8192];
        loop {
            let n = libc::read(inotify, buf.as_mut_ptr().cast(), std::mem::size_of_val(&buf));
            if n > 0 {
                let bytes = std::slice::from_raw_parts(buf.as_ptr().cast::<u8>(), n as usize);
                each_event(bytes, |name| try_open(dir, name, prefix, report));
            }
        }
    }
}

/// Calls `f` with the name (NUL-terminated) of each event in `bytes`.
fn each_event(bytes: &[u8], mut f: impl FnMut(&[u8])) {
    let header = std::mem::size_of::<libc::inotify_event>();
    let mut at = 0;
    while at + header <= bytes.len() {
        // SAFETY: a whole header lies at `at`; read unaligned.
        let ev: libc::inotify_event = unsafe { std::ptr::read_unaligned(bytes[at..].as_ptr().cast()) };
        let end = (at + header + ev.len as usize).min(bytes.len());
        let name = &bytes[at + header..end];
        if !name.is_empty() {
            f(name);
        }
        at = end;
    }
}

/// Opens `name` (NUL-padded) in `dir` both ways if it starts with
/// `prefix`, reporting each attempt that succeeds.
fn try_open(dir: i32, name: &[u8], prefix: &[u8], report: i32) {
    let len = name.iter().position(|&b| b == 0).unwrap_or(name.len());
    if !name[..len].starts_with(prefix) || len == name.len() {
        return;
    }
    say(report, b"seen ", &name[..len]);
    for (flags, word) in [(libc::O_RDWR, &b"read-write "[..]), (libc::O_RDONLY, &b"read-only "[..])] {
        // SAFETY: name is NUL-terminated (len < name.len()).
        let fd = unsafe { libc::openat(dir, name.as_ptr().cast(), flags | libc::O_NOFOLLOW | libc::O_CLOEXEC) };
        if fd >= 0 {
            // SAFETY: fd was just opened.
            unsafe { libc::close(fd) };
            say(report, word, &name[..len]);
        }
    }
}

/// Writes `word name\n` to `fd` in one write (no allocation).
fn say(fd: i32, word: &[u8], name: &[u8]) {
    let mut line = [0u8; 320];
    let n = (word.len() + name.len()).min(line.len() - 1);
    line[..word.len()].copy_from_slice(word);
    line[word.len()..n].copy_from_slice(&name[..n - word.len()]);
    line[n] = b'\n';
    // SAFETY: line holds n + 1 initialised bytes.
    unsafe { libc::write(fd, line.as_ptr().cast(), n + 1) };
}
