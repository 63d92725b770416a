//! `safeswarm-bridge`: mirrors a run's services between hosts over Zenoh
//! (docs/runtime.md §19). `world run --listen
//! --remote` starts `serve`; `world join` starts `join`; `monitor --connect`
//! starts `watch` (docs/runtime.md §21); `world certs` starts `certs`;
//! `probe` shows what a stranger gets from a port. Exit codes: 0 done,
//! 1 runtime failure (link lost, the world gone), 2 bad command line or an
//! id host A does not run remotely, 4 (join) an agent ended with a failure.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use clap::{Parser, Subcommand};
use safeswarm_bridge::{
    BridgeError, EXIT_DEGRADED, EXIT_RUNTIME, EXIT_USAGE, certs, join, link, probe, serve, tls, watch,
};
use safeswarm_scenario::capacity::MAX_AGENTS;
use safeswarm_wire::RunName;
use safeswarm_wire::remote::{LinkSecurity, PLAINTEXT_FLAG, parse_ids};

#[derive(Parser)]
#[command(name = "safeswarm-bridge", version, about = "Mirrors a safeswarm run's services between hosts over Zenoh")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Host A: stand in for the remote agents on the world's services
    /// (started by `world run --listen --remote`; keys on stdin).
    Serve(ServeArgs),
    /// Host B: join a run and start its agents here (started by `world join`).
    Join(JoinArgs),
    /// Any host: mirror a run's truth for a monitor here (started by
    /// `monitor --connect`; prints one line once the run's data is there).
    Watch(WatchArgs),
    /// Make the link's certificate authority and one certificate per side
    /// (started by `world certs`).
    Certs {
        /// A new (or empty) folder.
        dir: PathBuf,
        /// Host A's address or name as the joining sides dial it (repeat for several).
        #[arg(long = "host", required = true)]
        hosts: Vec<String>,
        /// Validity [days].
        #[arg(long, default_value_t = safeswarm_bridge::certs::DEFAULT_DAYS)]
        days: u32,
    },
    /// What a stranger gets from host A's port with the credentials given
    /// (one line of JSON).
    Probe(ProbeArgs),
}

/// The arguments of `serve`.
#[derive(clap::Args)]
struct ServeArgs {
    /// The run.
    #[arg(long)]
    run_name: String,
    /// tcp/HOST:PORT to listen on.
    #[arg(long)]
    listen: String,
    /// The agents that run on other hosts, e.g. 4,5,6,7.
    #[arg(long)]
    ids: String,
    /// Write the link's figures here (JSON) at the end.
    #[arg(long)]
    stats: Option<PathBuf>,
    #[command(flatten)]
    link: LinkArgs,
    #[command(flatten)]
    rt: RtArgs,
}

/// The arguments of `join`.
#[derive(clap::Args)]
struct JoinArgs {
    /// The run.
    #[arg(long)]
    run_name: String,
    /// tcp/HOST:PORT of host A's bridge.
    #[arg(long)]
    connect: String,
    /// The agents to run here, e.g. 4,5,6,7.
    #[arg(long)]
    ids: String,
    /// The agent program (started under the name `agent`).
    #[arg(long)]
    agent_exe: PathBuf,
    /// Start PATH as every agent here instead (same arguments and key).
    #[arg(long, value_name = "PATH")]
    agent_bin: Option<PathBuf>,
    /// This host's namespace for the run (default: the run's name).
    #[arg(long)]
    local_name: Option<String>,
    /// Waiting for host A's bridge [s].
    #[arg(long, default_value_t = 20.0)]
    connect_timeout_s: f64,
    /// How long host A's bridge may be gone before the agents here stop [s].
    #[arg(long, default_value_t = 10.0)]
    link_timeout_s: f64,
    /// Round trips of the raw link floor measured first.
    #[arg(long, default_value_t = 500)]
    floor_pings: u64,
    #[command(flatten)]
    link: LinkArgs,
    #[command(flatten)]
    rt: RtArgs,
}

