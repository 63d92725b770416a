//! Fixed-memory latency statistics of a run: one histogram per stage over
//! integer nanoseconds, so that memory does not grow with the run's length
//! (a 1 h run at 1 kHz with 64 agents would otherwise hold ~230 M samples).
//! Tick-to-tick jitter is computed as the ticks start, and deadline misses
//! are counted per wall-clock second (bounded by the run's length in
//! seconds).

use safeswarm_host::latency::Latency;
use safeswarm_os::clock::Nanos;
use safeswarm_wire::messages::Command;

const NS_PER_S: u64 = 1_000_000_000;

/// The deadline misses of one second of wall-clock time.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Second {
    /// Agent-ticks whose command missed the deadline.
    pub misses: u64,
    /// Ticks that began in this second.
    pub ticks: u64,
}

/// Per-stage latency of a run (one sample per agent and tick for the agent
/// stages, one per tick for the others).
#[derive(Debug, Clone, Default)]
pub struct Stages {
    /// Sensing published → all commands back, per tick.
    pub round_trip: Latency,
    /// Sensing published → agent received it.
    pub sense_delivery: Latency,
    /// Agent received → agent sent (control plus any injected delay).
    pub agent_compute: Latency,
    /// Agent sent → world received.
    pub command_delivery: Latency,
    /// Validation, handing the tick to the verifier (which runs beside the
    /// loop), truth publication and integration, per tick.
    pub integration: Latency,
    /// Lateness of each tick's start against its schedule (real-time).
    pub tick_lateness: Latency,
    /// |interval between consecutive tick starts − period| (real-time),
    /// skipped periods included.
    pub tick_jitter: Latency,
    /// Whole periods skipped because a tick started a period or more late
    /// (real-time; the schedule re-phases instead of bursting).
    pub skipped_periods: u64,
    /// Agents the world woke itself half a period into a tick, found still
    /// asleep on the previous tick's value of their wave's word (the futex
    /// path: the agent that was to wake its wave was stopped first).
    pub wake_nudged: u64,
    /// Agents that answered in their slot of the wake segment at some tick
    /// (the futex path; the others woke on their events, docs/runtime.md
    /// §18; one that died or whose segment was left later still counts).
    pub segment_agents: u64,
    /// Ticks whose deadline passed, observed or not (real-time).
    pub deadline_ticks: u64,
    /// Per second of wall-clock time from the first tick's start (real-time).
    pub per_second: Vec<Second>,
    /// The tick period, against which jitter is measured.
    period: Nanos,
    /// When the first tick began [ns, CLOCK_MONOTONIC].
    first_start: Option<u64>,
    /// When the latest tick began [ns, CLOCK_MONOTONIC].
    last_start: Option<u64>,
}

impl Stages {
    /// No samples yet, at a tick period of `period` (0 in lockstep).
    #[must_use]
    pub fn new(period: Nanos) -> Self {
        Self { period, ..Self::default() }
    }

    /// The agent stages of one command: sensing sent at `sense_sent`,
    /// received back at `arrived` [ns on the shared monotonic clock]. A late
    /// command (`arrived` None) is read when the world next looks, not when
    /// it arrived: its delivery is not a measurement and is left out.
    pub fn record_agent_stages(&mut self, c: &Command, sense_sent: u64, arrived: Option<u64>) {
        self.sense_delivery.record(Nanos::between(sense_sent, c.received_ns));
        self.agent_compute.record(Nanos::between(c.received_ns, c.sent_ns));
        if let Some(a) = arrived {
            self.command_delivery.record(Nanos::between(c.sent_ns, a));
        }
    }

    /// Records that a real-time tick began at `start_ns`, `late_ns` after
    /// its (re-phased) schedule, and its jitter against the previous start.
    pub fn record_tick_start(&mut self, start_ns: u64, late_ns: u64) {
        self.tick_lateness.record(Nanos(late_ns));
        if let Some(last) = self.last_start {
            self.tick_jitter.record(Nanos(Nanos::between(last, start_ns).0.abs_diff(self.period.0)));
        }
        self.last_start = Some(start_ns);
        self.first_start.get_or_insert(start_ns);
    }

