//! `world replay RECORDING.mcap [--until TICK]`: the report of
//! [`safeswarm_world::replay`] in a few lines on stdout; exit 0 when the
//! replay is identical to the recording, 3 when they differ, 2 for bad
//! input (docs/runtime.md §23).

use std::process::ExitCode;

use safeswarm_wire::exit;
use safeswarm_world::replay::{self, How, Replay};

use super::args::ReplayArgs;
use super::error::WorldError;

/// `world replay`.
pub fn replay_cmd(a: &ReplayArgs) -> Result<ExitCode, WorldError> {
    let r = replay::replay(&a.recording, a.until)?;
    safeswarm_os::stdout::print(&report(&a.recording.display().to_string(), &r), "the replay report")?;
    Ok(ExitCode::from(if r.compared.first.is_some() { exit::VIOLATED } else { exit::CLEAN }))
}

/// The report a person reads.
fn report(file: &str, r: &Replay) -> String {
    let m = &r.meta;
    let mut s = String::new();
    w!(
        s,
        "{file}: recorded by {} of safeswarm {} (recording format {}), {} {} run of {}",
        m.writer,
        m.safeswarm_version,
        m.format_version,
        m.flags.mode,
        if m.flags.in_process { "in-process" } else { "multi-process" },
        m.scenario_path
    );
    if let Some((n, why)) = &r.cut {
        w!(
            s,
            "note: the recording ends in an incomplete record after {n} messages ({why}): compared up to its last complete tick"
        );
    }
    if !r.hash_matches {
        w!(s, "note: the embedded scenario no longer has the recorded run's hash {} (it was edited)", m.scenario_hash);
    }
    w!(
        s,
        "{}",
        match r.how {
            How::Rerun => "replay: ran the embedded scenario again in this process (lockstep is deterministic)",
            How::Commands =>
                "replay: applied the recorded commands (each agent's u per tick) through the truth's integration",
        }
    );
    let v = &r.summary;
    w!(
        s,
        "re-verified: {} ticks, {} safety / {} certificate violations, min margin {} → {}",
        v.ticks,
        v.safety_violations,
        v.certificate_violations,
        v.min_certificate_margin.map_or("-".into(), |x| format!("{x:.4}")),
        v.verdict
    );
    match &r.compared.first {
        None => {
            w!(s, "identical: {} ticks compared, every state, control, certificate and event equal", r.compared.ticks)
        }
        Some(d) => w!(
            s,
            "differ: first at tick {}: {}'s {} ({}): recorded {}, replayed {}",
            d.tick,
            d.subject,
            d.field,
            d.topic,
            d.recorded,
            d.replayed
        ),
    }
    s.trim_end().to_owned()
}
