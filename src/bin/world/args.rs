//! The command line as clap reads it (the low-level layer, unchecked
//! flags): every flag of every `world` command. Each command
//! checks its own once, before anything starts, into the options it runs
//! with (`run::Plan`, `stress::options`, …); the flags of runs across hosts
//! are in `args_hosts`.

use std::path::PathBuf;

use clap::{Parser, Subcommand};
use safeswarm_world::falsify::config;

use super::args_hosts::{CertsArgs, JoinArgs, LinkArgs, StressRemoteArgs};
use super::choices::{Jitter, Mode, RtIdle, RtPlace, Safety, Wake};

/// The command line.
#[derive(Parser)]
#[command(name = "world", version, about = "The safeswarm world: truth, integration, sensing, and launching runs")]
pub struct Cli {
    /// The command.
    #[command(subcommand)]
    pub command: Command,
}

/// The commands.
#[derive(Subcommand)]
pub enum Command {
    /// Run a scenario (exit 0 clean, 3 violation, 4 degraded).
    Run(RunArgs),
    /// Stress the controller's timing: the real processes at a fixed rate, with
    /// injected agent delay (exit 0 clean, 3 violation, 4 degraded).
    Stress(StressArgs),
    /// Validate a scenario and estimate the κ that Assumption 1 needs (exit 0
    /// passes, 3 the scenario's κ fails somewhere in the region).
    Check(CheckArgs),
    /// Run a scenario in process once per actuator bound u_max and find the
    /// smallest that keeps it safe (exit 0; 3 when none of the list does).
    SweepUmax(SweepArgs),
    /// Search for unsafe runs: generated scenarios, adversarial nominal
    /// controllers, delays, silences, every safety mode; shrink each unsafe run to a
    /// file that reproduces it (exit 0 none found, 3 some).
    Falsify(FalsifyArgs),
    /// Run agents of a world on another host here, over Zenoh (that world
    /// runs with --listen and --remote); exit 0 when the run ended.
    Join(JoinArgs),
    /// Make the certificates of a TLS link between hosts: an authority and
    /// one folder per side (world, join, watch); prints their fingerprints.
    Certs(CertsArgs),
    /// Every agent's control at one instant, as JSON.
    Eval(EvalArgs),
    /// Run an MCAP recording again from the scenario and options it embeds
    /// and compare it tick by tick (exit 0 identical, 3 differ, 2 bad input).
    Replay(ReplayArgs),
}

/// The arguments of `world run`.
#[derive(clap::Args)]
pub struct RunArgs {
    /// The scenario file (TOML).
    pub scenario: PathBuf,
    /// Run the whole loop in this process instead of one process per agent.
    #[arg(long)]
    pub in_process: bool,
    /// Worker threads of the in-process per-agent sensing and control
    /// (default: every core; 1: sequential).
    #[arg(long, requires = "in_process", value_parser = clap::value_parser!(u16).range(1..=safeswarm_world::parallel::MAX_THREADS as i64))]
    pub threads: Option<u16>,
    /// Clock mode of a multi-process run.
    #[arg(long, value_enum, default_value_t = Mode::Lockstep)]
    pub mode: Mode,
    /// Tick rate of the real-time mode [Hz].
    #[arg(long)]
    pub rate_hz: Option<f64>,
    /// Override the scenario's duration [s].
    #[arg(long)]
    pub duration: Option<f64>,
    /// Override the scenario's tick [s].
    #[arg(long)]
    pub dt: Option<f64>,
    /// Write the recording: MCAP when FILE ends in .mcap, else CSV (and
    /// FILE.meta.json).
    #[arg(long, value_name = "FILE")]
    pub record: Option<PathBuf>,
    /// Write the summary JSON here (default: print it on stdout); a run that
    /// fails with exit 1 writes one too (verdict "failed", the reason under
    /// "error").
    #[arg(long)]
    pub summary: Option<PathBuf>,
    /// Also spawn a headless monitor.
    #[arg(long)]
    pub monitor: bool,
    /// Name scoping every iceoryx2 service (default: the scenario name); may
    /// begin with `-`.
    #[arg(long, allow_hyphen_values = true)]
    pub run_name: Option<String>,
    /// Apply the nominal controller alone (δ ≡ 0): the baseline.
    #[arg(long)]
    pub no_safety: bool,
    /// Respawn an agent whose process died; it rejoins at the next tick.
    #[arg(long)]
    pub restart_dead: bool,
    /// Lockstep: how long to wait for one agent's command before it is
    /// declared hung [ms] (default 1000).
    #[arg(long)]
    pub agent_timeout_ms: Option<u64>,
    /// Make agent I commit a fault (tests): I:F@TICK, F one of nan, hang, exit, hash, future, past.
    #[arg(long, hide = true)]
    pub inject: Vec<String>,
    /// Scale the scenario's generated placement to N agents.
    #[arg(long)]
    pub agents: Option<usize>,
    /// Measure the raw iceoryx2 floor over this many ticks first (printed on stderr).
    #[arg(long, default_value_t = 0)]
    pub floor_ticks: u64,
    /// Agents log every entity they receive into DIR/agent-I.csv (tests).
    #[arg(long, hide = true)]
    pub sensing_log_dir: Option<PathBuf>,
    /// Start PATH as every agent instead of the world's own agent (same
    /// arguments and key; relative to the current folder).
    #[arg(long, value_name = "PATH")]
    pub agent_bin: Option<PathBuf>,
    /// Safety mode, overriding the scenario's `[safety] mode` (default: the scenario's, else guarded).
    #[arg(long, value_enum)]
    pub safety: Option<Safety>,
    /// How a tick wakes the agents: one event per agent each way, or one
    /// futex wake for the world's own agents on this host (the others on
    /// their events); auto: futex when there is one such agent, else events.
    #[arg(long, value_enum, default_value_t = Wake::Auto)]
    pub wake: Wake,
    /// Reach the --remote agents through a bridge listening on tls/HOST:PORT
    /// (or tcp/ with --insecure-plaintext-link).
    #[arg(long, requires = "remote")]
    pub listen: Option<String>,
    /// Agents that run on other hosts (`world join` there), e.g. 4,5,6,7.
    #[arg(long, requires = "listen")]
    pub remote: Option<String>,
    #[command(flatten)]
    pub link: LinkArgs,
}

