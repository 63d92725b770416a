//! The flags of runs across hosts (docs/runtime.md §19) as clap reads
//! them: how a link is secured, `world join`, `world certs`, and
//! `world stress --listen --remote`. `hosts` checks and runs them.

use std::path::PathBuf;

/// How a link between hosts is secured (docs/runtime.md §19).
#[derive(clap::Args, Debug, Clone)]
pub struct LinkArgs {
    /// This side's TLS folder from `world certs DIR --host HOST` (DIR/world
    /// for `world run`, DIR/join for `world join`): ca.pem, cert.pem, key.pem.
    #[arg(long, value_name = "DIR")]
    pub tls: Option<PathBuf>,
    /// Accept a tcp/ link in the clear: anyone who reaches the port reads
    /// the run and, for a join, the agents' keys.
    #[arg(long)]
    pub insecure_plaintext_link: bool,
}

/// The arguments of `world certs`.
#[derive(clap::Args)]
pub struct CertsArgs {
    /// A new (or empty) folder for the authority and the sides' folders.
    pub dir: PathBuf,
    /// Host A's address or name as the joining sides dial it (repeat for several).
    #[arg(long = "host", required = true)]
    pub hosts: Vec<String>,
    /// Validity [days].
    #[arg(long, default_value_t = 365)]
    pub days: u32,
}

/// The arguments of `world join`.
#[derive(clap::Args)]
pub struct JoinArgs {
    /// tls/HOST:PORT the world's bridge listens on (its --listen).
    #[arg(long)]
    pub connect: String,
    #[command(flatten)]
    pub link: LinkArgs,
    /// The run's name (as on the world's host).
    #[arg(long, allow_hyphen_values = true)]
    pub run_name: String,
    /// The agents to run here: some of the world's --remote ids, e.g. 4,5,6,7.
    #[arg(long)]
    pub ids: String,
    /// How long host A's bridge may be gone before the agents here stop [s].
    #[arg(long, default_value_t = 10.0)]
    pub link_timeout_s: f64,
    /// This host's name for the run (default: --run-name); monitors here use it.
    #[arg(long, allow_hyphen_values = true)]
    pub local_name: Option<String>,
    /// Start PATH as every agent here instead of the world's own agent
    /// (same arguments and key; relative to the current folder).
    #[arg(long, value_name = "PATH")]
    pub agent_bin: Option<PathBuf>,
    /// Ask for SCHED_FIFO and locked memory for this host's bridge (above
    /// the agents) and its agents, as `world stress --rt` does on host A
    /// (a warning where refused)
    #[arg(long)]
    pub rt: bool,
}

/// `world stress --listen tcp/HOST:PORT --remote IDS`: some agents on
/// other hosts (`world join` there), as `world run`'s flags.
#[derive(clap::Args)]
pub struct StressRemoteArgs {
    /// Reach the --remote agents through a bridge listening on tls/HOST:PORT
    /// (or tcp/ with --insecure-plaintext-link).
    #[arg(long, requires = "remote")]
    pub listen: Option<String>,
    /// Agents that run on other hosts (`world join` there), e.g. 4,5,6,7; one setting only.
    #[arg(long, requires = "listen")]
    pub remote: Option<String>,
    #[command(flatten)]
    pub link: LinkArgs,
}
