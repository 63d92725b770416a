//! The raw floor (`--floor-ticks`, `stress`): the same fan-out as the ticks
//! over the same processes and ports, with `Echo` samples the agents answer
//! at once (no control, no integration), at the run's rate. What it
//! measures is the transport alone.

use std::time::{Duration, Instant};

use safeswarm_control::AgentState;
use safeswarm_os::clock::{Nanos, now_ns};
use safeswarm_verify::Ledger;
use safeswarm_wire::messages::{CommandStatus, Mode, Sensing, SensingKind};

use super::connect::POLL;
use super::error::RunError;
use super::schedule::Schedule;
use super::sensing_wire::Wire;
use super::stages::Stages;
use super::timer::DeadlineTimer;

/// How long late echoes get to drain so the run starts clean.
const DRAIN: Duration = Duration::from_millis(20);

/// The floor's settings.
#[derive(Debug, Clone, Copy)]
pub struct FloorOptions {
    /// Ticks to measure.
    pub ticks: u64,
    /// Lockstep or real time.
    pub mode: Mode,
    /// The period [ns] (0: lockstep).
    pub period_ns: u64,
    /// Longest wait for one tick's echoes.
    pub agent_timeout: Duration,
}

/// The floor's stages and the ticks whose echoes did not all come within
/// the period (or the agent timeout).
#[derive(Debug)]
pub struct FloorMeasurement {
    /// The stages.
    pub stages: Stages,
    /// Ticks with a missing echo.
    pub misses: u64,
}

/// Measures the floor.
///
/// # Errors
/// The timer cannot be armed, or a terminating signal came.
pub fn measure(
    wire: &mut Wire<'_>,
    ledger: &mut Ledger,
    timer: &DeadlineTimer,
    o: FloorOptions,
) -> Result<FloorMeasurement, RunError> {
    let mut floor = FloorMeasurement { stages: Stages::new(Nanos(o.period_ns)), misses: 0 };
    let realtime = o.mode == Mode::Realtime;
    let mut schedule = Schedule::new(o.period_ns);
    for k in 0..o.ticks {
        let mut deadline = u64::MAX;
        if realtime {
            let (start, late) = schedule.wait(k);
            floor.stages.record_tick_start(start + late, late);
            deadline = start + o.period_ns;
        }
        let published = now_ns();
        for i in 0..wire.n() {
            let mut s = Sensing::new(k, wire.hash, AgentState::default(), &[], None);
            s.kind = SensingKind::Echo as u32;
            s.sent_ns = now_ns();
            wire.send(i, s);
        }
        if realtime {
            timer.arm(deadline).map_err(RunError::Timer)?;
        }
        let (pending, last_in) = echoes(wire, ledger, &mut floor.stages, (k, published, deadline), o)?;
        let last_in = if pending > 0 {
            floor.misses += 1;
            now_ns()
        } else {
            last_in
        };
        floor.stages.round_trip.record(Nanos::between(published, last_in));
        if realtime {
            floor.stages.record_tick_misses(pending);
        }
    }
    std::thread::sleep(DRAIN);
    for i in 0..wire.n() {
        while wire.receive(i, 0, ledger).is_some() {}
        wire.waiter.drain(i);
    }
    floor.stages.skipped_periods = schedule.skipped;
    Ok(floor)
}

/// Collects tick k's echoes until all came, the deadline passed (real time)
/// or the agent timeout; returns (echoes missing, when the last came).
fn echoes(
    wire: &mut Wire<'_>,
    ledger: &mut Ledger,
    stages: &mut Stages,
    (k, published, deadline): (u64, u64, u64),
    o: FloorOptions,
) -> Result<(usize, u64), RunError> {
    let mut pending: Vec<usize> = (0..wire.n()).collect();
    let mut last_in = published;
    let wait_start = Instant::now();
    while !pending.is_empty() {
        let wake = wire.waiter.wait(POLL);
        if wake.interrupted {
            return Err(RunError::Interrupted("measuring the floor"));
        }
        pending.retain(|&i| {
            let mut done = false;
            while let Some(s) = wire.receive(i, k, ledger) {
                if s.tick == k && s.status == CommandStatus::Echo as u32 {
                    let arrived = now_ns();
                    last_in = last_in.max(arrived);
                    stages.record_agent_stages(&s, published, Some(arrived));
                    done = true;
                }
            }
            !done
        });
        let past_deadline = o.mode == Mode::Realtime && (wake.timer || now_ns() >= deadline);
        if past_deadline || wait_start.elapsed() > o.agent_timeout {
            break;
        }
    }
    Ok((pending.len(), last_in))
}
