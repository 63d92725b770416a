//! A multi-process run's resources, owned in one place: the namespace (run
//! lock, node), the world's ports and the children. However the run ends
//! (finished, failed, interrupted, a panic), dropping the session stops the
//! agents (a `Stop` sample, then SIGTERM, then SIGKILL), ends the monitors'
//! view, drops the ports and removes the run's files.
//!
//! Lifecycle: 1. [`Session::open`] (lock, services, static data, children);
//! 2. the run borrows [`Session::ports`] and [`Session::children`];
//! 3. [`Session::close`] (optional: it returns the monitor's exit status);
//! 4. drop: ports, then the namespace (its files go once the others left).

use std::process::ExitStatus;
use std::time::Duration;

use iceoryx2::port::update_connections::UpdateConnections as _;
use safeswarm_os::idle::{self, IdleGrant, IdleHold};
use safeswarm_os::rt;
use safeswarm_scenario::Scenario;
use safeswarm_wire::messages::{Mode, RunInfo, Sensing};
use safeswarm_wire::run_info::run_info;

use super::MultiOptions;
use super::error::RunError;
use super::hosts::{self, Bridge};
use super::ports::Ports;
use safeswarm_host::Children;
use safeswarm_host::Namespace;

/// How long stopped agents get to exit on their own before SIGTERM.
const AGENT_EXIT: Duration = Duration::from_millis(500);
/// How long a spawned monitor gets to finish its report.
const MONITOR_EXIT: Duration = Duration::from_secs(5);

/// The run's namespace, ports and processes.
#[derive(Debug)]
pub struct Session {
    /// The world's ports (dropped before the namespace).
    pub ports: Ports,
    /// The agents and the monitor.
    pub children: Children,
    /// The static data published (its hash scopes every message).
    pub info: RunInfo,
    /// Tick rate [Hz] (0: lockstep).
    pub rate_hz: f64,
    /// The world's real-time grant (`--rt`).
    pub world_rt: Option<rt::Grant>,
    /// Real time: the CPUs of the bridge (`--remote`), every one but the
    /// world's ([`rt::bridge_cpus`]); it must not inherit the world's CPU
    /// and priority.
    bridge_rt: Option<Vec<usize>>,
    /// What idle CPUs do for the run (`--rt`, `--rt-idle`), and the
    /// request held until the session drops.
    pub idle_rt: Option<IdleGrant>,
    _idle: Option<IdleHold>,
    closed: bool,
    monitor_status: Option<ExitStatus>,
    /// With `--remote`: the bridge to the other hosts (docs/runtime.md §19),
    /// then its figures once it ended.
    bridge: Option<Bridge>,
    bridge_figures: Option<serde_json::Value>,
    _namespace: Namespace,
}

impl Session {
    /// Takes the run's namespace, creates its services, publishes its static
    /// data and spawns the monitor (if asked) and every agent.
    ///
    /// # Errors
    /// The run name is in use, a service or port fails, the static data
    /// cannot be made, or a child cannot be started.
    pub fn open(scenario: &Scenario, o: &MultiOptions) -> Result<Self, RunError> {
        let namespace = Namespace::acquire(&o.run)?;
        let n = scenario.system.n_agents();
        // With the run lock held, a service that exists was left by a dead
        // world whose processes are still attached.
        let ports = Ports::create(namespace.node(), &o.run, n, n + scenario.obstacles.len())?;
        let rate_hz = match o.mode {
            Mode::Lockstep => 0.0,
            Mode::Realtime => o.rate_hz.unwrap_or(1.0 / scenario.dt),
        };
        let info = run_info(scenario, &o.overrides, o.mode, rate_hz, o.safety, &o.injection)?;
        ports.info.send_copy(info).map_err(RunError::Publish)?;
        let mut faults = o.agent_faults.clone();
        faults.resize(n, None);
        let children = Children::new(&o.exe, &o.run, n, faults);
        let mut s = Self {
            ports,
            children,
            info,
            rate_hz,
            world_rt: None,
            bridge_rt: None,
            idle_rt: None,
            _idle: None,
            closed: false,
            monitor_status: None,
            bridge: None,
            bridge_figures: None,
            _namespace: namespace,
        };
        s.children.sensing_log_dir.clone_from(&o.sensing_log_dir);
        s.children.agent_bins = scenario.agent_bins.iter().map(|b| o.agent_bin.clone().or_else(|| b.clone())).collect();
        if o.rt {
            s.world_rt = Some(s.place(n, o.rt_place));
            s.hold_idle(o.rt_idle);
        } else {
            // Without real time too, as its agents (docs/runtime.md §25):
            // a refusal costs only speed, and is said under `--rt` alone.
            let _ = safeswarm_os::huge_text::map_code_on_huge_pages();
        }
        if let Some(summary) = &o.monitor {
            s.children.spawn_monitor(summary.as_deref()).map_err(RunError::Spawn)?;
        }
        s.spawn_agents(o, n)?;
        Ok(s)
    }

