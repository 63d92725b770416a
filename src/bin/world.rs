//! `world`: runs, checks and evaluates scenarios (docs/runtime.md §1). Started under
//! the name `agent` or `monitor` it is that program: a run launches its
//! children as this executable, so it needs no other binary.
#![forbid(unsafe_code)]

/// `eprintln!` that never panics on a closed or full stderr (see
/// `safeswarm_os::stderr`); it shadows std's in this whole crate.
macro_rules! eprintln {
    ($($arg:tt)*) => {
        safeswarm_os::quiet_eprintln!($($arg)*)
    };
}

use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand, ValueEnum};
use safeswarm_control::assumption::SearchBudget;
use safeswarm_os::stdout::StdoutClosed;
use safeswarm_scenario::LoadError;
use safeswarm_scenario::Scenario;
use safeswarm_scenario::state_file::Snapshot;
use safeswarm_scenario::state_file::StateFileError;
use safeswarm_verify::record::RecordError;
use safeswarm_wire::RunName;
use safeswarm_wire::exit::{self, HasExitCode};
use safeswarm_wire::messages;
use safeswarm_wire::run_info::Overrides;
use safeswarm_world::runtime::{self, MultiOptions, RunError};
use safeswarm_world::{Outcome, check, eval, inprocess, stress};

#[path = "world/bounds.rs"]
mod bounds;
#[path = "world/failed.rs"]
mod failed;
#[path = "world/falsify.rs"]
mod falsify;
#[path = "world/hosts.rs"]
mod hosts;
#[path = "world/sweep.rs"]
mod sweep;

#[derive(Parser)]
#[command(name = "world", version, about = "The safeswarm world: truth, integration, sensing, and launching runs")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Clone, Copy, ValueEnum, PartialEq, Eq, Debug)]
enum Mode {
    /// The world waits for every command (deterministic).
    Lockstep,
    /// A fixed tick rate; late commands are replaced by the last one.
    Realtime,
}

#[derive(Clone, Copy, ValueEnum, PartialEq, Eq, Debug)]
enum Jitter {
    /// Uniform on [0, J].
    Uniform,
    /// Pareto, shape 2, scale J/2 (mean J), capped at 100 J.
    Pareto,
}

#[derive(Clone, Copy, ValueEnum, PartialEq, Eq, Debug)]
enum Safety {
    /// The paper's δ (21).
    Paper,
    /// The sampled-time δ (docs/design.md §15).
    Sampled,
    /// The braking guard (docs/design.md §21; the default of a scenario that names none).
    Guarded,
}

impl Safety {
    fn mode(self) -> safeswarm_control::sampled::SafetyMode {
        match self {
            Safety::Paper => safeswarm_control::sampled::SafetyMode::Paper,
            Safety::Sampled => safeswarm_control::sampled::SafetyMode::Sampled,
            Safety::Guarded => safeswarm_control::sampled::SafetyMode::Guarded,
        }
    }
}

/// `--wake`: how a tick wakes the agents and the world.
#[derive(Clone, Copy, ValueEnum, PartialEq, Eq, Debug)]
enum Wake {
    /// One iceoryx2 event per agent each way.
    Events,
    /// One futex wake for every agent, one for the world.
    Futex,
}

impl Wake {
    fn path(self) -> safeswarm_wire::wake::WakePath {
        match self {
            Wake::Events => safeswarm_wire::wake::WakePath::Events,
            Wake::Futex => safeswarm_wire::wake::WakePath::Futex,
        }
    }
}

/// `--rt-place`: where real time puts the agents relative to the world.
#[derive(Clone, Copy, ValueEnum, PartialEq, Eq, Debug)]
enum RtPlace {
    /// The world alone on the first CPU, the agents on the others.
    Apart,
    /// The agents on every CPU, the world's included (the world outranks them).
    Shared,
    /// The world and every agent on the first CPU.
    Together,
}

/// `--rt-idle`.
#[derive(Clone, Copy, ValueEnum)]
enum RtIdle {
    /// Idle CPUs poll: the run holds the kernel's CPU wake-up latency at 0 µs.
    Poll,
    /// Idle CPUs sleep in whatever states the machine chooses.
    Sleep,
}

impl RtIdle {
    fn idle(self) -> safeswarm_os::idle::Idle {
        use safeswarm_os::idle::Idle;
        match self {
            RtIdle::Poll => Idle::Poll,
            RtIdle::Sleep => Idle::Sleep,
        }
    }
}

impl RtPlace {
    fn placement(self) -> safeswarm_os::rt::Placement {
        use safeswarm_os::rt::Placement;
        match self {
            RtPlace::Apart => Placement::Apart,
            RtPlace::Shared => Placement::Shared,
            RtPlace::Together => Placement::Together,
        }
    }
}

