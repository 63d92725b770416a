//! `monitor [--run-name NAME] [--headless] [--record FILE.csv] [--summary
//! FILE.json] [--connect tcp/HOST:PORT]`: attach to a running world (on
//! another host with `--connect`, docs/runtime.md §21) and check safety and the
//! certificate from its truth (docs/runtime.md §11); `monitor plot FILE.csv --out DIR`:
//! the paper's figures from a recording. Exit 0 clean, 1 the world died or a
//! runtime failure, 2 bad command line, 3 a violation was observed. The world
//! runs it as itself named `monitor` (this file is also its module).
#![forbid(unsafe_code)]

/// `eprintln!` that never panics on a closed or full stderr (see
/// `safeswarm_os::stderr`); it shadows std's in this whole crate.
macro_rules! eprintln {
    ($($arg:tt)*) => {
        safeswarm_os::quiet_eprintln!($($arg)*)
    };
}

#[path = "monitor/connect.rs"]
mod connect;

use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use clap::{Parser, Subcommand};
use safeswarm_monitor::attach::{AttachError, AttachOptions, Display, End, attach};
use safeswarm_monitor::headless::Headless;
use safeswarm_monitor::plot::{PlotOptions, plot_recording};
use safeswarm_monitor::tui::Tui;
use safeswarm_monitor::web::{self, WebDisplay, WebError};
use safeswarm_verify::Summary;
use safeswarm_wire::RunName;
use safeswarm_wire::exit::{self, HasExitCode};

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
    #[arg(long, default_value = "swap", allow_hyphen_values = true)]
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
    /// Serve the live map in the browser on PORT or IP:PORT (loopback unless
    /// another address is given; port 0 picks a free one), beside the terminal view.
    #[arg(long, value_name = "ADDR")]
    web: Option<String>,
    /// How long to wait for the run to start [s].
    #[arg(long, default_value_t = 60.0)]
    wait_s: f64,
    /// Watch a run of another host through its world's bridge at
    /// tls/HOST:PORT (`world run --listen`): a bridge of this monitor's own
    /// mirrors its truth here.
    #[arg(long, value_name = "tls/HOST:PORT")]
    connect: Option<String>,
    /// With --connect: this host's name of the mirrored run (default RUN-mPID).
    #[arg(long, requires = "connect", allow_hyphen_values = true)]
    local_name: Option<String>,
    /// With --connect tls/…: the `watch` folder of `world certs`.
    #[arg(long, value_name = "DIR", requires = "connect")]
    tls: Option<PathBuf>,
    /// With --connect tcp/…: accept a link in the clear.
    #[arg(long, requires = "connect")]
    insecure_plaintext_link: bool,
}