    /// Records that `missed` agents missed the deadline of the tick that
    /// began last ([`Self::record_tick_start`]).
    pub fn record_tick_misses(&mut self, missed: usize) {
        self.deadline_ticks += 1;
        let (Some(first), Some(last)) = (self.first_start, self.last_start) else {
            return;
        };
        let sec = usize::try_from((last - first) / NS_PER_S).unwrap_or(usize::MAX);
        if self.per_second.len() <= sec {
            self.per_second.resize(sec + 1, Second::default());
        }
        self.per_second[sec].misses += missed as u64;
        self.per_second[sec].ticks += 1;
    }
}

/// Timing of a run: the run's stages and, when asked for, the raw floor.
#[derive(Debug, Clone, Default)]
pub struct Timing {
    /// The run.
    pub run: Stages,
    /// The raw iceoryx2 floor: the same fan-out, agents answering at once.
    pub floor: Option<Stages>,
    /// Ticks of the floor whose round trip exceeded the period.
    pub floor_misses: u64,
    /// With `rt`: what the world and each agent were granted.
    pub rt: Option<super::RtReport>,
    /// With remote agents: the round trip of this host's agents alone
    /// (sensing published → their last command), beside `run.round_trip`.
    pub local_round_trip: Option<Latency>,
    /// With remote agents: the bridge's figures (its stage, the link, the
    /// raw Zenoh floor), as it reported them.
    pub bridge: Option<serde_json::Value>,
    /// Real time: each process's CPU per tick (`world stress`'s `cpu`).
    pub cpu: Option<super::CpuFigures>,
    /// The wall time of the tick loop [s] (`drive`): the ticks, with a
    /// recording's opening and closing and the verifier's last ticks;
    /// without the start-up and the tear-down.
    pub ticks_wall_s: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    const US: u64 = 1_000;
    const MS: u64 = 1_000_000;

    /// `got` is `want` to three significant digits (the histogram reports a
    /// bucket's highest value).
    fn assert_near(got: Nanos, want: u64) {
        assert!(got.0 >= want && got.0 - want <= want / 1000, "{got:?} is not {want} ns to 3 digits");
    }

    #[test]
    fn jitter_is_the_interval_error_and_misses_go_by_wall_clock_second() {
        // Starts at 0, 1.02, 1.99, 5.0 ms (three periods skipped), 6.0 ms; 1 ms period.
        let mut s = Stages::new(Nanos(MS));
        for (start, late, missed) in
            [(0, 0, 1), (1_020_000, 20 * US, 0), (1_990_000, 0, 2), (5 * MS, 0, 0), (6 * MS, 0, 3)]
        {
            s.record_tick_start(start, late);
            s.record_tick_misses(missed);
        }
        // Intervals' errors: 20, 30, 2010, 0 µs.
        assert_eq!(s.tick_jitter.len(), 4);
        assert_eq!(s.tick_jitter.quantile(1.0), Nanos(2_010_000), "the skip shows as jitter");
        assert_near(s.tick_jitter.quantile(0.5), 20 * US);
        assert_near(s.tick_jitter.quantile(0.75), 30 * US);
        assert_eq!(s.tick_lateness.quantile(1.0), Nanos(20 * US));
        assert_eq!(s.deadline_ticks, 5);
        assert_eq!(s.per_second, vec![Second { misses: 6, ticks: 5 }], "all within the first second");

        let mut s = Stages::new(Nanos(MS));
        for (start, missed) in [(0, 1), (999 * MS, 1), (1000 * MS, 4), (3500 * MS, 0)] {
            s.record_tick_start(start, 0);
            s.record_tick_misses(missed);
        }
        let sec = |misses, ticks| Second { misses, ticks };
        assert_eq!(s.per_second, vec![sec(2, 2), sec(4, 1), sec(0, 0), sec(0, 1)], "a stalled second has no ticks");
    }

    #[test]
    fn agent_stages_are_differences_of_the_stamps() {
        let mut s = Stages::default();
        let mut c = Command::empty(0, 0, safeswarm_wire::messages::CommandStatus::Ok);
        (c.received_ns, c.sent_ns) = (1_500, 4_000);
        s.record_agent_stages(&c, 1_000, Some(4_250));
        s.record_agent_stages(&c, 1_000, None);
        assert_eq!((s.sense_delivery.len(), s.agent_compute.len(), s.command_delivery.len()), (2, 2, 1));
        assert_eq!(s.sense_delivery.quantile(1.0), Nanos(500));
        assert_eq!(s.agent_compute.quantile(1.0), Nanos(2_500));
        assert_eq!(s.command_delivery.quantile(1.0), Nanos(250));
    }
}
