//! The processes a world launches: one `agent` per agent and, on request, a
//! headless monitor. Whatever way the world exits, they are stopped: asked
//! (SIGTERM), then killed after a grace period.
//!
//! Each agent process gets a fresh key on its stdin, one end of a Unix
//! socket pair the world writes once: unlike a pipe, a socket cannot be
//! reopened through `/proc/PID/fd` by another process of the same user, so
//! no one else can read the key before the agent does. The world keeps the
//! child's pid and key as the agent's [`Credential`] until the agent is
//! spawned again.

use std::ffi::{OsStr, OsString};
use std::io::Write as _;
use std::os::fd::OwnedFd;
use std::os::unix::net::UnixStream;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

use safeswarm_os::child_exit;
use safeswarm_wire::RunName;
use safeswarm_wire::auth::{Credential, Key};
use safeswarm_wire::messages::Sensing;
use safeswarm_wire::naming;

/// How long stopped children get to exit before SIGKILL.
pub const GRACE: Duration = Duration::from_millis(800);

/// `--NAME=VALUE` as one argument, the way every value is handed to a
/// child process: a value that begins with `-` (a run name may, and so may
/// a path) is then never read as a flag of its own by the child's parser.
#[must_use]
pub fn flag(name: &str, value: impl AsRef<OsStr>) -> OsString {
    let mut s = OsString::from(format!("--{name}="));
    s.push(value);
    s
}

/// Real time for a child on `cpus` (none: the CPUs it inherits), as
/// `world stress --rt` hands it to agents and to the bridge: `--rt` and
/// `--rt-cpus=1,3`.
#[must_use]
pub fn rt_args(cpus: &[usize]) -> Vec<OsString> {
    let mut v = vec![OsString::from("--rt")];
    if !cpus.is_empty() {
        let list: Vec<String> = cpus.iter().map(ToString::to_string).collect();
        v.push(flag("rt-cpus", list.join(",")));
    }
    v
}

/// The launched processes.
#[derive(Debug)]
pub struct Children {
    exe: PathBuf,
    run: RunName,
    /// Agent processes by id (None once reaped).
    pub agents: Vec<Option<Child>>,
    /// The headless monitor, if launched.
    pub monitor: Option<Child>,
    /// The last process spawned for each agent (kept after it exits, so
    /// what it sent before dying still counts as its own).
    credentials: Vec<Option<Credential>>,
    injections: Vec<Option<String>>,
    /// Directory for the agents' sensing logs (tests).
    pub sensing_log_dir: Option<PathBuf>,
    /// Real time (`--rt`): agent i asks for `SCHED_FIFO`, locked memory and
    /// these CPUs.
    pub agent_rt: Option<Vec<Vec<usize>>>,
    /// The program started for agent i instead of `exe` named `agent`
    /// (`--agent-bin`, `agent_bin`), with the same arguments and key.
    pub agent_bins: Vec<Option<PathBuf>>,
    /// The agents spawned from now on look through the run's files
    /// themselves ([`naming::LOOK_ENV`]): set once the world's own look
    /// after the connection is done, so that a restarted agent looks.
    pub agents_look: bool,
}

fn signal(child: &Child, sig: i32) {
    if let Ok(pid) = i32::try_from(child.id()) {
        // SAFETY: signalling a child we spawned and have not reaped.
        unsafe { libc::kill(pid, sig) };
    }
}

impl Children {
    /// No children yet; each is `exe` (the world's own executable) started
    /// under the name `agent` or `monitor` (argv[0]), which makes it that
    /// program.
    #[must_use]
    pub fn new(exe: &Path, run: &RunName, n: usize, injections: Vec<Option<String>>) -> Self {
        Self {
            exe: exe.to_path_buf(),
            run: run.clone(),
            agents: (0..n).map(|_| None).collect(),
            monitor: None,
            credentials: vec![None; n],
            injections,
            sensing_log_dir: None,
            agent_rt: None,
            agent_bins: vec![None; n],
            agents_look: false,
        }
    }

