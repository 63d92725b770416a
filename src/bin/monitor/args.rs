//! The monitor's command line as clap reads it: attaching to a run (the
//! flags without a command), `view` and `plot`.

use std::path::PathBuf;

use clap::{Parser, Subcommand};

/// The command line.
#[derive(Parser)]
#[command(
    name = "monitor",
    version,
    about = "The safeswarm monitor: safety margins and the certificate from ground truth",
    args_conflicts_with_subcommands = true
)]
pub struct Cli {
    /// `view` or `plot`; none: attach to a run.
    #[command(subcommand)]
    pub command: Option<Command>,
    /// The run to attach to (default: "swap", the README's main run).
    #[arg(long, default_value = "swap", allow_hyphen_values = true)]
    pub run_name: String,
    /// One status line a second on stderr instead of the live view.
    #[arg(long)]
    pub headless: bool,
    /// Write the recording of the ticks seen: MCAP when FILE ends in .mcap,
    /// else CSV (and FILE.meta.json).
    #[arg(long, value_name = "FILE")]
    pub record: Option<PathBuf>,
    /// Write the summary JSON of the ticks seen here (default: stdout).
    #[arg(long)]
    pub summary: Option<PathBuf>,
    /// Serve the live map in the browser on PORT or IP:PORT (loopback unless
    /// another address is given; port 0 picks a free one), beside the terminal view.
    #[arg(long, value_name = "ADDR")]
    pub web: Option<String>,
    /// How long to wait for the run to start [s].
    #[arg(long, default_value_t = 60.0)]
    pub wait_s: f64,
    /// Watch a run of another host through its world's bridge at
    /// tls/HOST:PORT (`world run --listen`): a bridge of this monitor's own
    /// mirrors its truth here.
    #[arg(long, value_name = "tls/HOST:PORT")]
    pub connect: Option<String>,
    /// With --connect: this host's name of the mirrored run (default RUN-mPID).
    #[arg(long, requires = "connect", allow_hyphen_values = true)]
    pub local_name: Option<String>,
    /// With --connect tls/…: the `watch` folder of `world certs`.
    #[arg(long, value_name = "DIR", requires = "connect")]
    pub tls: Option<PathBuf>,
    /// With --connect tcp/…: accept a link in the clear.
    #[arg(long, requires = "connect")]
    pub insecure_plaintext_link: bool,
}

/// The commands beside attaching.
#[derive(Subcommand)]
pub enum Command {
    /// Serve the map page over a recording (CSV or MCAP) with a time slider, until Ctrl-C.
    View {
        /// The recording (`--record FILE.csv` or `FILE.mcap`).
        recording: PathBuf,
        /// Where to serve it: PORT or IP:PORT (default 127.0.0.1:8765; port 0 picks a free one).
        #[arg(long, value_name = "ADDR", default_value = "127.0.0.1:8765")]
        web: String,
    },
    /// PNG and SVG figures like the paper's 1–5 from a recording (CSV with its .meta.json, or MCAP).
    Plot {
        /// The recording (`world run --record FILE.csv` or `FILE.mcap`).
        recording: PathBuf,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
        /// Snapshot times for the trajectory panels [s], comma-separated, each
        /// within the recording (default: 4 evenly spaced, first and last included).
        #[arg(long, value_delimiter = ',')]
        times: Option<Vec<f64>>,
        /// Draw each agent's sensing circle of radius R in the trajectory panels.
        #[arg(long)]
        r_circles: bool,
    },
}

#[cfg(test)]
mod tests {
    use clap::CommandFactory;

    use super::Cli;

    /// The help of every flag that takes a recording says MCAP works too (issue 30, item 6).
    #[test]
    fn the_help_says_a_recording_may_be_mcap() {
        let mut cli = Cli::command();
        let attach = cli.render_help().to_string();
        assert!(attach.contains(".mcap"), "monitor --help:\n{attach}");
        let plot = cli.find_subcommand_mut("plot").expect("plot").render_help().to_string();
        assert!(
            plot.contains("MCAP") && plot.contains("<RECORDING>") && !plot.contains("<CSV>"),
            "monitor plot --help:\n{plot}"
        );
    }
}
