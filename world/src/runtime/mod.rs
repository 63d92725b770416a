//! `world run SCENARIO` without `--in-process` (docs/runtime.md §1): the world process
//! owns the truth and the sensing service; one `agent` process per agent
//! computes its control; monitors read the truth samples. Lockstep or
//! real-time clock.
//!
//! The pieces (docs/runtime.md §16): a [`Session`] owns the namespace, ports
//! and children; a [`waiter::Waiter`] is the one blocking call; each agent is
//! a [`agent_link::AgentLink`] whose commands [`agent_link::classify`] judges; the agent
//! processes are a [`crate::drive::Source`] for the one tick loop.

pub mod agent_link;
mod connect;
mod cpu_meter;
mod error;
mod floor;
mod gate;
mod hosts;
mod ports;
mod remote;
mod schedule;
mod sensing_wire;
mod session;
mod stages;
mod ticks;
mod timer;
pub mod waiter;

use std::path::PathBuf;
use std::time::Duration;

pub use cpu_meter::{CpuFigures, ThreadCpu};
pub use error::RunError;
pub use hosts::{BRIDGE_BIN, Bridge, BridgeMissing, Remote, bridge_beside, bridge_figures, spawn_watch};
pub use remote::auto_path as auto_wake_path;
use safeswarm_wire::RunName;
use safeswarm_wire::messages::Mode;
use safeswarm_wire::run_info::{Injection, Overrides};
use safeswarm_wire::wake::WakePath;
pub use schedule::Schedule;
pub use session::Session;
pub use stages::{Second, Stages, Timing};
pub use ticks::{RtReport, run_multi_process};
pub use timer::DeadlineTimer;

/// How long the world waits for every agent to connect by default.
pub const CONNECT_TIMEOUT: Duration = Duration::from_secs(20);
/// How long a lockstep world waits for one agent's command before it
/// declares the agent hung (default of `--agent-timeout-ms`).
pub const AGENT_TIMEOUT: Duration = Duration::from_secs(1);
/// Consecutive deadline misses after which a real-time world declares an
/// agent hung.
pub const HUNG_AFTER_MISSES: u32 = 200;

/// Options of a multi-process run.
#[derive(Debug, Clone)]
pub struct MultiOptions {
    /// Scopes every service.
    pub run: RunName,
    /// Lockstep or real-time.
    pub mode: Mode,
    /// Tick rate of the real-time mode [Hz] (default 1/dt).
    pub rate_hz: Option<f64>,
    /// Apply δ_i.
    pub safety: bool,
    /// `--record FILE.csv`.
    pub record: Option<PathBuf>,
    /// What made the run, carried by an MCAP recording (`world replay`).
    pub run_meta: Option<safeswarm_verify::record_run::RunMeta>,
    /// Progress bar on a terminal.
    pub progress: bool,
    /// Spawn a headless monitor writing its summary here (None: no monitor).
    pub monitor: Option<Option<PathBuf>>,
    /// Respawn dead agents.
    pub restart_dead: bool,
    /// Duration, dt and agent-count overrides (published to the agents).
    pub overrides: Overrides,
    /// Injected compute delay (stress).
    pub injection: Injection,
    /// Faults agents are told to commit (tests): `--inject` per agent.
    pub agent_faults: Vec<Option<String>>,
    /// Waiting for the agents to connect.
    pub connect_timeout: Duration,
    /// Lockstep: waiting for one command before the agent is hung.
    pub agent_timeout: Duration,
    /// The program of the children, started under the name `agent` or
    /// `monitor` (argv[0]; default: this executable, the `world` binary).
    pub exe: PathBuf,
    /// The program of every agent (`--agent-bin`, checked), before each
    /// agent's own `agent_bin` (None: the scenario's, else `exe`).
    pub agent_bin: Option<PathBuf>,
    /// Ticks of the raw iceoryx2 floor to run first (0: none).
    pub floor_ticks: u64,
    /// Agents log what they receive here (tests).
    pub sensing_log_dir: Option<PathBuf>,
    /// Ask for real-time scheduling, locked memory and CPU placement for the
    /// world and every agent (`stress --rt`).
    pub rt: bool,
    /// Where real time puts the agents (`stress --rt-place`).
    pub rt_place: safeswarm_os::rt::Placement,
    /// What idle CPUs do during a real-time run (`stress --rt-idle`).
    pub rt_idle: safeswarm_os::idle::Idle,
    /// Agents on other hosts, reached through a bridge (`--listen`, `--remote`).
    pub remote: Option<Remote>,
}

impl MultiOptions {
    /// Defaults for a run of `run`: lockstep, safety on, children run by the
    /// current executable.
    #[must_use]
    pub fn new(run: RunName) -> Self {
        let exe = std::env::current_exe().unwrap_or_else(|_| PathBuf::from("world"));
        Self {
            run,
            mode: Mode::Lockstep,
            rate_hz: None,
            safety: true,
            record: None,
            run_meta: None,
            progress: false,
            monitor: None,
            restart_dead: false,
            overrides: Overrides { duration: None, dt: None, agents: None, safety_mode: None, wake: WakePath::Events },
            injection: Injection::default(),
            agent_faults: Vec::new(),
            connect_timeout: CONNECT_TIMEOUT,
            agent_timeout: AGENT_TIMEOUT,
            exe,
            agent_bin: None,
            floor_ticks: 0,
            sensing_log_dir: None,
            rt: false,
            rt_place: safeswarm_os::rt::Placement::Apart,
            rt_idle: safeswarm_os::idle::Idle::Poll,
            remote: None,
        }
    }
}