/// Real time for a host's bridge (docs/runtime.md §19, "Real time").
#[derive(clap::Args)]
struct RtArgs {
    /// SCHED_FIFO at the bridge's priority (between the agents' and the
    /// world's) and locked memory; with `join`, the agents started here too.
    #[arg(long)]
    rt: bool,
    /// With --rt: the CPUs to run on, e.g. 1,3 (none: unchanged).
    #[arg(long, value_delimiter = ',', requires = "rt")]
    rt_cpus: Vec<usize>,
}

impl RtArgs {
    /// Asks for real time first, before any thread of the bridge exists
    /// (its threads inherit the policy and the CPUs); refusals are warnings.
    /// Whether the bridge got `SCHED_FIFO` (its agents may then have it
    /// too: below it, never above the bridge that carries their ticks).
    fn apply(&self) -> bool {
        if !self.rt {
            return false;
        }
        let g = safeswarm_os::rt::request(safeswarm_os::rt::BRIDGE_PRIORITY, &self.rt_cpus);
        for r in g.refused.iter().chain(&g.huge_code_refused) {
            eprintln!("safeswarm-bridge: warning: real time: {r}");
        }
        g.policy == "SCHED_FIFO"
    }
}

/// The arguments of `watch`.
#[derive(clap::Args)]
struct WatchArgs {
    /// The run, as host A names it.
    #[arg(long)]
    run_name: String,
    /// tcp/HOST:PORT of host A's bridge.
    #[arg(long)]
    connect: String,
    /// This host's namespace for the mirrored run.
    #[arg(long)]
    local_name: String,
    /// Waiting for host A's bridge [s].
    #[arg(long, default_value_t = 20.0)]
    connect_timeout_s: f64,
    /// How long host A's bridge may be gone before this bridge stops [s].
    #[arg(long, default_value_t = 10.0)]
    link_timeout_s: f64,
    #[command(flatten)]
    link: LinkArgs,
}

/// The arguments of `probe`.
#[derive(clap::Args)]
struct ProbeArgs {
    /// tls/HOST:PORT or tcp/HOST:PORT of host A's bridge.
    #[arg(long)]
    connect: String,
    /// A run name to try when none is learned from the link.
    #[arg(long)]
    run_name: Option<String>,
    /// Agents to ask keys for and forge commands of.
    #[arg(long, default_value = "0")]
    ids: String,
    /// How long to try to open a session [s].
    #[arg(long, default_value_t = 5.0)]
    wait_s: f64,
    /// The TLS folder to present (any: another authority's, a monitor's).
    #[arg(long, value_name = "DIR")]
    tls: Option<PathBuf>,
    /// Try a plaintext tcp/ session.
    #[arg(long)]
    insecure_plaintext_link: bool,
    /// Connect as a Zenoh client and stand in for host A (a complete
    /// queryable on `safeswarm/**`) for --wait-s: counts the other
    /// joins' queries it catches (and asks nothing itself).
    #[arg(long)]
    as_client: bool,
}

/// How this side secures the link.
#[derive(clap::Args)]
struct LinkArgs {
    /// This side's TLS folder (`world certs`): ca.pem, cert.pem, key.pem.
    #[arg(long, value_name = "DIR")]
    tls: Option<PathBuf>,
    /// Accept a tcp/ link in the clear: anyone who reaches the port reads
    /// the run and, for a join, the agents' keys.
    #[arg(long)]
    insecure_plaintext_link: bool,
}

/// The checked security of a side of `role` on `endpoint`; says on stderr
/// what protects the link.
fn security(flag: &str, endpoint: &str, a: &LinkArgs, role: tls::Role) -> Result<link::Security, Failure> {
    let s = LinkSecurity::of(flag, endpoint, a.tls.as_deref(), a.insecure_plaintext_link)
        .map_err(|e| Failure::Usage(e.0))?;
    Ok(match s {
        LinkSecurity::Tls(dir) => {
            let t = tls::Tls::load(&dir, role).map_err(|e| Failure::Bridge(e.into()))?;
            // The key must be the certificate's: rustls checks it when it builds the configuration.
            let built = if role == tls::Role::World {
                safeswarm_bridge::door::config::server(&t).map(drop)
            } else {
                safeswarm_bridge::door::config::client(&t).map(drop)
            };
            built.map_err(|e| Failure::Usage(format!("--tls {}: {e}", dir.display())))?;
            eprintln!(
                "safeswarm-bridge: mutual TLS on {endpoint}: authority {}, this side ({}) {}",
                t.ca_fingerprint,
                role.common_name(),
                t.fingerprint
            );
            link::Security::Tls(t)
        }
        LinkSecurity::Plaintext => {
            eprintln!(
                "safeswarm-bridge: WARNING: {endpoint} is in the clear ({PLAINTEXT_FLAG}): anyone who reaches \
                 it reads the run, and a join's answer carries the agents' keys"
            );
            link::Security::Plaintext
        }
    })
}

