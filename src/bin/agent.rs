//! `agent --run-name NAME --id I`: one agent of a running world (see
//! `safeswarm::cli::agent`).

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    safeswarm::cli::agent::main(safeswarm::cli::agent::Args::parse())
}
