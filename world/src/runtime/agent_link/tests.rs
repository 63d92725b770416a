//! Table tests of the link state machine and the command classification:
//! every transition (greeted, on time, late, stale, forged, hung, dead,
//! restarted, recovered). Forged commands never reach [`classify`]: the
//! gate drops them first (its own test is tests/impostor.rs).

use safeswarm_verify::EventKind;
use safeswarm_wire::messages::{Command, CommandStatus, Mode};

use super::*;

const HASH: u64 = 0xfeed;

fn command(tick: u64, status: CommandStatus) -> Command {
    Command::empty(tick, HASH, status)
}

fn nan(tick: u64) -> Command {
    let mut c = command(tick, CommandStatus::Ok);
    c.u[0] = f64::NAN;
    c
}

fn expect(tick: u64, applied: Option<u64>, mode: Mode, healthy: bool) -> Expect {
    Expect { tick, hash: HASH, applied, mode, healthy }
}

#[test]
fn classify_table() {
    use CommandStatus::{ControlError, Echo, Hello, Ok as Good, Rejected as Refused};
    use Mode::{Lockstep, Realtime};
    let foreign = Command::empty(5, HASH + 1, Good);
    let mut future_hello = command(u64::MAX, Hello);
    future_hello.tick = u64::MAX;
    #[rustfmt::skip]
    let rows: Vec<(&str, Command, Expect, Verdict)> = vec![
        ("on time", command(5, Good), expect(5, Some(4), Lockstep, true), Verdict::OnTime),
        ("on time, real time", command(5, Good), expect(5, Some(4), Realtime, true), Verdict::OnTime),
        ("greeting during a tick", command(0, Hello), expect(5, Some(4), Lockstep, true), Verdict::Ignored),
        ("hello with tick MAX", future_hello, expect(5, None, Lockstep, true), Verdict::Ignored),
        ("echo", command(5, Echo), expect(5, None, Lockstep, true), Verdict::Ignored),
        ("late and newer, real time", command(3, Good), expect(5, Some(2), Realtime, true), Verdict::Late),
        ("late, nothing applied yet", command(3, Good), expect(5, None, Realtime, true), Verdict::Late),
        ("late but older than applied", command(3, Good), expect(5, Some(4), Realtime, true), Verdict::Stale),
        ("replay of the applied one", command(4, Good), expect(5, Some(4), Realtime, true), Verdict::Stale),
        ("late in lockstep is stale", command(3, Good), expect(5, Some(2), Lockstep, true), Verdict::Stale),
        ("an old refusal", command(3, Refused), expect(5, Some(4), Lockstep, true), Verdict::Stale),
        ("another run's hash", foreign, expect(5, Some(4), Lockstep, true), Verdict::Rejected),
        ("a future tick", command(6, Good), expect(5, Some(4), Lockstep, true), Verdict::Rejected),
        ("tick MAX", command(u64::MAX, Good), expect(5, Some(4), Lockstep, true), Verdict::Rejected),
        ("unknown status", Command { status: 99, ..command(5, Good) }, expect(5, None, Lockstep, true), Verdict::Rejected),
        ("NaN on time", nan(5), expect(5, Some(4), Lockstep, true), Verdict::NonFinite),
        ("NaN late, real time", nan(3), expect(5, Some(4), Realtime, true), Verdict::NonFinite),
        ("NaN late, lockstep", nan(3), expect(5, Some(4), Lockstep, true), Verdict::Stale),
        ("control failed on time", command(5, ControlError), expect(5, Some(4), Lockstep, true), Verdict::ControlFailed),
        ("control failed late, newer", command(3, ControlError), expect(5, Some(2), Realtime, true), Verdict::ControlFailed),
        ("control failed, older", command(3, ControlError), expect(5, Some(4), Realtime, true), Verdict::Stale),
        ("faulty: valid on time rejoins", command(5, Good), expect(5, Some(1), Realtime, false), Verdict::OnTime),
        ("faulty: NaN on time", nan(5), expect(5, Some(1), Lockstep, false), Verdict::Rejected),
        ("faulty: control failed", command(5, ControlError), expect(5, Some(1), Lockstep, false), Verdict::Rejected),
        ("faulty: foreign hash", foreign, expect(5, Some(1), Lockstep, false), Verdict::Rejected),
        ("faulty: an old one", command(4, Good), expect(5, Some(1), Realtime, false), Verdict::Stale),
        ("faulty: a hello", command(9, Hello), expect(5, Some(1), Lockstep, false), Verdict::Ignored),
    ];
    for (what, c, e, want) in rows {
        assert_eq!(classify(&c, &e), want, "{what}");
    }
}