/// The arguments of `world stress`.
#[derive(clap::Args)]
pub struct StressArgs {
    /// The scenario file (TOML).
    pub scenario: PathBuf,
    /// Tick rate [Hz]; the scenario's dt becomes 1/rate unless --dt is given.
    #[arg(long)]
    pub rate_hz: f64,
    /// Scale the scenario's generated placement to N agents.
    #[arg(long)]
    pub agents: Option<usize>,
    /// Injected fixed compute delay per agent and tick [µs]; a list (0,100,500) sweeps.
    #[arg(long, value_delimiter = ',', default_value = "0")]
    pub delay_us: Vec<f64>,
    /// Injected jitter scale [µs], drawn per agent and tick.
    #[arg(long, default_value_t = 0.0)]
    pub jitter_us: f64,
    /// Jitter distribution: uniform on [0, J], or pareto (shape 2, scale J/2: mean J, heavy tail, capped at 100 J).
    #[arg(long, value_enum, default_value_t = Jitter::Uniform)]
    pub jitter: Jitter,
    /// Seed of the jitter (agent i draws from SEED + i).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Override the scenario's duration [s].
    #[arg(long)]
    pub duration: Option<f64>,
    /// Override dt [s] (default 1/rate).
    #[arg(long)]
    pub dt: Option<f64>,
    /// Length of the raw iceoryx2 floor measured before each run [s] (default: as long as the run; 0: none).
    #[arg(long)]
    pub floor_s: Option<f64>,
    #[command(flatten)]
    pub hosts: StressRemoteArgs,
    /// Ask for SCHED_FIFO, locked memory and CPU affinity for every process (a warning where refused).
    #[arg(long)]
    pub rt: bool,
    /// With --rt: the world alone on the first CPU and the agents on the others (apart), the agents on every
    /// CPU, the world's included (shared), everything on the first CPU (together), or as measured fastest for
    /// the run's N (auto: together up to 16 agents, else shared).
    #[arg(long, value_enum, default_value = "auto")]
    pub rt_place: RtPlace,
    /// With --rt: idle CPUs poll instead of halting (the kernel's CPU wake-up latency held at 0 µs through
    /// /dev/cpu_dma_latency for the run, as cyclictest does; needs root), or sleep as the machine chooses.
    #[arg(long, value_enum, default_value = "poll")]
    pub rt_idle: RtIdle,
    /// Print the report as JSON on stdout (one object; a sweep: the rows under "rows").
    #[arg(long)]
    pub json: bool,
    /// Name scoping every iceoryx2 service (default: stress-SCENARIO); may
    /// begin with `-`.
    #[arg(long, allow_hyphen_values = true)]
    pub run_name: Option<String>,
    /// Safety mode, overriding the scenario's `[safety] mode` (default: the scenario's, else guarded).
    #[arg(long, value_enum)]
    pub safety: Option<Safety>,
    /// How a tick wakes the agents: one event per agent each way, or one
    /// futex wake for the world's own agents on this host (the others on
    /// their events); auto: futex when there is one such agent, else events.
    #[arg(long, value_enum, default_value_t = Wake::Auto)]
    pub wake: Wake,
}

/// The arguments of `world check`.
#[derive(clap::Args)]
pub struct CheckArgs {
    /// The scenario file (TOML).
    pub scenario: PathBuf,
    /// Speed bound of the region: ‖q_i‖, ‖q_j‖ ≤ V [m/s].
    #[arg(long, default_value_t = 1.0)]
    pub speed_bound: f64,
    /// Position bound of the region: ‖p_i‖ ≤ P [m] (default: the box
    /// holding every start and every safe disc, widened by r0).
    #[arg(long)]
    pub position_bound: Option<f64>,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
    /// Safety mode, overriding the scenario's `[safety] mode` (default: the scenario's, else guarded).
    #[arg(long, value_enum)]
    pub safety: Option<Safety>,
    /// Check the scenario at this tick [s], as `world run --dt` would run it.
    #[arg(long)]
    pub dt: Option<f64>,
    /// Check the scenario's placement scaled to N agents, as `--agents N` would run it.
    #[arg(long)]
    pub agents: Option<usize>,
}

