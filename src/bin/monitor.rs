//! `monitor [--run-name NAME] [--headless] [--record FILE.csv] [--summary
//! FILE.json]`: attach to a running world and check safety and the
//! certificate from its truth (docs/runtime.md §11); `monitor plot FILE.csv --out DIR`:
//! the paper's figures from a recording. Exit 0 clean, 1 the world died or a
//! runtime failure, 2 bad command line, 3 a violation was observed. The world
//! runs it as itself named `monitor` (this file is also its module).

/// `eprintln!` that never panics on a closed or full stderr (see
/// `safeswarm_interfaces::stderr`); it shadows std's in this whole crate.
macro_rules! eprintln {
    ($($arg:tt)*) => {
        safeswarm_interfaces::quiet_eprintln!($($arg)*)
    };
}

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
        /// Snapshot times for the trajectory panels [s], comma-separated, each
        /// within the recording (default: 4 evenly spaced, first and last included).
        #[arg(long, value_delimiter = ',')]
        times: Option<Vec<f64>>,
        /// Draw each agent's sensing circle of radius R in the trajectory panels.
        #[arg(long)]
        r_circles: bool,
    },
}

/// Longest `--wait-s` [s] (a day).
const MAX_WAIT_S: f64 = 86_400.0;

/// The monitor's entry point (also the world's, when it runs as `monitor`).
#[must_use]
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    if let Some(Command::Plot { csv, out, times, r_circles }) = cli.command {
        return match plot_recording(&csv, &out, &PlotOptions { snapshot_times: times, r_circles }) {
            Ok(files) => {
                let list: Vec<String> = files.iter().map(|f| f.display().to_string()).collect();
                match safeswarm_interfaces::stdout::print(&list.join("\n"), "the list of figures") {
                    Ok(()) => ExitCode::SUCCESS,
                    Err(e) => {
                        eprintln!("monitor: {e}");
                        ExitCode::from(1)
                    }
                }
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
    if !(0.0..=MAX_WAIT_S).contains(&cli.wait_s) {
        let got = safeswarm_interfaces::scenario::error::short_number(cli.wait_s);
        eprintln!("monitor: error: --wait-s must be in [0, {MAX_WAIT_S}] s (got {got})");
        return ExitCode::from(2);
    }
    let outputs = [("--summary", cli.summary.as_deref()), ("--record", cli.record.as_deref())];
    for (flag, path) in outputs.into_iter().filter_map(|(f, p)| p.map(|p| (f, p))) {
        if let Err(e) = safeswarm_interfaces::output_file::check_writable(flag, path) {
            eprintln!("monitor: error: {e}");
            return ExitCode::from(2);
        }
    }
    // Attached, SIGINT, SIGTERM and SIGHUP end the attachment with its
    // summary (`monitor plot` keeps the default: it ends at once).
    if let Err(e) = safeswarm_interfaces::signals::install() {
        eprintln!("monitor: error: installing the signal handlers: {e}");
        return ExitCode::from(1);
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
    // Whatever happened: a world that is gone left its files to the last one out.
    let _ = safeswarm_interfaces::naming::leave(&o.run);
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
                None => {
                    if let Err(e) = safeswarm_interfaces::stdout::print(&json, "the summary") {
                        eprintln!("monitor: {e}");
                        return ExitCode::from(1);
                    }
                }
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
            ExitCode::from(if bad_input(&e) { 2 } else { 1 })
        }
    }
}

/// A bad run name, an unusable run directory or another user's files: exit 2.
fn bad_input(e: &AttachError) -> bool {
    use safeswarm_interfaces::naming::NodeError;
    matches!(
        e,
        AttachError::Name(_) | AttachError::Root(_) | AttachError::Node(NodeError::Root(_) | NodeError::Foreign { .. })
    )
}