/// The health after each event, and the kind of each fault reported.
type Trace = (Vec<Health>, Vec<Option<EventKind>>);

/// Runs `events` from a fresh link.
fn trace(events: Vec<LinkEvent>) -> Trace {
    let mut link = AgentLink::default();
    events.into_iter().map(|e| (link.on(e).map(|f| f.kind), link.health())).map(|(f, h)| (h, f)).unzip()
}

#[test]
fn link_transition_table() {
    use EventKind::{AgentDead, AgentHung, AgentInvalid, AgentRecovered, AgentRestarted};
    use Health::{Dead, Hung, Invalid, Ok};
    let applied = |tick| LinkEvent::Applied { tick };
    let exited = LinkEvent::Exited { status: Some("exit status: 1".into()) };
    #[rustfmt::skip]
    let rows: Vec<(&str, Vec<LinkEvent>, Trace)> = vec![
        ("greeted", vec![LinkEvent::Hello], (vec![Ok], vec![None])),
        ("on time", vec![LinkEvent::Hello, applied(0)], (vec![Ok, Ok], vec![None, None])),
        ("lockstep hang", vec![applied(0), LinkEvent::TimedOut { tick: 1, ms: 1000 }], (vec![Ok, Hung], vec![None, Some(AgentHung)])),
        ("hung, then recovered", vec![LinkEvent::TimedOut { tick: 1, ms: 10 }, applied(7)], (vec![Hung, Ok], vec![Some(AgentHung), None])),
        ("a lying agent is invalid once", vec![LinkEvent::NonFinite, LinkEvent::NonFinite], (vec![Invalid, Invalid], vec![Some(AgentInvalid), None])),
        ("invalid, then recovered", vec![LinkEvent::NonFinite, applied(3)], (vec![Invalid, Ok], vec![Some(AgentInvalid), None])),
        ("dead", vec![applied(0), exited.clone()], (vec![Ok, Dead], vec![None, Some(AgentDead)])),
        ("restarted, rejoined", vec![exited.clone(), LinkEvent::Restarted { pid: Some(42) }, LinkEvent::Rejoined { at: 9 }],
            (vec![Dead, Hung, Ok], vec![Some(AgentDead), Some(AgentRestarted), Some(AgentRecovered)])),
        ("restarted, answers in real time", vec![exited, LinkEvent::Restarted { pid: None }, applied(12)],
            (vec![Dead, Hung, Ok], vec![Some(AgentDead), Some(AgentRestarted), None])),
    ];
    for (what, events, want) in rows {
        assert_eq!(trace(events), want, "{what}");
    }
}

#[test]
fn real_time_misses_hang_an_agent_only_when_silent() {
    let mut link = AgentLink::default();
    let miss = |tick, late_answer| LinkEvent::Missed { tick, late_answer };
    for k in 0..u64::from(HUNG_AFTER_MISSES) * 2 {
        // A late answer every other tick: stale, never hung.
        assert_eq!(link.on(miss(k, k % 2 == 1)), None, "tick {k}");
    }
    assert_eq!((link.health(), link.misses()), (Health::Ok, 2 * HUNG_AFTER_MISSES));
    for k in 1..HUNG_AFTER_MISSES {
        assert_eq!(link.on(miss(u64::from(k), false)), None, "silent miss {k}");
    }
    let fault = link.on(miss(0, false)).expect("the 200th silent miss hangs it");
    assert_eq!((fault.kind, link.health()), (EventKind::AgentHung, Health::Hung));
    assert_eq!(fault.detail(3, "braking it"), "agent 3 missed 200 deadlines in a row; braking it");
}

#[test]
fn applying_a_command_keeps_its_terms_and_tick() {
    let mut link = AgentLink::default();
    let mut c = command(8, CommandStatus::Ok);
    c.u = [1.0, 2.0, 0.0];
    c.barrier = 0.5;
    c.active = 2;
    assert_eq!(link.apply(&c), None);
    assert_eq!(link.applied_tick(), Some(8));
    assert_eq!((link.applied.u, link.applied.barrier, link.applied.active), (c.u(), 0.5, 2));
    assert_eq!(AgentLink::recovered().detail(1, "x"), "agent 1 answers again; its commands are applied");
}
