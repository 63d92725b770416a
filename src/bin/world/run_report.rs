//! What `world run` says of a finished run: the summary (JSON, to
//! `--summary FILE`, else stdout unless stdout is a terminal), one line of
//! it on stderr and where the JSON went, and how the run
//! used its threads (in process) or its round trip beside the raw floor's
//! (multi-process).

use std::path::Path;
use std::process::ExitCode;

use safeswarm_wire::wake::WakePath;
use safeswarm_world::{Outcome, inprocess, runtime};

use super::error::{WorldError, json_error};
use super::hosts;

/// How an in-process run used its threads (stderr).
pub fn print_parallel(run: &inprocess::InProcessRun) {
    eprintln!(
        "in-process: {} thread(s); {} of {} ticks sensed and controlled in parallel (from {} agents)",
        run.threads,
        run.parallel_ticks,
        run.summary.ticks,
        safeswarm_world::parallel::PARALLEL_MIN_AGENTS
    );
}

/// Writes the summary (with the `bridge` object of a run across hosts) to
/// `path`, else stdout, says it in one line on stderr, and returns the
/// run's exit code.
pub fn report(
    summary: &safeswarm_verify::Summary,
    bridge: Option<serde_json::Value>,
    outcome: Outcome,
    path: Option<&Path>,
) -> Result<ExitCode, WorldError> {
    let text =
        serde_json::to_string_pretty(&hosts::WithBridge { summary, bridge }).map_err(json_error("the summary"))?;
    let said = match path {
        Some(p) => {
            std::fs::write(p, &text).map_err(|source| WorldError::Summary { path: p.to_path_buf(), source })?;
            format!("the summary is in {}", p.display())
        }
        None if safeswarm_os::stdout::print_data(&text, "the summary")? => String::new(),
        None => "the summary JSON goes to --summary FILE, or to stdout when it is a pipe or a file".into(),
    };
    let f = |v: Option<f64>| v.map_or("-".into(), |x| format!("{x:.4}"));
    eprintln!(
        "{}: {} ticks, {:.2} s wall; min d agents {} obstacles {}; min c {}; min margin {} (where H > 0; undefined at {} ticks); max ‖u‖ {}; {} safety / {} certificate violations → {}",
        summary.scenario,
        summary.ticks,
        summary.wall_time,
        f(summary.min_agent_distance),
        f(summary.min_obstacle_distance),
        f(summary.min_c),
        f(summary.min_certificate_margin),
        summary.certificate_undefined_ticks,
        f(summary.max_control_norm),
        summary.safety_violations,
        summary.certificate_violations,
        summary.verdict
    );
    if !said.is_empty() {
        eprintln!("{}: {said}", summary.scenario);
    }
    if let Some(r) = &summary.runaway {
        eprintln!("runaway: agent {:?} at tick {} (t = {:.3} s): {}", r.agents, r.tick, r.t, r.detail);
    }
    Ok(outcome.into())
}

/// The run's round trip (over the wake path `wake`), the ticks' own wall
/// time and rate (without start-up and tear-down), beside the raw floor's
/// and, on the futex path, how many of its `agents` answered on
/// the wake segment, on stderr.
pub fn print_timing(t: &runtime::Timing, wake: WakePath, agents: usize) {
    let line = |what: &str, l: &safeswarm_host::Latency| {
        let p = l.percentiles();
        eprintln!("{what:>22}: {p} µs ({} samples)", l.len());
        p
    };
    let run = line(&format!("round trip ({} wake)", wake.name()), &t.run.round_trip);
    let ticks = t.run.round_trip.len();
    if t.ticks_wall_s > 0.0 {
        let rate = ticks as f64 / t.ticks_wall_s;
        eprintln!("{:>22}: {ticks} in {:.2} s, {rate:.0} ticks/s", "ticks", t.ticks_wall_s);
    }
    if wake == WakePath::Futex {
        let on = t.run.segment_agents;
        let rest = if (on as usize) < agents { " (the others on their events)" } else { "" };
        eprintln!("{:>22}: {on} of {agents}{rest}", "agents on the segment");
    }
    if let Some(f) = &t.floor {
        let floor = line("raw iceoryx2 floor", &f.round_trip);
        if floor.p50 > 0.0 && floor.p99 > 0.0 {
            eprintln!(
                "{:>22}: p50 {:.2}x p99 {:.2}x (floor ticks over the period: {})",
                "ratio to the floor",
                run.p50 / floor.p50,
                run.p99 / floor.p99,
                t.floor_misses
            );
        }
    }
}
