//! `monitor [--run-name NAME] [--headless] [--record FILE.csv] [--summary
//! FILE.json]`: attach to a running world and check safety and the
//! certificate from its truth (SPEC §6); `monitor plot FILE.csv --out DIR`:
//! the paper's figures from a recording. Exit 0 clean, 1 the world died or a
//! runtime failure, 2 bad command line, 3 a violation was observed. The world
//! runs it as itself named `monitor` (this file is also its module).

use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use clap::{Parser, Subcommand};
use safeswarm_interfaces::RunName;
use safeswarm_monitor::attach::{AttachError, AttachOptions, End, attach};
use safeswarm_monitor::headless::Headless;
use safeswarm_monitor::plot::{PlotOptions, plot_recording};
use safeswarm_monitor::tui::Tui;

#[derive(Parser)]
#[command(
    name = "monitor",
    version,
    about = "The safeswarm monitor: safety margins and the certificate from ground truth",
    args_conflicts_with_subcommands = true
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    /// The run to attach to (default: "swap", the README's main run).
    #[arg(long, default_value = "swap")]
    run_name: String,
    /// One status line a second on stderr instead of the live view.
    #[arg(long)]
    headless: bool,
    /// Write the recording CSV (and FILE.meta.json) of the ticks seen.
    #[arg(long)]
    record: Option<PathBuf>,
    /// Write the summary JSON of the ticks seen here (default: stdout).
    #[arg(long)]
    summary: Option<PathBuf>,
    /// How long to wait for the run to start [s].
    #[arg(long, default_value_t = 60.0)]
    wait_s: f64,
}

#[derive(Subcommand)]
enum Command {
    /// PNG and SVG figures like the paper's 1–5 from a recording CSV (and its .meta.json).
    Plot {
        /// The recording (`world run --record FILE.csv`).
        csv: PathBuf,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
        /// Snapshot times for the trajectory panels [s], comma-separated.
        #[arg(long, value_delimiter = ',')]
        times: Option<Vec<f64>>,
        /// Draw each agent's sensing circle of radius R in the trajectory panels.
        #[arg(long)]
        r_circles: bool,
    },
}

/// The monitor's entry point (also the world's, when it runs as `monitor`).
#[must_use]
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    if let Some(Command::Plot { csv, out, times, r_circles }) = cli.command {
        return match plot_recording(&csv, &out, &PlotOptions { snapshot_times: times, r_circles }) {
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
        };
    }
    let run = match RunName::new(&cli.run_name) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("monitor: error: {e}");
            return ExitCode::from(2);
        }
    };
    if !(cli.wait_s >= 0.0 && cli.wait_s.is_finite()) {
        eprintln!("monitor: error: --wait-s must be finite and ≥ 0 (got {})", cli.wait_s);
        return ExitCode::from(2);
    }
    let o = AttachOptions { run, wait: Duration::from_secs_f64(cli.wait_s), record: cli.record };
    let live = !cli.headless && std::io::stdout().is_terminal() && std::io::stderr().is_terminal();
    let result = if live {
        match Tui::new() {
            Ok(mut t) => attach(&o, &mut t),
            Err(e) => {
                eprintln!("monitor: no live view ({e}); running headless");
                attach(&o, &mut Headless::new())
            }
        }
    } else {
        attach(&o, &mut Headless::new())
    };
    match result {
        Ok((end, summary)) => {
            let json = serde_json::to_string_pretty(&summary).unwrap_or_default();
            match &cli.summary {
                Some(p) => {
                    let dir = p.parent().filter(|d| !d.as_os_str().is_empty());
                    if let Err(e) = dir.map_or(Ok(()), std::fs::create_dir_all).and_then(|()| std::fs::write(p, &json))
                    {
                        eprintln!("monitor: error: writing the summary {}: {e}", p.display());
                        return ExitCode::from(1);
                    }
                }
                None => println!("{json}"),
            }
            if summary.verdict == "violated" {
                ExitCode::from(3)
            } else if end == End::WorldGone {
                ExitCode::from(1)
            } else {
                ExitCode::SUCCESS
            }
        }
        Err(e) => {
            eprintln!("monitor: error: {e}");
            ExitCode::from(if matches!(e, AttachError::Name(_)) { 2 } else { 1 })
        }
    }
}
