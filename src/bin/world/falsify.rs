//! `world falsify`: the campaign or one reproduction, the report printed and the exit code
//! (docs/falsify.md). Everything else is `safeswarm_world::falsify`.

use std::io::IsTerminal;
use std::process::ExitCode;

use safeswarm_wire::exit;
use safeswarm_world::falsify::config::{Config, Request};
use safeswarm_world::falsify::{Reproduce, Reproduced, falsify, reproduce, table};

use super::args::FalsifyArgs;
use super::error::{WorldError, json_error};

/// `world falsify`: exit 0 when no run of any mode is unsafe, 3 otherwise.
pub fn falsify_cmd(args: FalsifyArgs) -> Result<ExitCode, WorldError> {
    if let Some(file) = args.reproduce {
        let (nominal, delay_ms, silence_ms, safety) = (args.nominal, args.delay_ms, args.silence_ms, args.safety);
        let request = Reproduce { file, nominal, delay_ms, silence_ms, safety };
        return reproduce_cmd(&request, args.json);
    }
    let config = Config::check(Request {
        runs: args.runs,
        seed: args.seed,
        safety: args.safety,
        delays_ms: args.delay_ms,
        silences_ms: args.silence_ms,
        threads: args.threads,
        out: args.out,
        duration: args.duration,
        progress: std::io::stderr().is_terminal(),
    })?;
    let report = falsify(&config)?;
    let text = if args.json {
        serde_json::to_string_pretty(&report).map_err(json_error("the falsify report"))?
    } else {
        table(&report)
    };
    safeswarm_os::stdout::print(&text, "the falsify report")?;
    Ok(ExitCode::from(if report.unsafe_runs > 0 { exit::VIOLATED } else { exit::CLEAN }))
}

/// `world falsify --reproduce FILE`: exit 3 when the run is unsafe.
fn reproduce_cmd(request: &Reproduce, json: bool) -> Result<ExitCode, WorldError> {
    let r = reproduce(request)?;
    let text = if json { serde_json::to_string_pretty(&r).map_err(json_error("the run"))? } else { line(&r) };
    safeswarm_os::stdout::print(&text, "the run")?;
    Ok(ExitCode::from(if r.unsafe_run { exit::VIOLATED } else { exit::CLEAN }))
}

/// The run for people, one line.
fn line(r: &Reproduced) -> String {
    let d = r.min_distance_over_r.map_or("-".into(), |d| format!("{d:.3}"));
    let verdict = match &r.first_violation {
        Some(v) if r.unsafe_run => format!("UNSAFE: {v}"),
        _ if r.unsafe_run => "UNSAFE".into(),
        _ => "safe".into(),
    };
    let (delay, silence) = (r.delay_ms, r.silence_ms);
    format!(
        "{}: {} mode, {}, {delay} ms delay, {silence} ms silence: {verdict}; min d/r {d}",
        r.file, r.mode, r.nominal
    )
}
