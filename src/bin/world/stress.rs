//! `world stress`: its flags checked once into the sweep's options
//! (`safeswarm_world::stress`, docs/runtime.md §13), the sweep, and its
//! report (JSON, or the table of `stress_text`).

use std::io::IsTerminal;
use std::process::ExitCode;

use safeswarm_scenario::Scenario;
use safeswarm_wire::RunName;
use safeswarm_world::stress::{self, StressOptions, StressReport};

use super::args::StressArgs;
use super::choices::{RtPlace, Safety};
use super::error::{UsageError, WorldError, json_error};
use super::{hosts, stress_text};

/// `world stress`: exit 0 clean, 3 violation, 4 degraded (the worst setting's).
pub fn stress_cmd(args: StressArgs) -> Result<ExitCode, WorldError> {
    let json = args.json;
    let (sc, o) = options(args)?;
    let (settings, jitter_us) = (o.delays_us.len(), o.jitter_us);
    let report = stress::stress(&sc, &o, |k, d| {
        eprintln!("world stress: setting {}/{settings}: delay {d} µs, jitter {jitter_us} µs", k + 1);
    })?;
    print(&report, json)?;
    Ok(report.outcome().into())
}

/// The flags checked, in the order a user reads their mistakes: the
/// options of the sweep, the scenario, the agents on other hosts, the run's
/// name.
fn options(a: StressArgs) -> Result<(Scenario, StressOptions), WorldError> {
    let mut o = unchecked(&a);
    stress::validate(&o)?;
    super::bounds::agents_over_the_wire(a.agents)?;
    let sc = safeswarm_wire::run_info::resolve(&a.scenario, &stress::overrides(&o))?;
    super::bounds::over_the_wire(&sc, a.agents.is_some())?;
    let exe = std::env::current_exe().map_err(hosts::JoinError::OwnPath)?;
    let h = a.hosts;
    o.remote = hosts::remote_of(h.listen, h.remote.as_deref(), &h.link, &exe, sc.system.n_agents())?;
    o.wake = a.wake.path(&sc, false, o.remote.as_ref().map_or(&[], |r| r.ids.as_slice()));
    if a.rt && a.rt_place == RtPlace::Auto {
        o.rt_place = a.rt_place.placement(sc.system.n_agents());
    }
    stress::validate_remote(&o)?;
    o.run = match &a.run_name {
        Some(n) => RunName::new(n).map_err(|e| UsageError(e.to_string()))?,
        None => RunName::from_scenario(&format!("stress-{}", sc.name)),
    };
    Ok((sc, o))
}

/// The sweep's options as the flags give them, before any check (the run
/// name and the remote agents come after the scenario).
fn unchecked(a: &StressArgs) -> StressOptions {
    StressOptions {
        run: RunName::from_scenario("stress"),
        rate_hz: a.rate_hz,
        dt: a.dt,
        agents: a.agents,
        duration: a.duration,
        delays_us: a.delay_us.clone(),
        jitter_us: a.jitter_us,
        jitter: a.jitter.kind(),
        seed: a.seed,
        floor_s: a.floor_s,
        rt: a.rt,
        // `auto` is placed once N is known (the library's default until then).
        rt_place: match a.rt_place {
            RtPlace::Auto => safeswarm_os::rt::Placement::Apart,
            p => p.placement(0),
        },
        rt_idle: a.rt_idle.idle(),
        progress: std::io::stderr().is_terminal(),
        exe: None,
        remote: None,
        safety_mode: a.safety.map(Safety::mode),
        wake: safeswarm_wire::wake::WakePath::Events,
    }
}

/// The report on stdout: JSON (one setting: its row alone), else the table.
fn print(report: &StressReport, json: bool) -> Result<(), WorldError> {
    let text = if json {
        match report.rows.as_slice() {
            [one] => serde_json::to_string_pretty(one),
            _ => serde_json::to_string_pretty(report),
        }
        .map_err(json_error("the stress report"))?
    } else {
        stress_text::report(report)
    };
    safeswarm_os::stdout::print(&text, "the stress report")?;
    Ok(())
}