#[derive(Subcommand)]
enum Command {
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
    SweepUmax(sweep::SweepArgs),
    /// Search for unsafe runs: generated scenarios, adversarial nominal
    /// controllers, delays, every safety mode; shrink each unsafe run to a
    /// file that reproduces it (exit 0 none found, 3 some).
    Falsify(falsify::FalsifyArgs),
    /// Run agents of a world on another host here, over Zenoh (that world
    /// runs with --listen and --remote); exit 0 when the run ended.
    Join(hosts::JoinArgs),
    /// Make the certificates of a TLS link between hosts: an authority and
    /// one folder per side (world, join, watch); prints their fingerprints.
    Certs(hosts::CertsArgs),
    /// Every agent's control at one instant, as JSON.
    Eval {
        /// The scenario file (TOML).
        scenario: PathBuf,
        /// The instant (STATE.json).
        #[arg(long)]
        state: PathBuf,
    },
}

/// The arguments of `world run`.
#[derive(clap::Args)]
struct RunArgs {
    /// The scenario file (TOML).
    scenario: PathBuf,
    /// Run the whole loop in this process instead of one process per agent.
    #[arg(long)]
    in_process: bool,
    /// Worker threads of the in-process per-agent sensing and control
    /// (default: every core; 1: sequential).
    #[arg(long, requires = "in_process", value_parser = clap::value_parser!(u16).range(1..=safeswarm_world::parallel::MAX_THREADS as i64))]
    threads: Option<u16>,
    /// Clock mode of a multi-process run.
    #[arg(long, value_enum, default_value_t = Mode::Lockstep)]
    mode: Mode,
    /// Tick rate of the real-time mode [Hz].
    #[arg(long)]
    rate_hz: Option<f64>,
    /// Override the scenario's duration [s].
    #[arg(long)]
    duration: Option<f64>,
    /// Override the scenario's tick [s].
    #[arg(long)]
    dt: Option<f64>,
    /// Write the recording CSV (and FILE.meta.json).
    #[arg(long)]
    record: Option<PathBuf>,
    /// Write the summary JSON here (default: print it on stdout); a run that
    /// fails with exit 1 writes one too (verdict "failed", the reason under
    /// "error").
    #[arg(long)]
    summary: Option<PathBuf>,
    /// Also spawn a headless monitor.
    #[arg(long)]
    monitor: bool,
    /// Name scoping every iceoryx2 service (default: the scenario name); may
    /// begin with `-`.
    #[arg(long, allow_hyphen_values = true)]
    run_name: Option<String>,
    /// Apply the nominal controller alone (δ ≡ 0): the baseline.
    #[arg(long)]
    no_safety: bool,
    /// Respawn an agent whose process died; it rejoins at the next tick.
    #[arg(long)]
    restart_dead: bool,
    /// Lockstep: how long to wait for one agent's command before it is
    /// declared hung [ms] (default 1000).
    #[arg(long)]
    agent_timeout_ms: Option<u64>,
    /// Make agent I commit a fault (tests): I:F@TICK, F one of nan, hang, exit, hash, future, past.
    #[arg(long, hide = true)]
    inject: Vec<String>,
    /// Scale the scenario's generated placement to N agents.
    #[arg(long)]
    agents: Option<usize>,
    /// Measure the raw iceoryx2 floor over this many ticks first (printed on stderr).
    #[arg(long, default_value_t = 0)]
    floor_ticks: u64,
    /// Agents log every entity they receive into DIR/agent-I.csv (tests).
    #[arg(long, hide = true)]
    sensing_log_dir: Option<PathBuf>,
    /// Start PATH as every agent instead of the world's own agent (same
    /// arguments and key; relative to the current folder).
    #[arg(long, value_name = "PATH")]
    agent_bin: Option<PathBuf>,
    /// Safety mode, overriding the scenario's `[safety] mode` (default: the scenario's, else guarded).
    #[arg(long, value_enum)]
    safety: Option<Safety>,
    /// How a tick wakes the agents: one event per agent each way, or one
    /// futex wake for all (needs the world's own agents).
    #[arg(long, value_enum, default_value_t = Wake::Events)]
    wake: Wake,
    /// Reach the --remote agents through a bridge listening on tls/HOST:PORT
    /// (or tcp/ with --insecure-plaintext-link).
    #[arg(long, requires = "remote")]
    listen: Option<String>,
    /// Agents that run on other hosts (`world join` there), e.g. 4,5,6,7.
    #[arg(long, requires = "listen")]
    remote: Option<String>,
    #[command(flatten)]
    link: hosts::LinkArgs,
}