    /// Spawns agent i (again, after a death) with a fresh key: from now on
    /// only this process's commands pass [`Children::credential`].
    ///
    /// # Errors
    /// No key can be made, or the binary cannot be started.
    pub fn spawn_agent(&mut self, i: usize) -> std::io::Result<()> {
        let key = Key::generate().map_err(std::io::Error::other)?;
        self.spawn_agent_with(i, key)
    }

    /// Spawns agent i with `key` (a joining host's bridge: the key host A's
    /// world made for it).
    ///
    /// # Errors
    /// The binary cannot be started.
    pub fn spawn_agent_with(&mut self, i: usize, key: Key) -> std::io::Result<()> {
        let own = self.agent_bins.get(i).and_then(Option::as_ref);
        let exe = own.unwrap_or(&self.exe);
        let mut cmd = Command::new(exe);
        if own.is_none() {
            std::os::unix::process::CommandExt::arg0(&mut cmd, "agent");
        }
        cmd.arg(flag("run-name", self.run.as_str())).arg(flag("id", i.to_string())).arg("--key-from-stdin");
        // A fault is committed once: a restarted agent is healthy.
        if let Some(f) = self.injections.get_mut(i).and_then(Option::take) {
            cmd.arg(flag("inject", f));
        }
        if let Some(cpus) = self.agent_rt.as_ref().and_then(|c| c.get(i)) {
            cmd.args(rt_args(cpus));
        }
        if self.agents_look {
            cmd.env(naming::LOOK_ENV, "1");
        }
        if let Some(d) = &self.sensing_log_dir {
            cmd.arg(flag("sensing-log", d.join(format!("agent-{i}.csv"))));
        }
        let (mut ours, theirs) = UnixStream::pair()?;
        let child = cmd
            .stdin(Stdio::from(OwnedFd::from(theirs)))
            .stdout(Stdio::null())
            .spawn()
            .map_err(|e| std::io::Error::new(e.kind(), format!("starting {}: {e}", exe.display())))?;
        drop(cmd);
        self.credentials[i] = Some(Credential { pid: child.id(), key });
        self.agents[i] = Some(child);
        // The socket buffer holds far more than a key, so this never blocks;
        // a child that died at once (broken pipe) is found dead like any other.
        match ours.write_all(key.bytes()) {
            Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => {
                Err(std::io::Error::new(e.kind(), format!("handing agent {i} its key: {e}")))
            }
            _ => Ok(()),
        }
    }

    /// Agent i runs on another host (docs/runtime.md §19): a fresh key and
    /// no process here; the key is for the bridge to hand on.
    ///
    /// # Errors
    /// No key can be made.
    pub fn remote_agent(&mut self, i: usize) -> std::io::Result<Key> {
        let key = Key::generate().map_err(std::io::Error::other)?;
        self.credentials[i] = Some(Credential { pid: safeswarm_wire::auth::REMOTE_PID, key });
        Ok(key)
    }

    /// `s` sealed with the key of agent i's process (unsealed if none was
    /// spawned: no agent accepts it).
    #[must_use]
    pub fn sealed(&self, i: usize, mut s: Sensing) -> Sensing {
        self.seal(i, &mut s);
        s
    }

    /// Seals `s` in place with the key of agent i's process (as
    /// [`Children::sealed`]).
    pub fn seal(&self, i: usize, s: &mut Sensing) {
        if let Some(c) = self.credential(i) {
            c.key.seal_sensing(s);
        }
    }

    /// The credential of the last process spawned for agent i.
    #[must_use]
    pub fn credential(&self, i: usize) -> Option<&Credential> {
        self.credentials.get(i).and_then(Option::as_ref)
    }

    /// Spawns a headless monitor that writes its summary to `summary`.
    ///
    /// # Errors
    /// The binary cannot be started.
    pub fn spawn_monitor(&mut self, summary: Option<&Path>) -> std::io::Result<()> {
        let exe = &self.exe;
        let mut cmd = Command::new(exe);
        std::os::unix::process::CommandExt::arg0(&mut cmd, "monitor");
        cmd.arg(flag("run-name", self.run.as_str())).arg("--headless");
        if let Some(s) = summary {
            cmd.arg(flag("summary", s));
        }
        let child = cmd
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .spawn()
            .map_err(|e| std::io::Error::new(e.kind(), format!("starting {}: {e}", exe.display())))?;
        self.monitor = Some(child);
        Ok(())
    }

