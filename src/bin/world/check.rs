//! `world check` (a scenario's κ against Assumption 1, its tick bound and
//! the Guarantee, docs/design.md §21) and `world eval` (every agent's
//! control at one instant): a scenario examined, never run.

use std::process::ExitCode;

use safeswarm_control::assumption::SearchBudget;
use safeswarm_scenario::Scenario;
use safeswarm_scenario::state_file::Snapshot;
use safeswarm_world::{Outcome, check, eval};

use super::args::{CheckArgs, EvalArgs};
use super::choices;
use super::error::{UsageError, WorldError, json_error};

/// `world check`: exit 0 when the scenario passes, 3 when its κ fails
/// somewhere in the region (or the Guarantee does not hold in guarded mode).
pub fn check_cmd(a: CheckArgs) -> Result<ExitCode, WorldError> {
    positive("--speed-bound", a.speed_bound)?;
    if let Some(p) = a.position_bound {
        positive("--position-bound", p)?;
    }
    let overrides = choices::overrides(None, a.dt, a.agents, a.safety);
    let sc = safeswarm_wire::run_info::resolve(&a.scenario, &overrides)?;
    let bounds = check::Bounds { speed: a.speed_bound, position: a.position_bound };
    let r = check::check(&sc, &bounds, &SearchBudget::default());
    let text =
        if a.json { serde_json::to_string_pretty(&r).map_err(json_error("the check report"))? } else { check_text(&r) };
    safeswarm_os::stdout::print(text.trim_end(), "the check report")?;
    Ok(if r.accepts() { ExitCode::SUCCESS } else { Outcome::Violated.into() })
}

/// A bound of the region: finite and > 0.
fn positive(flag: &str, v: f64) -> Result<(), UsageError> {
    if !(v > 0.0 && v.is_finite()) {
        return Err(UsageError(format!("{flag} must be finite and > 0 (got {v})")));
    }
    Ok(())
}

/// `world eval`: the evaluation as JSON on stdout (exit 0).
pub fn eval_cmd(a: &EvalArgs) -> Result<ExitCode, WorldError> {
    let sc = Scenario::load(&a.scenario)?;
    let instant = Snapshot::load(&a.state, &sc)?;
    let e = eval::evaluate(&sc, &instant);
    let text = serde_json::to_string_pretty(&e).map_err(json_error("the evaluation"))?;
    safeswarm_os::stdout::print(&text, "the evaluation")?;
    Ok(ExitCode::SUCCESS)
}

/// `world check`'s report as text: the κ estimate, the tick bound, the Guarantee.
fn check_text(r: &check::CheckReport) -> String {
    let mut s = String::new();
    w!(s, "{}: valid ({} agents, {} obstacles, {} ticks)", r.scenario, r.agents, r.obstacles, r.ticks);
    w!(s, "Assumption 1 (16) over: {}", r.region);
    for e in &r.estimates {
        let need = match e.required_kappa {
            Some(k) => format!("κ > {k:.3}"),
            None if e.inconclusive => "inconclusive (no state on L_g B = 0 was sampled)".into(),
            None => "none (L_g B ≠ 0 throughout: holds vacuously)".into(),
        };
        let verdict = if e.passes { "passes" } else { "FAILS" };
        w!(s, "  agent {} (class of {}), {}: {} → {}", e.agent, e.class_size, e.neighbor, need, verdict);
    }
    let kappa = if r.passes { "passes over the region" } else { "fails somewhere in the region (exit 3)" };
    w!(s, "κ = {}: {}", r.kappa, kappa);
    let b = &r.dt_bound;
    w!(
        s,
        "tick bound (sampled condition, closing speed {:.3} m/s): dt ≤ {:.3e} s, delay ≤ {:.3e} s; dt = {} s {}",
        b.closing_speed,
        b.dt_max,
        b.delay_max,
        b.dt,
        if b.holds { "fits" } else { "EXCEEDS it (warning: one tick can cross a collision factor's band)" }
    );
    s + &guarantee_text(&r.guarantee)
}

/// The Guarantee's lines of `world check` (docs/design.md §21).
fn guarantee_text(g: &safeswarm_world::guarantee::GuaranteeReport) -> String {
    let verdict = if g.holds { "holds for any nominal controller" } else { "does not hold" };
    let mut s = format!(
        "guarantee (docs/design.md §21, mode {}; a = {} m/s², stopping segments ≤ {:.4} m, speeds ≤ {:.3} m/s): {verdict}\n",
        g.safety_mode, g.brake_accel, g.reach, g.speed_limit
    );
    for reason in &g.reasons {
        s.push_str(&format!("  {reason}\n"));
    }
    if g.safety_mode == "guarded" && !g.holds {
        s.push_str("outside the guarantee (exit 3)\n");
    }
    s
}
