//! `monitor [--run-name NAME] [--headless] [--record FILE.csv|FILE.mcap] [--summary
//! FILE.json] [--connect tcp/HOST:PORT]`: attach to a running world (on
//! another host with `--connect`, docs/runtime.md §21) and check safety and the
//! certificate from its truth (docs/runtime.md §11); `monitor plot RECORDING --out DIR`:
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

#[path = "monitor/args.rs"]
mod args;
#[path = "monitor/connect.rs"]
mod connect;
#[path = "monitor/error.rs"]
mod error;

use std::io::IsTerminal;
use std::path::Path;
use std::process::ExitCode;
use std::time::Duration;

use clap::Parser;
use safeswarm_monitor::attach::{AttachError, AttachOptions, Display, End, attach};
use safeswarm_monitor::headless::Headless;
use safeswarm_monitor::plot::{PlotOptions, plot_recording};
use safeswarm_monitor::tui::Tui;
use safeswarm_monitor::web::{self, WebDisplay, WebError};
use safeswarm_verify::Summary;
use safeswarm_wire::RunName;
use safeswarm_wire::exit::{self, HasExitCode};

use args::{Cli, Command};
use error::MonitorError;

/// Longest `--wait-s` [s] (a day).
const MAX_WAIT_S: f64 = 86_400.0;

/// The monitor's entry point (also the world's, when it runs as `monitor`).
#[must_use]
pub fn main() -> ExitCode {
    match dispatch(Cli::parse()) {
        Ok(code) => code,
        Err(e @ MonitorError::Stdout(_)) => {
            // `| head` and the like: say so in one line.
            eprintln!("monitor: {e}");
            ExitCode::from(e.exit_code())
        }
        Err(e) => {
            eprintln!("monitor: error: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}

/// The command, run: `view`, `plot`, or attaching to a run.
fn dispatch(mut cli: Cli) -> Result<ExitCode, MonitorError> {
    match cli.command.take() {
        Some(Command::View { recording, web }) => view(&recording, &web),
        Some(Command::Plot { recording, out, times, r_circles }) => plot(&recording, &out, times, r_circles),
        None => watch(cli),
    }
}

/// The flags of an attachment that need no run: the run's name, `--wait-s`
/// within its bounds, the output files writable.
fn check(cli: &Cli) -> Result<RunName, MonitorError> {
    let run = RunName::new(&cli.run_name)?;
    if !(0.0..=MAX_WAIT_S).contains(&cli.wait_s) {
        let got = safeswarm_scenario::error::short_number(cli.wait_s);
        return Err(MonitorError::Usage(format!("--wait-s must be in [0, {MAX_WAIT_S}] s (got {got})")));
    }
    let outputs = [("--summary", cli.summary.as_deref()), ("--record", cli.record.as_deref())];
    for (flag, path) in outputs.into_iter().filter_map(|(f, p)| p.map(|p| (f, p))) {
        safeswarm_os::output_file::check_writable(flag, path).map_err(MonitorError::Usage)?;
    }
    Ok(run)
}

/// Attached to a run (of this host, or of another through `--connect`):
/// the summary of the ticks seen, exit 0 clean, 1 the world died, 3 a
/// violation.
fn watch(cli: Cli) -> Result<ExitCode, MonitorError> {
    let run = check(&cli)?;
    // Attached, SIGINT, SIGTERM and SIGHUP end the attachment with its
    // summary (`monitor plot` keeps the default: it ends at once).
    safeswarm_os::signals::install().map_err(MonitorError::Signals)?;
    let wait = Duration::from_secs_f64(cli.wait_s);
    let link = connect::Link { tls: cli.tls.as_deref(), plaintext: cli.insecure_plaintext_link };
    let connected = connect::start(&run, cli.connect.as_deref(), &link, cli.local_name.as_deref(), wait)?;
    let run = connected.as_ref().map_or(run, |c| c.local.clone());
    let o = AttachOptions { run, wait, record: cli.record };
    let web = cli.web.as_deref().map(web::parse_address).transpose()?;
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
    }?;
    // Whatever happened: a world that is gone left its files to the last
    // one out; with --connect, this monitor's bridge removes the mirror's.
    connected.into_iter().for_each(connect::Connected::end);
    let _ = safeswarm_wire::naming::leave(&o.run);
    let (end, summary) = result?;
    report(end, &summary, cli.summary.as_deref())
}

/// `monitor plot`: the figures of a recording, their list on stdout.
fn plot(recording: &Path, out: &Path, times: Option<Vec<f64>>, r_circles: bool) -> Result<ExitCode, MonitorError> {
    let files = plot_recording(recording, out, &PlotOptions { snapshot_times: times, r_circles })?;
    let list: Vec<String> = files.iter().map(|f| f.display().to_string()).collect();
    safeswarm_os::stdout::print(&list.join("\n"), "the list of figures")?;
    Ok(ExitCode::SUCCESS)
}

/// Writes the summary (to `path`, else stdout unless it is a terminal) and returns the exit code of
/// the attachment: 3 violated, 1 the world died, else 0.
fn report(end: End, summary: &Summary, path: Option<&Path>) -> Result<ExitCode, MonitorError> {
    let json = serde_json::to_string_pretty(summary).unwrap_or_default();
    match path {
        Some(p) => {
            let dir = p.parent().filter(|d| !d.as_os_str().is_empty());
            dir.map_or(Ok(()), std::fs::create_dir_all)
                .and_then(|()| std::fs::write(p, &json))
                .map_err(|source| MonitorError::Summary { path: p.to_path_buf(), source })?;
            eprintln!("monitor: the summary is in {}", p.display());
        }
        // On a terminal (after the live view, say) the JSON is not poured out.
        None if safeswarm_os::stdout::print_data(&json, "the summary")? => {}
        None => eprintln!("monitor: the summary JSON goes to --summary FILE, or to stdout when it is a pipe or a file"),
    }
    Ok(if summary.verdict == "violated" {
        ExitCode::from(exit::VIOLATED)
    } else if end == End::WorldGone {
        ExitCode::from(exit::RUNTIME)
    } else {
        ExitCode::SUCCESS
    })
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
fn view(recording: &Path, addr: &str) -> Result<ExitCode, MonitorError> {
    let a = web::parse_address(addr).map_err(web::ReplayError::from)?;
    if let Some(w) = web::exposure_warning(a) {
        eprintln!("{w}");
    }
    let bound = web::serve_replay(recording, a)?;
    safeswarm_os::signals::install().map_err(MonitorError::Signals)?;
    eprintln!("monitor: replay of {} at http://{bound}/ (Ctrl-C to stop)", recording.display());
    while safeswarm_os::signals::requested().is_none() {
        std::thread::sleep(Duration::from_millis(100));
    }
    Ok(ExitCode::SUCCESS)
}