    /// Whether any child of this process (an agent, the monitor, …) has
    /// exited and not been reaped: one system call at any N. When false, no
    /// agent's [`Children::exited`] can be `Some`.
    #[must_use]
    pub fn any_exited(&self) -> bool {
        safeswarm_os::child_exit::any_child_exited()
    }

    /// Agent i's exit status, if it has exited (reaps it).
    pub fn exited(&mut self, i: usize) -> Option<ExitStatus> {
        let child = self.agents[i].as_mut()?;
        match child.try_wait() {
            Ok(Some(status)) => {
                self.agents[i] = None;
                Some(status)
            }
            Ok(None) | Err(_) => None,
        }
    }

    /// The run the children belong to.
    #[must_use]
    pub fn run(&self) -> &RunName {
        &self.run
    }

    /// The agent's process id, while it runs.
    #[must_use]
    pub fn pid(&self, i: usize) -> Option<u32> {
        self.agents[i].as_ref().map(Child::id)
    }

    /// Waits up to `timeout` for every agent to exit on its own, then asks
    /// the rest with SIGTERM and kills what is left after [`GRACE`].
    pub fn stop_agents(&mut self, timeout: Duration) {
        let start = Instant::now();
        while self.agents.iter().any(Option::is_some) && start.elapsed() < timeout {
            self.reap_exited_agents();
            std::thread::sleep(Duration::from_millis(5));
        }
        let mut rest: Vec<Child> = self.agents.iter_mut().filter_map(Option::take).collect();
        stop_all(&mut rest);
    }

    /// Reaps the agents that have exited. One `waitid` names each exited
    /// child, so a look costs a system call or two per exit; looking at
    /// every agent with `wait4` instead cost 256 calls every 5 ms at the
    /// end of a run of N = 256 (docs/runtime.md §24). An exited child that
    /// is not an agent (the monitor) makes it look at every agent.
    fn reap_exited_agents(&mut self) {
        while let Some(pid) = child_exit::exited_child() {
            let Some(slot) = self.agents.iter_mut().find(|c| c.as_ref().is_some_and(|ch| ch.id() == pid)) else {
                return self.reap_each_agent();
            };
            if !slot.as_mut().is_some_and(|ch| matches!(ch.try_wait(), Ok(Some(_)))) {
                return;
            }
            *slot = None;
        }
    }

    /// Reaps the agents that have exited, looking at each.
    fn reap_each_agent(&mut self) {
        for c in &mut self.agents {
            if c.as_mut().is_some_and(|ch| matches!(ch.try_wait(), Ok(Some(_)))) {
                *c = None;
            }
        }
    }

