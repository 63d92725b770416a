//! `monitor …`: attach to a running world, or `monitor plot` (see
//! `safeswarm::cli::monitor`).

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    safeswarm::cli::monitor::main(safeswarm::cli::monitor::Args::parse())
}