#[derive(Subcommand)]
enum Command {
    /// Serve the map page over a recording (CSV or MCAP) with a time slider, until Ctrl-C.
    View {
        /// The recording (`--record FILE.csv` or `FILE.mcap`).
        recording: PathBuf,
        /// Where to serve it: PORT or IP:PORT (default 127.0.0.1:8765; port 0 picks a free one).
        #[arg(long, value_name = "ADDR", default_value = "127.0.0.1:8765")]
        web: String,
    },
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
    if let Some(Command::View { recording, web }) = &cli.command {
        return view(recording, web);
    }
    if let Some(Command::Plot { csv, out, times, r_circles }) = cli.command {
        return plot(&csv, &out, times, r_circles);
    }
    let run = match RunName::new(&cli.run_name) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("monitor: error: {e}");
            return ExitCode::from(exit::USAGE);
        }
    };
    if !(0.0..=MAX_WAIT_S).contains(&cli.wait_s) {
        let got = safeswarm_scenario::error::short_number(cli.wait_s);
        eprintln!("monitor: error: --wait-s must be in [0, {MAX_WAIT_S}] s (got {got})");
        return ExitCode::from(exit::USAGE);
    }
    let outputs = [("--summary", cli.summary.as_deref()), ("--record", cli.record.as_deref())];
    for (flag, path) in outputs.into_iter().filter_map(|(f, p)| p.map(|p| (f, p))) {
        if let Err(e) = safeswarm_os::output_file::check_writable(flag, path) {
            eprintln!("monitor: error: {e}");
            return ExitCode::from(exit::USAGE);
        }
    }
    // Attached, SIGINT, SIGTERM and SIGHUP end the attachment with its
    // summary (`monitor plot` keeps the default: it ends at once).
    if let Err(e) = safeswarm_os::signals::install() {
        eprintln!("monitor: error: installing the signal handlers: {e}");
        return ExitCode::from(exit::RUNTIME);
    }
    let wait = Duration::from_secs_f64(cli.wait_s);
    let link = connect::Link { tls: cli.tls.as_deref(), plaintext: cli.insecure_plaintext_link };
    let connected = match connect::start(&run, cli.connect.as_deref(), &link, cli.local_name.as_deref(), wait) {
        Ok(c) => c,
        Err(code) => return code,
    };
    let run = connected.as_ref().map_or(run, |c| c.local.clone());
    let o = AttachOptions { run, wait, record: cli.record };
    let web = match cli.web.as_deref().map(web::parse_address).transpose() {
        Ok(w) => w,
        Err(e) => {
            eprintln!("monitor: error: {e}");
            return ExitCode::from(e.exit_code());
        }
    };
    let live = !cli.headless && std::io::stdout().is_terminal() && std::io::stderr().is_terminal();
    let result = if live {
        match Tui::new() {
            Ok(t) => attach_with(&o, t, web),
            Err(e) => {
                eprintln!("monitor: no live view ({e}); running headless");
                attach_with(&o, Headless::new(), web)
            }
        }
    } else {
        attach_with(&o, Headless::new(), web)
    };
    let result = match result {
        Ok(r) => r,
        Err(e) => {
            eprintln!("monitor: error: {e}");
            return ExitCode::from(e.exit_code());
        }
    };
    // Whatever happened: a world that is gone left its files to the last
    // one out; with --connect, this monitor's bridge removes the mirror's.
    connected.into_iter().for_each(connect::Connected::end);
    let _ = safeswarm_wire::naming::leave(&o.run);
    match result {
        Ok((end, summary)) => report(end, &summary, cli.summary.as_deref()),
        Err(e) => {
            eprintln!("monitor: error: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}

/// `monitor plot`: the figures of a recording, their list on stdout.
fn plot(csv: &std::path::Path, out: &std::path::Path, times: Option<Vec<f64>>, r_circles: bool) -> ExitCode {
    match plot_recording(csv, out, &PlotOptions { snapshot_times: times, r_circles }) {
        Ok(files) => {
            let list: Vec<String> = files.iter().map(|f| f.display().to_string()).collect();
            match safeswarm_os::stdout::print(&list.join("\n"), "the list of figures") {
                Ok(()) => ExitCode::SUCCESS,
                Err(e) => {
                    eprintln!("monitor: {e}");
                    ExitCode::from(exit::RUNTIME)
                }
            }
        }
        Err(e) => {
            eprintln!("monitor: error: {e}");
            ExitCode::from(exit::USAGE)
        }
    }
}

/// Writes the summary (to `path`, else stdout) and returns the exit code of
/// the attachment: 3 violated, 1 the world died, else 0.
fn report(end: End, summary: &Summary, path: Option<&std::path::Path>) -> ExitCode {
    let json = serde_json::to_string_pretty(summary).unwrap_or_default();
    match path {
        Some(p) => {
            let dir = p.parent().filter(|d| !d.as_os_str().is_empty());
            if let Err(e) = dir.map_or(Ok(()), std::fs::create_dir_all).and_then(|()| std::fs::write(p, &json)) {
                eprintln!("monitor: error: writing the summary {}: {e}", p.display());
                return ExitCode::from(exit::RUNTIME);
            }
        }
        None => {
            if let Err(e) = safeswarm_os::stdout::print(&json, "the summary") {
                eprintln!("monitor: {e}");
                return ExitCode::from(exit::RUNTIME);
            }
        }
    }
    if summary.verdict == "violated" {
        ExitCode::from(exit::VIOLATED)
    } else if end == End::WorldGone {
        ExitCode::from(exit::RUNTIME)
    } else {
        ExitCode::SUCCESS
    }
}

/// Attaches with `display`, and the live map on `web` when asked.
fn attach_with<D: Display>(
    o: &AttachOptions,
    mut display: D,
    web: Option<std::net::SocketAddr>,
) -> Result<Result<(End, Summary), AttachError>, WebError> {
    let Some(addr) = web else {
        return Ok(attach(o, &mut display));
    };
    if let Some(w) = web::exposure_warning(addr) {
        eprintln!("{w}");
    }
    let mut shown = WebDisplay::new(addr, display)?;
    eprintln!("monitor: live map at http://{}/", shown.addr);
    Ok(attach(o, &mut shown))
}

/// `monitor view RECORDING`: serves the replay page until a termination signal.
fn view(recording: &std::path::Path, addr: &str) -> ExitCode {
    let served = web::parse_address(addr).map_err(web::ReplayError::from).and_then(|a| {
        if let Some(w) = web::exposure_warning(a) {
            eprintln!("{w}");
        }
        web::serve_replay(recording, a)
    });
    let bound = match served {
        Ok(b) => b,
        Err(e) => {
            eprintln!("monitor: error: {e}");
            return ExitCode::from(e.exit_code());
        }
    };
    if let Err(e) = safeswarm_os::signals::install() {
        eprintln!("monitor: error: installing the signal handlers: {e}");
        return ExitCode::from(exit::RUNTIME);
    }
    eprintln!("monitor: replay of {} at http://{bound}/ (Ctrl-C to stop)", recording.display());
    while safeswarm_os::signals::requested().is_none() {
        std::thread::sleep(Duration::from_millis(100));
    }
    ExitCode::SUCCESS
}