    /// Spawns the agents of this host and, for those of `--remote`, a key
    /// each and the bridge that hands them on.
    fn spawn_agents(&mut self, o: &MultiOptions, n: usize) -> Result<(), RunError> {
        let remote = o.remote.as_ref().map_or(&[][..], |r| &r.ids[..]);
        let mut keys = Vec::with_capacity(remote.len());
        for i in 0..n {
            if remote.contains(&i) {
                keys.push(self.children.remote_agent(i).map_err(RunError::Spawn)?);
            } else {
                self.children.spawn_agent(i).map_err(RunError::Spawn)?;
            }
            // The agents spawned so far read the static data from history,
            // delivered on a connection update: made as they come, not
            // after the last spawn (at N = 256 the spawns outlast an
            // agent's wait for it).
            let _ = self.ports.info.update_connections();
        }
        if let Some(r) = &o.remote {
            let mut bridge = hosts::spawn(r, &o.run, &keys, self.bridge_rt.as_deref()).map_err(RunError::Spawn)?;
            let info = &self.ports.info;
            bridge.wait_ready(|| {
                let _ = info.update_connections();
            })?;
            self.bridge = Some(bridge);
        }
        Ok(())
    }

    /// Real time: what the bridge holds now (read from the kernel), if
    /// there is one.
    #[must_use]
    pub fn bridge_grant(&self) -> Option<rt::Grant> {
        self.bridge_rt.as_ref()?;
        self.bridge.as_ref().and_then(Bridge::pid).map(rt::inspect)
    }

    /// The bridge's figures (JSON), once [`Session::close`] ended it.
    pub fn take_bridge_figures(&mut self) -> Option<serde_json::Value> {
        self.bridge_figures.take()
    }

    /// Real time: the world's CPUs and priority, and the agents' CPUs.
    fn place(&mut self, n: usize, place: rt::Placement) -> rt::Grant {
        let (world_cpus, agent_cpus) = rt::placement(&rt::available_cpus(), n, place);
        self.children.agent_rt = Some(agent_cpus);
        self.bridge_rt = Some(rt::bridge_cpus(&rt::available_cpus(), &world_cpus));
        let g = rt::request(rt::WORLD_PRIORITY, &world_cpus);
        for r in &g.refused {
            eprintln!("world: warning: real time: {r}");
        }
        // The agents run the same program on the same kernel: said once.
        if let Some(r) = &g.huge_code_refused {
            eprintln!("world: warning: real time: {r} (the agents' likewise; the run goes on on 4 KiB pages)");
        }
        g
    }

    /// Real time: asks for what idle CPUs do (`--rt-idle`) for as long as
    /// the session lives; a refusal is a warning.
    fn hold_idle(&mut self, idle: idle::Idle) {
        let (hold, grant) = idle::request(idle);
        if let Some(r) = &grant.refused {
            eprintln!("world: warning: real time: {r}");
        }
        (self._idle, self.idle_rt) = (hold, Some(grant));
    }

    /// Stops every agent (a `Stop` sample, then signals) and waits for the
    /// monitor's report; returns the monitor's exit status (None: no
    /// monitor, or it had to be killed). Idempotent.
    pub fn close(&mut self) -> Option<ExitStatus> {
        if !self.closed {
            self.closed = true;
            for (i, a) in self.ports.agents.iter().enumerate() {
                let _ = a.sensing.send_copy(self.children.sealed(i, Sensing::stop(self.info.hash)));
                let _ = a.wake.notify();
            }
            self.children.stop_agents(AGENT_EXIT);
            self.bridge_figures = self.bridge.take().and_then(Bridge::finish);
            self.monitor_status = self.children.stop_monitor(MONITOR_EXIT);
        }
        self.monitor_status
    }
}

impl Drop for Session {
    fn drop(&mut self) {
        let _ = self.close();
        // Then the fields: the ports, the children (none left), and the
        // namespace, whose drop removes the run's files.
    }
}

#[cfg(test)]
mod tests;