fn seconds(flag: &str, s: f64) -> Result<Duration, String> {
    if !(s > 0.0 && s <= 86_400.0) {
        return Err(format!("{flag} {s}: must be in (0, 86400] s"));
    }
    Ok(Duration::from_secs_f64(s))
}

fn run(cli: Cli) -> Result<ExitCode, Failure> {
    match cli.command {
        Command::Serve(a) => serve_cmd(a),
        Command::Join(a) => join_cmd(a),
        Command::Watch(a) => watch_cmd(a),
        Command::Certs { dir, hosts, days } => certs_cmd(&dir, &hosts, days),
        Command::Probe(a) => probe_cmd(a),
    }
}

/// A run name given with a flag of this program.
fn run_name(n: &str) -> Result<RunName, Failure> {
    RunName::new(n).map_err(|e| Failure::Usage(e.to_string()))
}

/// `serve`: until the run ends (exit 0).
fn serve_cmd(a: ServeArgs) -> Result<ExitCode, Failure> {
    let o = serve::Serve {
        security: security("--listen", &a.listen, &a.link, tls::Role::World)?,
        run: run_name(&a.run_name)?,
        listen: a.listen,
        ids: parse_ids("--ids", &a.ids, MAX_AGENTS).map_err(|e| Failure::Usage(e.0))?,
        stats: a.stats,
    };
    let _ = a.rt.apply();
    serve::serve(&o)?;
    Ok(ExitCode::SUCCESS)
}

/// `join`: until the run ends (exit 0, or 4 when an agent here ended with a failure).
fn join_cmd(a: JoinArgs) -> Result<ExitCode, Failure> {
    let mut o = join::Join {
        security: security("--connect", &a.connect, &a.link, tls::Role::Join)?,
        run: run_name(&a.run_name)?,
        local: run_name(a.local_name.as_deref().unwrap_or(&a.run_name))?,
        connect: a.connect,
        ids: parse_ids("--ids", &a.ids, MAX_AGENTS).map_err(|e| Failure::Usage(e.0))?,
        agent_exe: a.agent_exe,
        agent_bin: a
            .agent_bin
            .map(|b| safeswarm_scenario::program::agent_program(std::path::Path::new(""), &b))
            .transpose()
            .map_err(|rule| Failure::Usage(format!("--agent-bin: {rule}")))?,
        connect_timeout: seconds("--connect-timeout-s", a.connect_timeout_s).map_err(Failure::Usage)?,
        link_timeout: seconds("--link-timeout-s", a.link_timeout_s).map_err(Failure::Usage)?,
        floor_pings: a.floor_pings.min(100_000),
        rt: false,
    };
    o.rt = a.rt.apply();
    if a.rt.rt && !o.rt {
        eprintln!(
            "safeswarm-bridge: warning: real time: refused to this bridge, so its agents stay at the normal policy"
        );
    }
    let clean = join::join(&o)?;
    Ok(if clean { ExitCode::SUCCESS } else { ExitCode::from(EXIT_DEGRADED) })
}

/// `watch`: until the run ends (exit 0).
fn watch_cmd(a: WatchArgs) -> Result<ExitCode, Failure> {
    let o = watch::Watch {
        security: security("--connect", &a.connect, &a.link, tls::Role::Watch)?,
        run: run_name(&a.run_name)?,
        local: run_name(&a.local_name)?,
        connect: a.connect,
        connect_timeout: seconds("--connect-timeout-s", a.connect_timeout_s).map_err(Failure::Usage)?,
        link_timeout: seconds("--link-timeout-s", a.link_timeout_s).map_err(Failure::Usage)?,
    };
    watch::watch(&o)?;
    Ok(ExitCode::SUCCESS)
}

