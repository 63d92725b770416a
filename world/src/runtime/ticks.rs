//! A multi-process run, in call order: the [`Session`] (namespace, ports,
//! children), the [`Waiter`], the connection, the raw floor, then the one
//! tick loop ([`drive`]) with the agent processes as its [`Remote`] source;
//! the session's drop tears everything down however the run ended.

use std::time::Instant;

use safeswarm_os::clock::Nanos;
use safeswarm_os::idle::IdleGrant;
use safeswarm_os::{rt, signals};
use safeswarm_scenario::Scenario;
use safeswarm_verify::Summary;
use safeswarm_wire::messages::Sensing;

use super::MultiOptions;
use super::agent_link::AgentLink;
use super::error::RunError;
use super::floor::{self, FloorOptions};
use super::gate::Gate;
use super::remote::Remote;
use super::sensing_wire::Wire;
use super::session::Session;
use super::stages::{Stages, Timing};
use super::timer::DeadlineTimer;
use super::waiter::{self, Waiter};
use crate::drive::{DriveOptions, Ended, Judges, Observe, Stop, drive};
use crate::outcome::Outcome;

/// The real-time scheduling the processes of a run hold, read back from the
/// kernel: the world's when it asked, the agents' after the last tick.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct RtReport {
    /// `--rt-place`: apart, shared or together.
    pub placement: &'static str,
    /// The world.
    pub world: rt::Grant,
    /// Agent i (`refused` stays empty: agents print their own refusals).
    pub agents: Vec<rt::Grant>,
    /// The bridge (`--remote`) as the run ended (`refused` stays empty:
    /// it prints its own).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bridge: Option<rt::Grant>,
    /// What idle CPUs did (`--rt-idle`).
    pub idle: IdleGrant,
}

/// Runs the scenario with one process per agent; returns the outcome, the
/// world's own summary (from the same verifier as in-process runs) and the
/// timing.
///
/// # Errors
/// The run name is in use ([`RunError::Namespace`]), iceoryx2 fails, or the
/// agents do not connect.
pub fn run_multi_process(scenario: &Scenario, o: &MultiOptions) -> Result<(Outcome, Summary, Timing), RunError> {
    let start = Instant::now();
    super::remote::refuse_foreign(scenario, o)?;
    let mut session = Session::open(scenario, o)?;
    let result = run_session(scenario, o, &mut session, start);
    let bridge_rt = session.bridge_grant();
    let monitor_status = session.close();
    let bridge = session.take_bridge_figures();
    drop(session);
    let (outcome, mut summary, mut timing) = result?;
    timing.bridge = bridge;
    if let Some(rt) = timing.rt.as_mut() {
        rt.bridge = bridge_rt;
    }
    summary.wall_time = start.elapsed().as_secs_f64();
    if o.monitor.is_some()
        && let Some(status) = monitor_status
        && !status.success()
        && status.code() != Some(3)
    {
        eprintln!("world: the monitor exited with {status}");
    }
    Ok((outcome, summary, timing))
}

/// The run inside an open session: connect, measure the floor, drive.
fn run_session(
    scenario: &Scenario,
    o: &MultiOptions,
    session: &mut Session,
    start: Instant,
) -> Result<(Outcome, Summary, Timing), RunError> {
    let n = scenario.system.n_agents();
    let period_ns = if session.rate_hz > 0.0 { (1e9 / session.rate_hz).round() as u64 } else { 0 };
    let waitset = waiter::waitset()?;
    let timer = DeadlineTimer::new().map_err(RunError::Timer)?;
    let listeners = session.ports.agents.iter().map(|a| &a.done).collect();
    let waiter = Waiter::new(&waitset, listeners, &timer)?;
    let hash = session.info.hash;
    let waiter = Box::new(waiter);
    let scratch = Box::new(Sensing::stop(hash));
    let mut wire =
        Wire { ports: &session.ports, children: &mut session.children, waiter, gate: Gate::default(), hash, scratch };
    let mut judges = Judges::new(scenario);
    let mut links = vec![AgentLink::default(); n];
    wire.connect(&mut links, &mut judges.ledger, o.connect_timeout)?;
    if o.monitor.is_some() {
        wire.await_monitor(o.connect_timeout)?;
    }
    let mut timing = Timing {
        run: Stages::new(Nanos(period_ns)),
        local_round_trip: o.remote.as_ref().map(|_| safeswarm_host::Latency::new()),
        ..Timing::default()
    };
    timing.rt = session.world_rt.clone().map(|world| RtReport {
        placement: o.rt_place.name(),
        world,
        agents: Vec::new(), // after the last tick: `Remote::read_agent_grants`
        bridge: None,       // as the run ends: `Session::bridge_grant`
        idle: session.idle_rt.clone().unwrap_or_default(),
    });
    // Made before the floor: the agents open and map it while they wait
    // for their first tick (they use it once a tick word moves).
    let segment = super::remote::make_segment(scenario, o);
    if o.floor_ticks > 0 {
        let fo = FloorOptions { ticks: o.floor_ticks, mode: o.mode, period_ns, agent_timeout: o.agent_timeout };
        let f = floor::measure(&mut wire, &mut judges.ledger, &timer, fo)?;
        (timing.floor, timing.floor_misses) = (Some(f.stages), f.misses);
    }
    let mut remote = Remote::new(scenario, o, wire, links, (&timer, period_ns), timing, segment);
    remote.prime_segment();
    let drive_options = DriveOptions {
        record: o.record.clone(),
        progress: o.progress,
        observe: Observe::Beside,
        run_meta: o.run_meta.clone(),
    };
    let ticks_start = Instant::now();
    let ended = drive(scenario, &mut remote, &mut judges, &drive_options)?;
    remote.timing.ticks_wall_s = ticks_start.elapsed().as_secs_f64();
    read_back(&mut remote);
    let summary = judges.ledger.merged(judges.verifier.summary(start.elapsed().as_secs_f64()));
    Ok(conclude(o, ended, summary, std::mem::take(&mut remote.timing)))
}

/// What the run's timing takes from the agents and the kernel once the
/// ticks are over.
fn read_back(remote: &mut Remote<'_>) {
    remote.read_agent_grants();
    remote.timing.run.skipped_periods = remote.skipped_periods();
    remote.timing.run.segment_agents = remote.agents_on_segment();
    remote.timing.cpu = remote.cpu_figures();
}

/// The outcome and summary of a driven run (an interrupted one is degraded).
fn conclude(o: &MultiOptions, ended: Ended, mut summary: Summary, timing: Timing) -> (Outcome, Summary, Timing) {
    summary.round_trip_us = Some(timing.run.round_trip.percentiles());
    let mut outcome = Outcome::of(&summary);
    if ended.stop == Stop::Interrupted {
        let sig = signals::requested().map_or_else(|| "interrupted".to_owned(), signals::name);
        eprintln!("world: {sig} at tick {}; stopping every process of run {}", ended.last_tick, o.run);
        summary.verdict = "interrupted".into();
        if outcome == Outcome::Clean {
            outcome = Outcome::Degraded;
        }
    }
    (outcome, summary, timing)
}