/// The arguments of `world eval`.
#[derive(clap::Args)]
pub struct EvalArgs {
    /// The scenario file (TOML).
    pub scenario: PathBuf,
    /// The instant (STATE.json).
    #[arg(long)]
    pub state: PathBuf,
}

/// The arguments of `world replay`.
#[derive(clap::Args)]
pub struct ReplayArgs {
    /// The recording (MCAP, written by `world run --record FILE.mcap` or a monitor).
    pub recording: PathBuf,
    /// Compare up to this tick (default: the recording's last).
    #[arg(long, value_name = "TICK")]
    pub until: Option<u64>,
}

/// The arguments of `world sweep-umax`.
#[derive(clap::Args)]
pub struct SweepArgs {
    /// The scenario file (TOML).
    pub scenario: PathBuf,
    /// The actuator bounds u_max to run [m/s²], e.g. 5,10,20,50.
    #[arg(long, value_delimiter = ',', required = true)]
    pub values: Vec<f64>,
    /// Safety mode, overriding the scenario's `[safety] mode`.
    #[arg(long, value_enum)]
    pub safety: Option<Safety>,
    /// Override the scenario's duration [s].
    #[arg(long)]
    pub duration: Option<f64>,
    /// Override the scenario's tick [s].
    #[arg(long)]
    pub dt: Option<f64>,
    /// Print the report as JSON.
    #[arg(long)]
    pub json: bool,
}

/// The arguments of `world falsify`.
#[derive(clap::Args)]
pub struct FalsifyArgs {
    /// Cases to draw: each a scenario, an adversary, a delay and a longest
    /// silence, run once in every mode.
    #[arg(long, default_value_t = config::DEFAULT_RUNS, conflicts_with = "reproduce")]
    pub runs: usize,
    /// The seed of every draw (the same seed gives the same campaign).
    #[arg(long, default_value_t = config::DEFAULT_SEED, conflicts_with = "reproduce")]
    pub seed: u64,
    /// Safety modes, comma-separated (default: every mode).
    #[arg(long, value_delimiter = ',', value_name = "MODE[,MODE...]")]
    pub safety: Option<Vec<String>>,
    /// Mean delays of the agents' samples [ms], comma-separated; jitter ±50 %
    /// (default 0,5,20,100; with --reproduce one, default 0).
    #[arg(long, value_delimiter = ',', value_name = "MS[,MS...]", allow_negative_numbers = true)]
    pub delay_ms: Option<Vec<f64>>,
    /// Longest silences of an agent [ms], comma-separated: an agent that
    /// answers a tick may miss the next ones, up to this long, its last
    /// command in force (default 0,100; with --reproduce one, default 0).
    #[arg(long, value_delimiter = ',', value_name = "MS[,MS...]", allow_negative_numbers = true)]
    pub silence_ms: Option<Vec<f64>>,
    /// Worker threads (default: every core).
    #[arg(long, conflicts_with = "reproduce")]
    pub threads: Option<usize>,
    /// Folder of the counterexample files (created when needed).
    #[arg(long, default_value = config::DEFAULT_OUT, conflicts_with = "reproduce")]
    pub out: PathBuf,
    /// Print the report as JSON.
    #[arg(long)]
    pub json: bool,
    /// Each run's duration [s].
    #[arg(long, default_value_t = config::DEFAULT_DURATION, conflicts_with = "reproduce")]
    pub duration: f64,
    /// Run one counterexample file (exit 3 when unsafe, 0 when safe).
    #[arg(long, value_name = "FILE")]
    pub reproduce: Option<PathBuf>,
    /// With --reproduce: the adversary SPEC, e.g. chase:mag=20:seed=3 (default own).
    #[arg(long, requires = "reproduce", value_name = "SPEC")]
    pub nominal: Option<String>,
}

impl Command {
    /// Whether the command runs one process per agent: those stop cleanly
    /// on SIGINT, SIGTERM and SIGHUP; the rest (in-process runs, check,
    /// eval, …) keep the default and end at once.
    #[must_use]
    pub fn is_multi_process(&self) -> bool {
        matches!(self, Command::Run(a) if !a.in_process) || matches!(self, Command::Stress(_))
    }
}

#[cfg(test)]
mod tests {
    use clap::CommandFactory;

    use super::Cli;

    /// `world run --help` says a recording may be MCAP (issue 30, item 6).
    #[test]
    fn the_help_of_record_says_a_recording_may_be_mcap() {
        let mut cli = Cli::command();
        let run = cli.find_subcommand_mut("run").expect("run").render_help().to_string();
        assert!(run.contains("--record <FILE>") && run.contains("MCAP when FILE ends in .mcap"), "{run}");
    }
}