/// The arguments of `world stress`.
#[derive(clap::Args)]
struct StressArgs {
    /// The scenario file (TOML).
    scenario: PathBuf,
    /// Tick rate [Hz]; the scenario's dt becomes 1/rate unless --dt is given.
    #[arg(long)]
    rate_hz: f64,
    /// Scale the scenario's generated placement to N agents.
    #[arg(long)]
    agents: Option<usize>,
    /// Injected fixed compute delay per agent and tick [µs]; a list (0,100,500) sweeps.
    #[arg(long, value_delimiter = ',', default_value = "0")]
    delay_us: Vec<f64>,
    /// Injected jitter scale [µs], drawn per agent and tick.
    #[arg(long, default_value_t = 0.0)]
    jitter_us: f64,
    /// Jitter distribution: uniform on [0, J], or pareto (shape 2, scale J/2: mean J, heavy tail, capped at 100 J).
    #[arg(long, value_enum, default_value_t = Jitter::Uniform)]
    jitter: Jitter,
    /// Seed of the jitter (agent i draws from SEED + i).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Override the scenario's duration [s].
    #[arg(long)]
    duration: Option<f64>,
    /// Override dt [s] (default 1/rate).
    #[arg(long)]
    dt: Option<f64>,
    /// Length of the raw iceoryx2 floor measured before each run [s] (default: as long as the run; 0: none).
    #[arg(long)]
    floor_s: Option<f64>,
    #[command(flatten)]
    hosts: hosts::StressRemoteArgs,
    /// Ask for SCHED_FIFO, locked memory and CPU affinity for every process (a warning where refused).
    #[arg(long)]
    rt: bool,
    /// With --rt: the world alone on the first CPU and the agents on the others (apart), the agents on every
    /// CPU, the world's included (shared), or everything on the first CPU (together).
    #[arg(long, value_enum, default_value = "apart")]
    rt_place: RtPlace,
    /// With --rt: idle CPUs poll instead of halting (the kernel's CPU wake-up latency held at 0 µs through
    /// /dev/cpu_dma_latency for the run, as cyclictest does; needs root), or sleep as the machine chooses.
    #[arg(long, value_enum, default_value = "poll")]
    rt_idle: RtIdle,
    /// Print the report as JSON on stdout (one object; a sweep: the rows under "rows").
    #[arg(long)]
    json: bool,
    /// Name scoping every iceoryx2 service (default: stress-SCENARIO); may
    /// begin with `-`.
    #[arg(long, allow_hyphen_values = true)]
    run_name: Option<String>,
    /// Safety mode, overriding the scenario's `[safety] mode` (default: the scenario's, else guarded).
    #[arg(long, value_enum)]
    safety: Option<Safety>,
    /// How a tick wakes the agents: one event per agent each way, or one
    /// futex wake for all (needs the world's own agents).
    #[arg(long, value_enum, default_value_t = Wake::Events)]
    wake: Wake,
}

/// The arguments of `world check`.
#[derive(clap::Args)]
struct CheckArgs {
    /// The scenario file (TOML).
    scenario: PathBuf,
    /// Speed bound of the region: ‖q_i‖, ‖q_j‖ ≤ V [m/s].
    #[arg(long, default_value_t = 1.0)]
    speed_bound: f64,
    /// Position bound of the region: ‖p_i‖ ≤ P [m] (default: the box
    /// holding every start and every safe disc, widened by r0).
    #[arg(long)]
    position_bound: Option<f64>,
    /// Print JSON.
    #[arg(long)]
    json: bool,
    /// Safety mode, overriding the scenario's `[safety] mode` (default: the scenario's, else guarded).
    #[arg(long, value_enum)]
    safety: Option<Safety>,
    /// Check the scenario at this tick [s], as `world run --dt` would run it.
    #[arg(long)]
    dt: Option<f64>,
    /// Check the scenario's placement scaled to N agents, as `--agents N` would run it.
    #[arg(long)]
    agents: Option<usize>,
}

/// The world's entry point (also that of a user's binary built on it):
/// started as `agent` or `monitor` (argv[0]) it is that program.
#[must_use]
pub fn main() -> ExitCode {
    match std::env::args_os().next().as_deref().map(std::path::Path::new).and_then(std::path::Path::file_name) {
        Some(n) if n == "agent" => return safeswarm::agent::main(),
        Some(n) if n == "monitor" => return safeswarm::monitor::main(),
        _ => {}
    }

    let cli = Cli::parse();
    // Multi-process runs stop cleanly on SIGINT, SIGTERM and SIGHUP; the
    // rest (in-process runs, check, eval) keep the default: they end at once.
    let multi_process =
        matches!(&cli.command, Command::Run(a) if !a.in_process) || matches!(cli.command, Command::Stress(_));
    if multi_process && let Err(e) = safeswarm_os::signals::install() {
        eprintln!("world: error: installing the signal handlers: {e}");
        return ExitCode::from(exit::RUNTIME);
    }
    match run(cli) {
        Ok(code) => code,
        Err(e @ WorldError::Stdout(_)) => {
            // `| head` and the like: say so in one line.
            eprintln!("world: {e}");
            ExitCode::from(e.exit_code())
        }
        Err(e) => {
            // Every message capped: a user's value can be any length. The
            // longest message is a scenario's problem list (a heading, 10
            // problems, "… and N more").
            eprintln!("world: error: {}", safeswarm_scenario::error::cap(&e.to_string(), 12, 400));
            ExitCode::from(e.exit_code())
        }
    }
}