    /// Waits up to `timeout` for the monitor to finish, then stops it.
    pub fn stop_monitor(&mut self, timeout: Duration) -> Option<ExitStatus> {
        let mut m = self.monitor.take()?;
        let start = Instant::now();
        while start.elapsed() < timeout {
            if let Ok(Some(s)) = m.try_wait() {
                return Some(s);
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        let mut v = vec![m];
        stop_all(&mut v);
        None
    }
}

fn stop_all(children: &mut [Child]) {
    for c in children.iter() {
        signal(c, libc::SIGTERM);
    }
    let start = Instant::now();
    let mut left: Vec<&mut Child> = children.iter_mut().collect();
    while !left.is_empty() && start.elapsed() < GRACE {
        left.retain_mut(|c| !matches!(c.try_wait(), Ok(Some(_))));
        std::thread::sleep(Duration::from_millis(5));
    }
    for c in left {
        let _ = c.kill();
        let _ = c.wait();
    }
}

impl Drop for Children {
    fn drop(&mut self) {
        let mut all: Vec<Child> = self.agents.iter_mut().filter_map(Option::take).collect();
        all.extend(self.monitor.take());
        stop_all(&mut all);
    }
}

#[cfg(test)]
mod tests {
    use std::os::unix::fs::PermissionsExt as _;

    use safeswarm_wire::auth::Forgery;
    use safeswarm_wire::messages::{Command, CommandStatus};

    use super::*;

    /// A stand-in `agent` that stores its arguments and, after a moment,
    /// the key it reads on stdin, under its pid.
    fn fake_agent(dir: &Path) {
        let exe = dir.join("agent");
        let script = "#!/bin/sh\necho \"$@\" > \"$0.args.$$\"\nsleep 0.2\ncat > \"$0.key.$$\"\n";
        std::fs::write(&exe, script).expect("script");
        std::fs::set_permissions(&exe, std::fs::Permissions::from_mode(0o700)).expect("chmod");
    }

    /// Spawns agent 0, waits for it to exit, returns its credential and the
    /// key it received.
    fn spawn_and_reap(c: &mut Children, dir: &Path) -> (Credential, Vec<u8>) {
        c.spawn_agent(0).expect("spawn");
        // Another process of the user cannot reopen the key's channel: it is
        // a socket (ENXIO), not a pipe anyone may open through /proc.
        let pid = c.pid(0).expect("running");
        let reopened = std::fs::File::open(format!("/proc/{pid}/fd/0"));
        assert_eq!(reopened.map(|_| ()).map_err(|e| e.raw_os_error()), Err(Some(libc::ENXIO)));
        let start = Instant::now();
        while c.exited(0).is_none() {
            assert!(start.elapsed() < Duration::from_secs(10), "the fake agent did not exit");
            std::thread::sleep(Duration::from_millis(5));
        }
        let cred = *c.credential(0).expect("credential kept after exit");
        let args = std::fs::read_to_string(dir.join(format!("agent.args.{}", cred.pid))).expect("args");
        assert!(args.contains("--key-from-stdin") && args.contains("--id=0"), "{args}");
        (cred, std::fs::read(dir.join(format!("agent.key.{}", cred.pid))).expect("key file"))
    }

    fn sealed(cred: &Credential) -> Command {
        let mut c = Command::empty(5, 9, CommandStatus::Ok);
        c.pid = cred.pid;
        cred.key.seal(&mut c);
        c
    }

    /// A scratch directory removed however the test ends.
    struct Scratch(PathBuf);

    impl Drop for Scratch {
        fn drop(&mut self) {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }

    #[test]
    fn a_restarted_agent_gets_a_fresh_key_and_the_old_one_stops_working() {
        let scratch = Scratch(std::env::temp_dir().join(format!("safeswarm-children-{}", std::process::id())));
        let dir = scratch.0.clone();
        std::fs::create_dir_all(&dir).expect("dir");
        fake_agent(&dir);
        let mut c = Children::new(&dir.join("agent"), &RunName::new("keys").expect("name"), 1, vec![None]);
        assert!(c.credential(0).is_none(), "no credential before a spawn");
        let (first, got_first) = spawn_and_reap(&mut c, &dir);
        assert_eq!(got_first, first.key.bytes(), "the child read its key through the pipe");
        let old = sealed(&first);
        assert_eq!(first.check(&old), Ok(()));
        let (second, got_second) = spawn_and_reap(&mut c, &dir);
        assert_eq!(got_second, second.key.bytes());
        assert_ne!(first.key, second.key, "the restarted agent has a fresh key");
        assert_ne!(first.pid, second.pid);
        let now = c.credential(0).expect("credential");
        assert_eq!(now.check(&sealed(&second)), Ok(()), "the new process's commands pass");
        assert_eq!(now.check(&old), Err(Forgery::Pid { pid: first.pid, expected: second.pid }));
        let mut old_key_new_pid = old;
        old_key_new_pid.pid = second.pid;
        first.key.seal(&mut old_key_new_pid);
        assert_eq!(now.check(&old_key_new_pid), Err(Forgery::Mac), "the dead process's key no longer works");
    }
}
