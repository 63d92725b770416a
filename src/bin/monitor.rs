//! `monitor`: figures from a recording (`monitor plot`). Attaching to a live
//! run needs the multi-process runtime (issue 3), which this build lacks; the
//! in-process `world run` runs the same verifier and writes the same
//! recording and summary.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use safeswarm_monitor::plot::{PlotOptions, plot_recording};

#[derive(Parser)]
#[command(
    name = "monitor",
    version,
    about = "The safeswarm monitor: safety margins and the certificate from ground truth"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// PNG figures like the paper's 1–5 from a recording CSV (and its .meta.json).
    Plot {
        /// The recording (`world run --record FILE.csv`).
        csv: PathBuf,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
        /// Snapshot times for the trajectory panels [s], comma-separated.
        #[arg(long, value_delimiter = ',')]
        times: Option<Vec<f64>>,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Command::Plot { csv, out, times } => match plot_recording(&csv, &out, &PlotOptions { snapshot_times: times }) {
            Ok(files) => {
                for f in files {
                    println!("{}", f.display());
                }
                ExitCode::SUCCESS
            }
            Err(e) => {
                eprintln!("monitor: error: {e}");
                ExitCode::from(2)
            }
        },
    }
}