/// A bad command line that clap cannot see (exit 2).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
struct UsageError(String);

/// Why a `world` command failed; its exit code is [`HasExitCode::exit_code`].
#[derive(Debug, thiserror::Error)]
enum WorldError {
    /// A bad command line (exit 2).
    #[error(transparent)]
    Usage(#[from] UsageError),
    /// A flag out of its bounds (exit 2).
    #[error(transparent)]
    Bound(#[from] bounds::BoundError),
    /// A bad scenario file (exit 2).
    #[error(transparent)]
    Load(#[from] LoadError),
    /// A bad state file (exit 2).
    #[error(transparent)]
    State(#[from] StateFileError),
    /// A multi-process run failed (exit 2 for a run name in use).
    #[error(transparent)]
    Run(#[from] RunError),
    /// `world join` could not start the bridge.
    #[error(transparent)]
    Join(#[from] hosts::JoinError),
    /// A stress test failed.
    #[error(transparent)]
    Stress(#[from] stress::StressError),
    /// A u_max sweep failed.
    #[error(transparent)]
    Sweep(#[from] safeswarm_world::sweep::SweepError),
    /// `world falsify` failed.
    #[error(transparent)]
    Falsify(#[from] safeswarm_world::falsify::FalsifyError),
    /// The recording could not be written.
    #[error(transparent)]
    Record(#[from] RecordError),
    /// An in-process run failed (exit 2 for a thread count out of bounds).
    #[error(transparent)]
    InProcess(#[from] inprocess::InProcessError),
    /// Stdout is closed.
    #[error(transparent)]
    Stdout(#[from] StdoutClosed),
    /// A report could not be encoded.
    #[error("encoding {what} as JSON: {source}")]
    Json {
        /// Which report.
        what: &'static str,
        /// serde's reason.
        source: serde_json::Error,
    },
    /// The summary file could not be written.
    #[error("writing the summary {}: {source}", path.display())]
    Summary {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
}

impl HasExitCode for WorldError {
    fn exit_code(&self) -> u8 {
        match self {
            WorldError::Usage(_) | WorldError::Bound(_) => exit::USAGE,
            WorldError::Load(e) => e.exit_code(),
            WorldError::State(e) => e.exit_code(),
            WorldError::Run(e) => e.exit_code(),
            WorldError::InProcess(e) => e.exit_code(),
            WorldError::Stress(e) => e.exit_code(),
            WorldError::Sweep(e) => e.exit_code(),
            WorldError::Falsify(e) => e.exit_code(),
            WorldError::Stdout(e) => e.exit_code(),
            WorldError::Record(_) | WorldError::Join(_) | WorldError::Json { .. } | WorldError::Summary { .. } => {
                exit::RUNTIME
            }
        }
    }
}

/// The error of encoding `what` as JSON.
fn json_error(what: &'static str) -> impl FnOnce(serde_json::Error) -> WorldError {
    move |source| WorldError::Json { what, source }
}

fn run(cli: Cli) -> Result<ExitCode, WorldError> {
    match cli.command {
        Command::Run(args) => run_cmd(args),
        Command::Stress(args) => stress_cmd(args),
        Command::Check(args) => check_cmd(args),
        Command::Join(args) => hosts::join_cmd(&args),
        Command::Certs(args) => hosts::certs_cmd(&args),
        Command::SweepUmax(args) => sweep::sweep_cmd(args),
        Command::Falsify(args) => falsify::falsify_cmd(args),
        Command::Eval { scenario, state } => {
            let sc = Scenario::load(&scenario)?;
            let instant = Snapshot::load(&state, &sc)?;
            let e = eval::evaluate(&sc, &instant);
            safeswarm_os::stdout::print(
                &serde_json::to_string_pretty(&e).map_err(json_error("the evaluation"))?,
                "the evaluation",
            )?;
            Ok(ExitCode::SUCCESS)
        }
    }
}

/// `--in-process` with a flag of multi-process runs is a bad command line.
fn refuse_multi_process_flags(a: &RunArgs) -> Result<(), UsageError> {
    if a.mode == Mode::Realtime
        || a.rate_hz.is_some()
        || a.monitor
        || a.run_name.is_some()
        || a.restart_dead
        || a.agent_timeout_ms.is_some()
        || !a.inject.is_empty()
        || a.sensing_log_dir.is_some()
        || a.floor_ticks > 0
        || a.wake != Wake::Events
        || a.listen.is_some()
    {
        return Err(UsageError(
            "--mode, --rate-hz, --monitor, --run-name, --restart-dead, --agent-timeout-ms, \
             --floor-ticks, --wake, --listen and --remote apply to multi-process runs, not --in-process"
                .into(),
        ));
    }
    Ok(())
}

/// `world run`.
fn run_cmd(args: RunArgs) -> Result<ExitCode, WorldError> {
    if args.in_process {
        refuse_multi_process_flags(&args)?;
    }
    let RunArgs {
        scenario,
        in_process,
        threads,
        mode,
        rate_hz,
        duration,
        dt,
        record,
        summary,
        monitor,
        run_name,
        no_safety,
        restart_dead,
        agent_timeout_ms,
        inject,
        agents,
        floor_ticks,
        sensing_log_dir,
        agent_bin,
        safety,
        wake,
        listen,
        remote,
        link,
    } = args;
    let safety_mode = safety.map(Safety::mode);
    let sc = safeswarm_wire::run_info::resolve(
        &scenario,
        &Overrides { duration, dt, agents, safety_mode, wake: wake.path() },
    )?;
    outputs_writable(summary.as_ref(), record.as_ref(), monitor && !in_process)?;
    let started = std::time::Instant::now();
    // A run that started and failed (exit 1) still writes its summary; a
    // refused one (exit 2, bad input) writes nothing.
    let failure = |e: WorldError| {
        if e.exit_code() == exit::RUNTIME {
            failed::write(&sc.name, started, summary.as_deref(), &e);
        }
        e
    };
    let options = inprocess::RunOptions {
        safety: !no_safety,
        record,
        progress: std::io::stderr().is_terminal(),
        threads: threads.map(usize::from),
    };
    let (outcome, summ, bridge) = if in_process {
        let run = in_process_run(&sc, &options, agent_bin.as_deref()).map_err(failure)?;
        (run.outcome, run.summary, None)
    } else {
        let run = run_name_of(run_name.as_deref(), &sc.name)?;
        if mode == Mode::Lockstep && rate_hz.is_some() {
            return Err(UsageError("--rate-hz applies to --mode realtime".into()).into());
        }
        bounds::run(rate_hz, agent_timeout_ms, floor_ticks)?;
        let mut o = MultiOptions::new(run);
        o.mode = wire_mode(mode);
        o.rate_hz = rate_hz;
        o.safety = !no_safety;
        o.record = options.record.clone();
        o.progress = options.progress;
        o.overrides = Overrides { duration, dt, agents, safety_mode, wake: wake.path() };
        o.floor_ticks = floor_ticks;
        o.restart_dead = restart_dead;
        o.sensing_log_dir = sensing_log_dir;
        o.agent_bin = agent_bin
            .map(|b| safeswarm_scenario::program::agent_program(std::path::Path::new(""), &b))
            .transpose()
            .map_err(|rule| UsageError(format!("--agent-bin: {rule}")))?;
        o.agent_faults = parse_injections(&inject, sc.system.n_agents())?;
        if let Some(ms) = agent_timeout_ms {
            o.agent_timeout = std::time::Duration::from_millis(ms);
        }
        o.remote = hosts::remote_of(listen, remote.as_deref(), &link, &o.exe, sc.system.n_agents())?;
        if monitor {
            o.monitor = Some(summary.as_ref().map(|p| p.with_extension("monitor.json")));
        }
        let (outcome, summ, timing) = runtime::run_multi_process(&sc, &o).map_err(|e| failure(e.into()))?;
        print_timing(&timing);
        (outcome, summ, runtime::bridge_figures(&timing))
    };
    report(&summ, bridge, outcome, summary.as_ref())
}

/// `world run --in-process`: the run, and how it used its threads (stderr).
fn in_process_run(
    sc: &safeswarm_scenario::Scenario,
    options: &inprocess::RunOptions,
    agent_bin: Option<&std::path::Path>,
) -> Result<inprocess::InProcessRun, WorldError> {
    in_process_programs(sc, agent_bin)?;
    let run = inprocess::run_in_process(sc, options)?;
    print_parallel(&run);
    Ok(run)
}

/// `--run-name`, else the scenario's name made a run name.
fn run_name_of(given: Option<&str>, scenario: &str) -> Result<RunName, UsageError> {
    match given {
        Some(n) => RunName::new(n).map_err(|e| UsageError(e.to_string())),
        None => Ok(RunName::from_scenario(scenario)),
    }
}

/// The run mode as the wire names it.
fn wire_mode(mode: Mode) -> messages::Mode {
    match mode {
        Mode::Lockstep => messages::Mode::Lockstep,
        Mode::Realtime => messages::Mode::Realtime,
    }
}

/// How an in-process run used its threads (stderr).
fn print_parallel(run: &inprocess::InProcessRun) {
    eprintln!(
        "in-process: {} thread(s); {} of {} ticks sensed and controlled in parallel (from {} agents)",
        run.threads,
        run.parallel_ticks,
        run.summary.ticks,
        safeswarm_world::parallel::PARALLEL_MIN_AGENTS
    );
}

/// Every file `world run` will write can be written: the summary, the
/// recording and its sidecar, and an attached monitor's summary.
fn outputs_writable(
    summary: Option<&PathBuf>,
    record: Option<&PathBuf>,
    monitor: bool,
) -> Result<(), bounds::BoundError> {
    bounds::writable("--summary", summary.map(PathBuf::as_path))?;
    bounds::writable("--record", record.map(PathBuf::as_path))?;
    bounds::writable("--record", record.map(|r| bounds::meta_path(r)).as_deref())?;
    if monitor {
        bounds::writable("--summary", summary.map(|p| p.with_extension("monitor.json")).as_deref())?;
    }
    Ok(())
}

/// An in-process run computes every control itself: a program of the
/// agents' own (`--agent-bin`, `agent_bin`) needs its own processes.
fn in_process_programs(sc: &Scenario, agent_bin: Option<&std::path::Path>) -> Result<(), UsageError> {
    let own = sc.agent_bins.iter().position(Option::is_some);
    match (agent_bin, own) {
        (Some(_), _) => Err(UsageError("--agent-bin runs agents as their own processes, not --in-process".into())),
        (None, Some(i)) => Err(UsageError(format!(
            "{}: agents[{i}].agent_bin runs the agent as its own process, not --in-process",
            sc.source.display()
        ))),
        (None, None) => Ok(()),
    }
}

/// `world stress`.
fn stress_cmd(args: StressArgs) -> Result<ExitCode, WorldError> {
    let StressArgs {
        scenario,
        rate_hz,
        agents,
        delay_us,
        jitter_us,
        jitter,
        seed,
        duration,
        dt,
        floor_s,
        hosts,
        rt,
        rt_place,
        rt_idle,
        json,
        run_name,
        safety,
        wake,
    } = args;
    let mut o = stress::StressOptions {
        run: RunName::from_scenario("stress"),
        rate_hz,
        dt,
        agents,
        duration,
        delays_us: delay_us,
        jitter_us,
        jitter: match jitter {
            Jitter::Uniform => messages::JitterKind::Uniform,
            Jitter::Pareto => messages::JitterKind::Pareto,
        },
        seed,
        floor_s,
        rt,
        rt_place: rt_place.placement(),
        rt_idle: rt_idle.idle(),
        progress: std::io::stderr().is_terminal(),
        exe: None,
        remote: None,
        safety_mode: safety.map(Safety::mode),
        wake: wake.path(),
    };
    stress::validate(&o).map_err(|e| UsageError(e.to_string()))?;
    let sc = safeswarm_wire::run_info::resolve(&scenario, &stress::overrides(&o))?;
    o.remote = hosts::remote_of(
        hosts.listen,
        hosts.remote.as_deref(),
        &hosts.link,
        &std::env::current_exe().map_err(hosts::JoinError::OwnPath)?,
        sc.system.n_agents(),
    )?;
    stress::validate(&o).map_err(|e| UsageError(e.to_string()))?;
    o.run = match &run_name {
        Some(n) => RunName::new(n).map_err(|e| UsageError(e.to_string()))?,
        None => RunName::from_scenario(&format!("stress-{}", sc.name)),
    };
    let settings = o.delays_us.len();
    let report = stress::stress(&sc, &o, |k, d| {
        eprintln!("world stress: setting {}/{settings}: delay {d} µs, jitter {jitter_us} µs", k + 1);
    })?;
    if json {
        let text = match report.rows.as_slice() {
            [one] => serde_json::to_string_pretty(one).map_err(json_error("the stress report"))?,
            _ => serde_json::to_string_pretty(&report).map_err(json_error("the stress report"))?,
        };
        safeswarm_os::stdout::print(&text, "the stress report")?;
    } else {
        safeswarm_os::stdout::print(&print_stress(&report), "the stress report")?;
    }
    Ok(report.outcome().into())
}

/// `world check`.
fn check_cmd(args: CheckArgs) -> Result<ExitCode, WorldError> {
    let CheckArgs { scenario, speed_bound, position_bound, json, safety, dt, agents } = args;
    if !(speed_bound > 0.0 && speed_bound.is_finite()) {
        return Err(UsageError(format!("--speed-bound must be finite and > 0 (got {speed_bound})")).into());
    }
    if let Some(p) = position_bound
        && !(p > 0.0 && p.is_finite())
    {
        return Err(UsageError(format!("--position-bound must be finite and > 0 (got {p})")).into());
    }
    let overrides = safeswarm_wire::run_info::Overrides {
        duration: None,
        dt,
        agents,
        safety_mode: safety.map(Safety::mode),
        wake: safeswarm_wire::wake::WakePath::Events,
    };
    let sc = safeswarm_wire::run_info::resolve(&scenario, &overrides)?;
    let bounds = check::Bounds { speed: speed_bound, position: position_bound };
    let r = check::check(&sc, &bounds, &SearchBudget::default());
    let text =
        if json { serde_json::to_string_pretty(&r).map_err(json_error("the check report"))? } else { check_text(&r) };
    safeswarm_os::stdout::print(text.trim_end(), "the check report")?;
    Ok(if r.accepts() { ExitCode::SUCCESS } else { Outcome::Violated.into() })
}

/// `world check`'s report as text: the κ estimate, the tick bound, the Guarantee.
fn check_text(r: &check::CheckReport) -> String {
    let mut s = String::new();
    macro_rules! w {
        ($($t:tt)*) => {{
            s.push_str(&format!($($t)*));
            s.push('\n');
        }};
    }
    w!("{}: valid ({} agents, {} obstacles, {} ticks)", r.scenario, r.agents, r.obstacles, r.ticks);
    w!("Assumption 1 (16) over: {}", r.region);
    for e in &r.estimates {
        let need = match e.required_kappa {
            Some(k) => format!("κ > {k:.3}"),
            None if e.inconclusive => "inconclusive (no state on L_g B = 0 was sampled)".into(),
            None => "none (L_g B ≠ 0 throughout: holds vacuously)".into(),
        };
        let verdict = if e.passes { "passes" } else { "FAILS" };
        w!("  agent {} (class of {}), {}: {} → {}", e.agent, e.class_size, e.neighbor, need, verdict);
    }
    let kappa = if r.passes { "passes over the region" } else { "fails somewhere in the region (exit 3)" };
    w!("κ = {}: {}", r.kappa, kappa);
    let b = &r.dt_bound;
    w!(
        "tick bound (sampled condition, closing speed {:.3} m/s): dt ≤ {:.3e} s, delay ≤ {:.3e} s; dt = {} s {}",
        b.closing_speed,
        b.dt_max,
        b.delay_max,
        b.dt,
        if b.holds { "fits" } else { "EXCEEDS it (warning: one tick can cross a collision factor's band)" }
    );
    s + &guarantee_text(&r.guarantee)
}

/// The Guarantee's lines of `world check` (docs/design.md §21).
fn guarantee_text(g: &safeswarm_world::guarantee::GuaranteeReport) -> String {
    let verdict = if g.holds { "holds for any nominal controller" } else { "does not hold" };
    let mut s = format!(
        "guarantee (docs/design.md §21, mode {}; a = {} m/s², stopping segments ≤ {:.4} m, speeds ≤ {:.3} m/s): {verdict}\n",
        g.safety_mode, g.brake_accel, g.reach, g.speed_limit
    );
    for reason in &g.reasons {
        s.push_str(&format!("  {reason}\n"));
    }
    if g.safety_mode == "guarded" && !g.holds {
        s.push_str("outside the guarantee (exit 3)\n");
    }
    s
}

fn report(
    summary: &safeswarm_verify::Summary,
    bridge: Option<serde_json::Value>,
    outcome: Outcome,
    path: Option<&PathBuf>,
) -> Result<ExitCode, WorldError> {
    let text =
        serde_json::to_string_pretty(&hosts::WithBridge { summary, bridge }).map_err(json_error("the summary"))?;
    match path {
        Some(p) => std::fs::write(p, &text).map_err(|source| WorldError::Summary { path: p.clone(), source })?,
        None => safeswarm_os::stdout::print(&text, "the summary")?,
    }
    let f = |v: Option<f64>| v.map_or("-".into(), |x| format!("{x:.4}"));
    eprintln!(
        "{}: {} ticks, {:.2} s wall; min d agents {} obstacles {}; min c {}; min margin {} (where H > 0; undefined at {} ticks); max ‖u‖ {}; {} safety / {} certificate violations → {}",
        summary.scenario,
        summary.ticks,
        summary.wall_time,
        f(summary.min_agent_distance),
        f(summary.min_obstacle_distance),
        f(summary.min_c),
        f(summary.min_certificate_margin),
        summary.certificate_undefined_ticks,
        f(summary.max_control_norm),
        summary.safety_violations,
        summary.certificate_violations,
        summary.verdict
    );
    if let Some(r) = &summary.runaway {
        eprintln!("runaway: agent {:?} at tick {} (t = {:.3} s): {}", r.agents, r.tick, r.t, r.detail);
    }
    Ok(outcome.into())
}

/// `--inject I:FAULT` per agent.
fn parse_injections(inject: &[String], n: usize) -> Result<Vec<Option<String>>, UsageError> {
    let mut v = vec![None; n];
    for s in inject {
        let bad = || {
            UsageError(format!(
                "--inject {s:?}: expected AGENT:FAULT@TICK (FAULT: nan, hang, exit, hash, future, past)"
            ))
        };
        let (i, f) = s.split_once(':').ok_or_else(bad)?;
        let i: usize = i.parse().map_err(|_| bad())?;
        if i >= n {
            return Err(UsageError(format!("--inject {s:?}: the scenario has agents 0..{n}")));
        }
        f.parse::<safeswarm_agent::fault::Fault>().map_err(|e| UsageError(e.to_string()))?;
        v[i] = Some(f.to_owned());
    }
    Ok(v)
}

/// The run's round trip beside the raw floor's, on stderr.
fn print_timing(t: &runtime::Timing) {
    let line = |what: &str, l: &safeswarm_host::Latency| {
        let p = l.percentiles();
        eprintln!("{what:>22}: {p} µs ({} samples)", l.len());
        p
    };
    let run = line("round trip", &t.run.round_trip);
    if let Some(f) = &t.floor {
        let floor = line("raw iceoryx2 floor", &f.round_trip);
        if floor.p50 > 0.0 && floor.p99 > 0.0 {
            eprintln!(
                "{:>22}: p50 {:.2}x p99 {:.2}x (floor ticks over the period: {})",
                "ratio to the floor",
                run.p50 / floor.p50,
                run.p99 / floor.p99,
                t.floor_misses
            );
        }
    }
}

/// A stress setting's real-time grants, for people: the world's, each
/// agent's, what idle CPUs did, and what was refused.
fn rt_lines(rt: &runtime::RtReport) -> Vec<String> {
    let g = |who: &str, g: &safeswarm_os::rt::Grant| {
        format!("{who} {} priority {} on CPUs {:?}, {} KiB locked", g.policy, g.priority, g.cpus, g.locked_kib)
    };
    let mut lines = vec![format!("  real time ({}): {}", rt.placement, g("world", &rt.world))];
    lines.extend(rt.agents.iter().enumerate().map(|(i, a)| format!("             {}", g(&format!("agent {i}"), a))));
    let idle = &rt.idle;
    lines.push(match (&idle.refused, idle.held_us) {
        (Some(refused), _) => format!("  refused: {refused}"),
        (None, Some(us)) => format!(
            "  idle CPUs: {} (wake-up latency held at {us} µs, cpuidle driver {})",
            idle.asked,
            idle.driver.as_deref().unwrap_or("none")
        ),
        (None, None) => format!("  idle CPUs: {} (the machine's idle states)", idle.asked),
    });
    lines.extend(rt.world.refused.iter().map(|r| format!("  refused: {r}")));
    lines
}

/// The stress report for people (the text printed): one row per setting, then each setting's
/// stages, per-agent misses and real-time grants.
fn print_stress(r: &stress::StressReport) -> String {
    let mut s = String::new();
    macro_rules! w {
        ($($t:tt)*) => {{
            s.push_str(&format!($($t)*));
            s.push('\n');
        }};
    }
    w!("{}: stress at {} Hz, {} agents", r.scenario_name, r.rows[0].rate_hz, r.rows[0].agents);
    w!("{}", stress::TABLE_HEADER);
    for row in &r.rows {
        w!("{}", stress::table_row(row));
    }
    for row in &r.rows {
        w!("\ndelay {} µs (jitter {} µs, {}), stages [µs]:", row.delay_us, row.jitter_us, row.jitter);
        let s = &row.stages;
        let lines = [
            ("round trip", &s.round_trip),
            ("sense delivery", &s.sense_delivery),
            ("agent compute", &s.agent_compute),
            ("command delivery", &s.command_delivery),
            ("integration", &s.integration),
            ("tick lateness", &s.tick_lateness),
            ("tick-to-tick jitter", &s.tick_jitter),
        ];
        for (what, p) in lines {
            w!("  {what:>20}: {p}");
        }
        if let Some(f) = &row.floor {
            let p = &f.stages.round_trip;
            w!("  {:>20}: {p} ({} ticks, {} over the period)", "raw iceoryx2 floor", f.ticks, f.misses);
        }
        row.bridge.iter().flat_map(hosts::bridge_lines).for_each(|l| w!("{l}"));
        w!("  periods skipped by a late loop (re-phased): {}", row.stages.skipped_periods);
        let worst = row.misses.per_second.iter().max().copied().unwrap_or(0);
        w!(
            "  seconds without a miss: {} of {} complete; worst second: {worst} misses",
            row.misses.clean_seconds,
            row.misses.complete_seconds
        );
        w!(
            "  misses: {} of {} agent-ticks ({:.3} %); per agent {:?}",
            row.misses.total,
            row.misses.agent_ticks,
            100.0 * row.misses.fraction,
            row.misses.per_agent
        );
        row.rt.iter().flat_map(rt_lines).for_each(|l| w!("{l}"));
        w!("  verdict: {}", row.summary.verdict);
    }
    match r.first_unsafe_delay_us {
        Some(d) => w!("\nsafety or the certificate first broke at an injected delay of {d} µs"),
        None => w!("\nsafety and the certificate held at every setting"),
    }
    s.truncate(s.trim_end().len());
    s
}