/// `probe`: the findings, one line of JSON on stdout.
fn probe_cmd(a: ProbeArgs) -> Result<ExitCode, Failure> {
    let security = match LinkSecurity::of("--connect", &a.connect, a.tls.as_deref(), a.insecure_plaintext_link)
        .map_err(|e| Failure::Usage(e.0))?
    {
        LinkSecurity::Tls(dir) => link::Security::Tls(tls::Tls::load_any(&dir).map_err(|e| Failure::Bridge(e.into()))?),
        LinkSecurity::Plaintext => link::Security::Plaintext,
    };
    let o = probe::Probe {
        connect: a.connect,
        security,
        run: a.run_name.map(|n| RunName::new(&n)).transpose().map_err(|e| Failure::Usage(e.to_string()))?,
        ids: parse_ids("--ids", &a.ids, MAX_AGENTS).map_err(|e| Failure::Usage(e.0))?,
        wait: seconds("--wait-s", a.wait_s).map_err(Failure::Usage)?,
        as_client: a.as_client,
    };
    let found = probe::probe(&o)?;
    println!("{}", serde_json::to_string(&found).unwrap_or_default());
    Ok(ExitCode::SUCCESS)
}

/// `certs`: makes the set and prints each side's folder and fingerprint.
fn certs_cmd(dir: &std::path::Path, hosts: &[String], days: u32) -> Result<ExitCode, Failure> {
    let made = certs::make(dir, hosts, days).map_err(|e| match e {
        certs::CertsError::Write { .. } | certs::CertsError::Rcgen(_) => Failure::Runtime(e.to_string()),
        _ => Failure::Usage(e.to_string()),
    })?;
    println!("authority  {}  {}", made.ca, dir.join("ca.pem").display());
    let how = |r: tls::Role| match r {
        tls::Role::World => "host A: world run --listen tls/HOST:PORT --tls",
        tls::Role::Join => "host B: world join --connect tls/HOST:PORT --tls",
        tls::Role::Watch => "a monitor: monitor --connect tls/HOST:PORT --tls",
    };
    for (role, sub, fp) in &made.sides {
        println!("{:<9}  {fp}  {} {}", role.folder(), how(*role), sub.display());
    }
    println!(
        "valid {days} days for {}; the authority's private key was not kept (a new set adds or renews a side)",
        hosts.join(", ")
    );
    Ok(ExitCode::SUCCESS)
}

enum Failure {
    Usage(String),
    Runtime(String),
    Bridge(BridgeError),
}

impl From<BridgeError> for Failure {
    fn from(e: BridgeError) -> Self {
        Self::Bridge(e)
    }
}

/// The door holds three descriptors per proven connection: the soft limit
/// goes up to the hard one (a refusal is harmless: the door's cap fits 1024).
fn raise_file_limit() {
    let mut l = libc::rlimit { rlim_cur: 0, rlim_max: 0 };
    // SAFETY: getrlimit/setrlimit with a valid struct.
    unsafe {
        if libc::getrlimit(libc::RLIMIT_NOFILE, &raw mut l) == 0 && l.rlim_cur < l.rlim_max {
            l.rlim_cur = l.rlim_max;
            let _ = libc::setrlimit(libc::RLIMIT_NOFILE, &raw const l);
        }
    }
}

fn main() -> ExitCode {
    raise_file_limit();
    if let Err(e) = safeswarm_os::signals::install() {
        eprintln!("safeswarm-bridge: error: installing the signal handlers: {e}");
        return ExitCode::from(EXIT_RUNTIME);
    }
    match run(Cli::parse()) {
        Ok(code) => code,
        Err(Failure::Usage(m)) => {
            eprintln!("safeswarm-bridge: error: {m}");
            ExitCode::from(EXIT_USAGE)
        }
        Err(Failure::Runtime(m)) => {
            eprintln!("safeswarm-bridge: error: {m}");
            ExitCode::from(EXIT_RUNTIME)
        }
        Err(Failure::Bridge(e)) => {
            eprintln!("safeswarm-bridge: error: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}
