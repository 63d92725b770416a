//! `world sweep-umax`: the run per bound, the table printed and the exit code
//! (docs/design.md §17).

use std::process::ExitCode;

use safeswarm_wire::exit;
use safeswarm_world::sweep::{SweepReport, sweep_umax};

use super::args::SweepArgs;
use super::choices;
use super::error::{WorldError, json_error};

/// `world sweep-umax`: exit 0 when some bound of the list keeps the run
/// safe from there on, 3 when none does.
pub fn sweep_cmd(args: SweepArgs) -> Result<ExitCode, WorldError> {
    let SweepArgs { scenario, values, safety, duration, dt, json } = args;
    let overrides = choices::overrides(duration, dt, None, safety);
    let sc = safeswarm_wire::run_info::resolve(&scenario, &overrides)?;
    let count = values.len();
    let report = sweep_umax(&sc, &values, |k, v| {
        eprintln!("world sweep-umax: run {}/{count}: u_max = {v} m/s²", k + 1);
    })?;
    let text = if json {
        serde_json::to_string_pretty(&report).map_err(json_error("the sweep report"))?
    } else {
        table(&report)
    };
    safeswarm_os::stdout::print(&text, "the sweep report")?;
    Ok(ExitCode::from(if report.smallest_safe.is_some() { exit::CLEAN } else { exit::VIOLATED }))
}

/// The report for people: one line per bound, then the smallest safe one.
fn table(r: &SweepReport) -> String {
    let f = |v: Option<f64>| v.map_or("-".into(), |x| format!("{x:.4}"));
    let mut s = format!("{}: u_max sweep, {} mode\n", r.scenario, r.mode);
    s.push_str(
        "u_max [m/s²]  safety    safety viol.  cert.  saturated  sat. unsafe (first)  min d agents  min d obst.\n",
    );
    for row in &r.rows {
        let first = row.first_saturated_unsafe_tick.map_or("-".into(), |t| t.to_string());
        s.push_str(&format!(
            "{:>12}  {:<8}  {:>12}  {:>5}  {:>9}  {:>11} ({first})  {:>12}  {:>11}\n",
            row.u_max,
            if row.safe { "held" } else { "LOST" },
            row.safety_violations,
            row.certificate_violations,
            row.saturated_ticks,
            row.saturated_unsafe,
            f(row.min_agent_distance),
            f(row.min_obstacle_distance),
        ));
    }
    match r.smallest_safe {
        Some(v) => s.push_str(&format!("smallest safe u_max: {v} m/s² (every larger value of the list is safe too)")),
        None => s.push_str("no value of the list keeps the run safe (exit 3)"),
    }
    s
}
