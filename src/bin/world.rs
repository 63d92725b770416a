//! `world`: runs, checks and evaluates scenarios (docs/runtime.md §1). Started under
//! the name `agent` or `monitor` it is that program: a run launches its
//! children as this executable, so it needs no other binary.
//!
//! Layered: clap reads the command line into `args` (the low-level
//! layer); each command checks its flags once into the options it runs
//! with (`run`, `stress`, `check`, …); `main` only dispatches and prints
//! the error, once (`error`).

#![forbid(unsafe_code)]

/// `eprintln!` that never panics on a closed or full stderr (see
/// `safeswarm_os::stderr`); it shadows std's in this whole crate.
macro_rules! eprintln {
    ($($arg:tt)*) => {
        safeswarm_os::quiet_eprintln!($($arg)*)
    };
}

/// Appends one line, formatted as by `format!`, to the `String` `$s`: the
/// reports for people (`world check`, `world stress`).
macro_rules! w {
    ($s:expr, $($t:tt)*) => {{
        $s.push_str(&format!($($t)*));
        $s.push('\n');
    }};
}

use std::process::ExitCode;

use clap::Parser;
use safeswarm_wire::exit::{self, HasExitCode};

#[path = "world/args.rs"]
mod args;
#[path = "world/args_hosts.rs"]
mod args_hosts;
#[path = "world/bounds.rs"]
mod bounds;
#[path = "world/check.rs"]
mod check;
#[path = "world/choices.rs"]
mod choices;
#[path = "world/error.rs"]
mod error;
#[path = "world/failed.rs"]
mod failed;
#[path = "world/falsify.rs"]
mod falsify;
#[path = "world/hosts.rs"]
mod hosts;
#[path = "world/replay.rs"]
mod replay;
#[path = "world/run.rs"]
mod run;
#[path = "world/run_meta.rs"]
mod run_meta;
#[path = "world/run_report.rs"]
mod run_report;
#[path = "world/stress.rs"]
mod stress;
#[path = "world/stress_text.rs"]
mod stress_text;
#[path = "world/sweep.rs"]
mod sweep;

use args::Command;
use error::WorldError;

/// The world's entry point (also that of a user's binary built on it):
/// started as `agent` or `monitor` (argv[0]) it is that program.
#[must_use]
pub fn main() -> ExitCode {
    match std::env::args_os().next().as_deref().map(std::path::Path::new).and_then(std::path::Path::file_name) {
        Some(n) if n == "agent" => return safeswarm::agent::main(),
        Some(n) if n == "monitor" => return safeswarm::monitor::main(),
        _ => {}
    }
    let cli = args::Cli::parse();
    if cli.command.is_multi_process()
        && let Err(e) = safeswarm_os::signals::install()
    {
        eprintln!("world: error: installing the signal handlers: {e}");
        return ExitCode::from(exit::RUNTIME);
    }
    match dispatch(cli.command) {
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

/// The command, run.
fn dispatch(command: Command) -> Result<ExitCode, WorldError> {
    match command {
        Command::Run(a) => run::run_cmd(a),
        Command::Stress(a) => stress::stress_cmd(a),
        Command::Check(a) => check::check_cmd(a),
        Command::SweepUmax(a) => sweep::sweep_cmd(a),
        Command::Falsify(a) => falsify::falsify_cmd(a),
        Command::Join(a) => hosts::join_cmd(&a),
        Command::Certs(a) => hosts::certs_cmd(&a),
        Command::Eval(a) => check::eval_cmd(&a),
        Command::Replay(a) => replay::replay_cmd(&a),
    }
}
