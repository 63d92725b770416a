//! `agent --run-name NAME --id I`: one agent's process (SPEC §5). The
//! multi-process runtime (issue 3) is not built yet, so this binary refuses
//! to start rather than pretend: the in-process `world run --in-process`
//! runs the same control code for every agent.

use std::process::ExitCode;

fn main() -> ExitCode {
    eprintln!("agent: the multi-process runtime is not built yet; run `world run SCENARIO --in-process`");
    ExitCode::from(1)
}
