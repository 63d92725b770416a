//! The values a flag chooses among (`--mode`, `--safety`, `--wake`, …) as
//! clap reads them, each turned into the library's own type; and the one
//! place where the flags that change a scenario become its [`Overrides`].

use clap::ValueEnum;
use safeswarm_control::sampled::SafetyMode;
use safeswarm_os::idle::Idle;
use safeswarm_os::rt::Placement;
use safeswarm_scenario::Scenario;
use safeswarm_wire::messages::{self, JitterKind};
use safeswarm_wire::run_info::Overrides;
use safeswarm_wire::wake::WakePath;

/// `--mode`: the clock of a multi-process run.
#[derive(Clone, Copy, ValueEnum, PartialEq, Eq, Debug)]
pub enum Mode {
    /// The world waits for every command (deterministic).
    Lockstep,
    /// A fixed tick rate; late commands are replaced by the last one.
    Realtime,
}

impl Mode {
    /// The run mode as the wire names it.
    #[must_use]
    pub fn wire(self) -> messages::Mode {
        match self {
            Mode::Lockstep => messages::Mode::Lockstep,
            Mode::Realtime => messages::Mode::Realtime,
        }
    }
}

/// `--jitter`: the distribution of a stress run's injected jitter.
#[derive(Clone, Copy, ValueEnum, PartialEq, Eq, Debug)]
pub enum Jitter {
    /// Uniform on [0, J].
    Uniform,
    /// Pareto, shape 2, scale J/2 (mean J), capped at 100 J.
    Pareto,
}

impl Jitter {
    /// The distribution as the wire names it.
    #[must_use]
    pub fn kind(self) -> JitterKind {
        match self {
            Jitter::Uniform => JitterKind::Uniform,
            Jitter::Pareto => JitterKind::Pareto,
        }
    }
}

/// `--safety`: the safety mode, overriding the scenario's.
#[derive(Clone, Copy, ValueEnum, PartialEq, Eq, Debug)]
pub enum Safety {
    /// The paper's δ (21).
    Paper,
    /// The sampled-time δ (docs/design.md §15).
    Sampled,
    /// The braking guard (docs/design.md §21; the default of a scenario that names none).
    Guarded,
}

impl Safety {
    /// The mode as the controller names it.
    #[must_use]
    pub fn mode(self) -> SafetyMode {
        match self {
            Safety::Paper => SafetyMode::Paper,
            Safety::Sampled => SafetyMode::Sampled,
            Safety::Guarded => SafetyMode::Guarded,
        }
    }
}

/// `--wake`: how a tick wakes the agents and the world.
#[derive(Clone, Copy, ValueEnum, PartialEq, Eq, Debug)]
pub enum Wake {
    /// The futex path for the world's own agents on this host (the others
    /// on their events), the events path when there is none.
    Auto,
    /// One iceoryx2 event per agent each way.
    Events,
    /// One futex wake for every agent, one for the world.
    Futex,
}

impl Wake {
    /// The wake path of a run of `scenario` as the wire names it;
    /// `agent_bin`: `--agent-bin` was given, `remote`: the agents of
    /// `--remote`.
    #[must_use]
    pub fn path(self, scenario: &Scenario, agent_bin: bool, remote: &[usize]) -> WakePath {
        match self {
            Wake::Auto => safeswarm_world::runtime::auto_wake_path(scenario, agent_bin, remote),
            Wake::Events => WakePath::Events,
            Wake::Futex => WakePath::Futex,
        }
    }
}

/// `--rt-place`: where real time puts the agents relative to the world.
#[derive(Clone, Copy, ValueEnum, PartialEq, Eq, Debug)]
pub enum RtPlace {
    /// As measured fastest for the run's N on this machine's CPUs: together up to 16 agents, else shared.
    Auto,
    /// The world alone on the first CPU, the agents on the others.
    Apart,
    /// The agents on every CPU, the world's included (the world outranks them).
    Shared,
    /// The world and every agent on the first CPU.
    Together,
}

impl RtPlace {
    /// The placement of `n_agents` as the OS layer names it.
    #[must_use]
    pub fn placement(self, n_agents: usize) -> Placement {
        match self {
            RtPlace::Auto => safeswarm_os::rt::auto(safeswarm_os::rt::available_cpus().len(), n_agents),
            RtPlace::Apart => Placement::Apart,
            RtPlace::Shared => Placement::Shared,
            RtPlace::Together => Placement::Together,
        }
    }
}

/// `--rt-idle`.
#[derive(Clone, Copy, ValueEnum)]
pub enum RtIdle {
    /// Idle CPUs poll: the run holds the kernel's CPU wake-up latency at 0 µs.
    Poll,
    /// Idle CPUs sleep in whatever states the machine chooses.
    Sleep,
}

impl RtIdle {
    /// What idle CPUs do, as the OS layer names it.
    #[must_use]
    pub fn idle(self) -> Idle {
        match self {
            RtIdle::Poll => Idle::Poll,
            RtIdle::Sleep => Idle::Sleep,
        }
    }
}

/// The flags that change a scenario (`--duration`, `--dt`, `--agents`,
/// `--safety`), as the scenario's resolution takes them (the wake path is
/// set after it: [`Wake::path`] reads the resolved scenario). A
/// stress run's are `safeswarm_world::stress::overrides` (its dt follows
/// the rate).
#[must_use]
pub fn overrides(duration: Option<f64>, dt: Option<f64>, agents: Option<usize>, safety: Option<Safety>) -> Overrides {
    Overrides { duration, dt, agents, safety_mode: safety.map(Safety::mode), wake: WakePath::Events }
}
