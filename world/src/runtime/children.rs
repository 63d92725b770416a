//! The processes a world launches: one `agent` per agent and, on request, a
//! headless monitor. Whatever way the world exits, they are stopped: asked
//! (SIGTERM), then killed after a grace period.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

use safeswarm_interfaces::RunName;

/// How long stopped children get to exit before SIGKILL.
pub const GRACE: Duration = Duration::from_millis(800);

/// The launched processes.
#[derive(Debug)]
pub struct Children {
    exe: PathBuf,
    run: RunName,
    /// Agent processes by id (None once reaped).
    pub agents: Vec<Option<Child>>,
    /// The headless monitor, if launched.
    pub monitor: Option<Child>,
    injections: Vec<Option<String>>,
    /// Directory for the agents' sensing logs (tests).
    pub sensing_log_dir: Option<PathBuf>,
    /// Real time (`--rt`): agent i asks for `SCHED_FIFO`, locked memory and
    /// these CPUs.
    pub agent_rt: Option<Vec<Vec<usize>>>,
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
            injections,
            sensing_log_dir: None,
            agent_rt: None,
        }
    }

    /// Spawns agent i (again, after a death).
    ///
    /// # Errors
    /// The binary cannot be started.
    pub fn spawn_agent(&mut self, i: usize) -> std::io::Result<()> {
        let exe = &self.exe;
        let mut cmd = Command::new(exe);
        std::os::unix::process::CommandExt::arg0(&mut cmd, "agent");
        cmd.arg("--run-name").arg(self.run.as_str()).arg("--id").arg(i.to_string());
        // A fault is committed once: a restarted agent is healthy.
        if let Some(f) = self.injections.get_mut(i).and_then(Option::take) {
            cmd.arg("--inject").arg(f);
        }
        if let Some(cpus) = self.agent_rt.as_ref().and_then(|c| c.get(i)) {
            cmd.arg("--rt");
            if !cpus.is_empty() {
                let list: Vec<String> = cpus.iter().map(ToString::to_string).collect();
                cmd.arg("--rt-cpus").arg(list.join(","));
            }
        }
        if let Some(d) = &self.sensing_log_dir {
            cmd.arg("--sensing-log").arg(d.join(format!("agent-{i}.csv")));
        }
        let child = cmd
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .spawn()
            .map_err(|e| std::io::Error::new(e.kind(), format!("starting {}: {e}", exe.display())))?;
        self.agents[i] = Some(child);
        Ok(())
    }

    /// Spawns a headless monitor that writes its summary to `summary`.
    ///
    /// # Errors
    /// The binary cannot be started.
    pub fn spawn_monitor(&mut self, summary: Option<&Path>) -> std::io::Result<()> {
        let exe = &self.exe;
        let mut cmd = Command::new(exe);
        std::os::unix::process::CommandExt::arg0(&mut cmd, "monitor");
        cmd.arg("--run-name").arg(self.run.as_str()).arg("--headless");
        if let Some(s) = summary {
            cmd.arg("--summary").arg(s);
        }
        let child = cmd
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .spawn()
            .map_err(|e| std::io::Error::new(e.kind(), format!("starting {}: {e}", exe.display())))?;
        self.monitor = Some(child);
        Ok(())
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
            for c in &mut self.agents {
                if c.as_mut().is_some_and(|ch| matches!(ch.try_wait(), Ok(Some(_)))) {
                    *c = None;
                }
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        let mut rest: Vec<Child> = self.agents.iter_mut().filter_map(Option::take).collect();
        stop_all(&mut rest);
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
