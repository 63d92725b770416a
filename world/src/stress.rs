//! `world stress SCENARIO --rate-hz HZ` (docs/runtime.md §13): the real processes in
//! real-time mode at a fixed rate, with injected agent compute delay and
//! jitter, the raw iceoryx2 floor measured in the same run, and a report of
//! the latency by stage, the deadline misses and whether safety held. A
//! sweep over several delays gives one row per setting.

use serde::Serialize;

use safeswarm_scenario::Scenario;
use safeswarm_verify::{Percentiles, Summary};
use safeswarm_wire::RunName;
use safeswarm_wire::exit::{self, HasExitCode};
use safeswarm_wire::messages::{JitterKind, Mode};
use safeswarm_wire::run_info::{Injection, Overrides};

use crate::outcome::Outcome;
use crate::runtime::{self, CpuFigures, MultiOptions, RtReport, Stages, Timing};

/// What to stress.
#[derive(Debug, Clone)]
pub struct StressOptions {
    /// Scopes every service of each run.
    pub run: RunName,
    /// Tick rate [Hz]; the scenario's dt becomes 1/rate unless `dt` is given.
    pub rate_hz: f64,
    /// Override the scenario's dt [s].
    pub dt: Option<f64>,
    /// Scale the scenario to N agents.
    pub agents: Option<usize>,
    /// Run length [s of simulated time] (default: the scenario's).
    pub duration: Option<f64>,
    /// The fixed injected delays, one run each [µs].
    pub delays_us: Vec<f64>,
    /// Jitter scale [µs].
    pub jitter_us: f64,
    /// Jitter distribution.
    pub jitter: JitterKind,
    /// Seed of the jitter (agent i draws from seed + i).
    pub seed: u64,
    /// Length of the raw floor before each run [s] (default: the run's
    /// length, so the two have the same number of ticks; 0: none).
    pub floor_s: Option<f64>,
    /// Real-time scheduling for every process.
    pub rt: bool,
    /// Where real time puts the agents (`--rt-place`; needs `rt`).
    pub rt_place: safeswarm_os::rt::Placement,
    /// What idle CPUs do (`--rt-idle`; `sleep` needs `rt`).
    pub rt_idle: safeswarm_os::idle::Idle,
    /// Progress bar on a terminal.
    pub progress: bool,
    /// The children's program, started as `agent` (default: this executable).
    pub exe: Option<std::path::PathBuf>,
    /// Agents on other hosts through a bridge (`--listen`, `--remote`):
    /// one setting only, as each run needs host B's `world join`.
    pub remote: Option<runtime::Remote>,
    /// `--safety paper|sampled` (default: the scenario's mode).
    pub safety_mode: Option<safeswarm_control::sampled::SafetyMode>,
    /// `--wake events|futex` (default events; the floor measures events).
    pub wake: safeswarm_wire::wake::WakePath,
}

/// p50/p90/p99/p99.9 (to three significant digits) and the exact max of
/// every stage [µs].
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct StageFigures {
    /// Sensing published → every command back, per tick.
    pub round_trip: Percentiles,
    /// Sensing published → agent received it, per agent and tick.
    pub sense_delivery: Percentiles,
    /// Agent received → agent sent (control and injected delay).
    pub agent_compute: Percentiles,
    /// Agent sent → world received.
    pub command_delivery: Percentiles,
    /// The world's own work after the commands: validation, observation,
    /// truth publication, integration, per tick.
    pub integration: Percentiles,
    /// How late each tick started against its schedule.
    pub tick_lateness: Percentiles,
    /// Tick-to-tick jitter of the loop: |interval between consecutive tick
    /// starts − period|, skipped periods included.
    pub tick_jitter: Percentiles,
    /// Whole periods skipped because a tick started a period or more late
    /// (the schedule re-phases rather than running ticks back to back).
    pub skipped_periods: u64,
    /// Agents the world woke itself, found asleep half a period into a
    /// tick (the futex path; 0 when every wave woke its own agents).
    pub wake_nudged: u64,
    /// Agents that answered in their slot of the wake segment (the futex
    /// path; the others woke on their events).
    pub segment_agents: u64,
}

impl StageFigures {
    /// The percentiles of a run's stages (to the histograms' three
    /// significant digits; maxima exact).
    #[must_use]
    pub fn of(s: &Stages) -> Self {
        Self {
            round_trip: s.round_trip.percentiles(),
            sense_delivery: s.sense_delivery.percentiles(),
            agent_compute: s.agent_compute.percentiles(),
            command_delivery: s.command_delivery.percentiles(),
            integration: s.integration.percentiles(),
            tick_lateness: s.tick_lateness.percentiles(),
            tick_jitter: s.tick_jitter.percentiles(),
            skipped_periods: s.skipped_periods,
            wake_nudged: s.wake_nudged,
            segment_agents: s.segment_agents,
        }
    }
}

/// Deadline misses of a run.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct Misses {
    /// Agent-ticks whose command came after the deadline.
    pub total: u64,
    /// Agent-ticks of the run.
    pub agent_ticks: u64,
    /// total / agent_ticks.
    pub fraction: f64,
    /// Per agent, 0-based in scenario order.
    pub per_agent: Vec<u64>,
    /// Per second of wall-clock time from the first tick (the last one
    /// partial): whether misses are spread (the loop's own cost) or bunched
    /// (the machine stalled).
    pub per_second: Vec<u64>,
    /// Complete seconds (the last, partial one left out) in which ticks ran
    /// and none missed; a second without ticks (a stall) is not clean.
    pub clean_seconds: u64,
    /// Complete seconds of the run.
    pub complete_seconds: u64,
}

/// The raw floor: the same processes and fan-out answering at once.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct FloorFigures {
    /// Ticks measured.
    pub ticks: u64,
    /// Ticks whose round trip exceeded the period.
    pub misses: u64,
    /// Its stages.
    pub stages: StageFigures,
}

/// The run's round trip over the floor's, per percentile.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct Ratio {
    /// p50 ratio.
    pub p50: f64,
    /// p90 ratio.
    pub p90: f64,
    /// p99 ratio.
    pub p99: f64,
    /// p99.9 ratio.
    pub p999: f64,
    /// max ratio.
    pub max: f64,
}

impl Ratio {
    fn of(run: &Percentiles, floor: &Percentiles) -> Option<Self> {
        let r = |a: f64, b: f64| if b > 0.0 { a / b } else { f64::NAN };
        (floor.p50 > 0.0).then(|| Self {
            p50: r(run.p50, floor.p50),
            p90: r(run.p90, floor.p90),
            p99: r(run.p99, floor.p99),
            p999: r(run.p999, floor.p999),
            max: r(run.max, floor.max),
        })
    }
}

/// One setting of a stress run and what it measured.
#[derive(Debug, Clone, Serialize)]
pub struct StressRow {
    /// Agents N.
    pub agents: usize,
    /// Tick rate [Hz].
    pub rate_hz: f64,
    /// Tick period [µs].
    pub period_us: f64,
    /// Injected fixed delay [µs].
    pub delay_us: f64,
    /// Injected jitter scale [µs].
    pub jitter_us: f64,
    /// `"uniform"` (on [0, J]) or `"pareto"` (shape 2, scale J/2, capped at 100 J).
    pub jitter: &'static str,
    /// Seed of the jitter.
    pub seed: u64,
    /// The wake path the ticks took (`events` or `futex`; `--wake auto`
    /// resolved).
    pub wake: &'static str,
    /// Every field of the run's summary (docs/runtime.md §12), `round_trip_us` among them.
    #[serde(flatten)]
    pub summary: Summary,
    /// No collision, no constraint breach, no runaway.
    pub safety_held: bool,
    /// The certificate's margin stayed ≥ 0 (no certificate violation).
    pub certificate_held: bool,
    /// The run's exit code alone (0, 3 or 4).
    pub exit_code: u8,
    /// Deadline misses.
    pub misses: Misses,
    /// Every stage's percentiles [µs].
    pub stages: StageFigures,
    /// The raw floor measured just before, on the same processes.
    pub floor: Option<FloorFigures>,
    /// Round trip over the floor's.
    pub ratio_to_floor: Option<Ratio>,
    /// With remote agents: the summary's `bridge` object (this host's
    /// round trip beside all agents', the bridge's stage; docs/runtime.md §19).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bridge: Option<serde_json::Value>,
    /// Real-time scheduling granted (with `--rt`).
    pub rt: Option<RtReport>,
    /// Each process's CPU per tick, read at a quarter and three quarters
    /// of the run (docs/performance.md §8).
    pub cpu: Option<CpuFigures>,
}

/// A whole stress test: one row per delay.
#[derive(Debug, Clone, Serialize)]
pub struct StressReport {
    /// The scenario's name.
    pub scenario_name: String,
    /// One per setting, in the order given.
    pub rows: Vec<StressRow>,
    /// The smallest injected delay at which safety or the certificate broke.
    pub first_unsafe_delay_us: Option<f64>,
}

impl StressReport {
    /// The worst outcome over the rows: violation, then degraded, then clean.
    #[must_use]
    pub fn outcome(&self) -> Outcome {
        let codes: Vec<u8> = self.rows.iter().map(|r| r.exit_code).collect();
        if codes.contains(&Outcome::Violated.code()) {
            Outcome::Violated
        } else if codes.contains(&Outcome::Degraded.code()) {
            Outcome::Degraded
        } else {
            Outcome::Clean
        }
    }
}

/// Slowest tick rate of a real-time run [Hz]: a tick's deadline sleep
/// lasts at most a second, so Ctrl-C is honoured within one.
pub const MIN_RATE_HZ: f64 = 1.0;
/// Fastest tick rate of a real-time run [Hz].
pub const MAX_RATE_HZ: f64 = 100_000.0;
/// Longest raw floor [s] (a day).
pub const MAX_FLOOR_S: f64 = 86_400.0;

/// Why a stress test could not run.
#[derive(Debug, thiserror::Error)]
pub enum StressError {
    /// A bad option (exit 2).
    #[error("{0}")]
    Usage(String),
    /// A run of the sweep failed.
    #[error(transparent)]
    Run(#[from] runtime::RunError),
}

impl HasExitCode for StressError {
    fn exit_code(&self) -> u8 {
        match self {
            StressError::Usage(_) => exit::USAGE,
            StressError::Run(e) => e.exit_code(),
        }
    }
}

/// The name of a jitter distribution in reports.
#[must_use]
pub fn jitter_name(j: JitterKind) -> &'static str {
    match j {
        JitterKind::Uniform => "uniform",
        JitterKind::Pareto => "pareto",
    }
}

/// Checks the options that the scenario's own validation cannot see.
///
/// # Errors
/// A rate, delay, jitter or floor length out of range.
pub fn validate(o: &StressOptions) -> Result<(), StressError> {
    use safeswarm_scenario::error::short_number;
    let bad = |m: String| Err(StressError::Usage(m));
    if !(MIN_RATE_HZ..=MAX_RATE_HZ).contains(&o.rate_hz) {
        return bad(format!("--rate-hz must be in [{MIN_RATE_HZ}, {MAX_RATE_HZ}] (got {})", short_number(o.rate_hz)));
    }
    if o.delays_us.is_empty() {
        return bad("--delay-us needs at least one value".into());
    }
    if let Some(d) = o.delays_us.iter().find(|d| !(d.is_finite() && **d >= 0.0 && **d <= 10e6)) {
        return bad(format!("--delay-us must be in [0, 10000000] µs (got {})", short_number(*d)));
    }
    if !(o.jitter_us.is_finite() && o.jitter_us >= 0.0 && o.jitter_us <= 10e6) {
        return bad(format!("--jitter-us must be in [0, 10000000] µs (got {})", short_number(o.jitter_us)));
    }
    if let Some(f) = o.floor_s
        && !(0.0..=MAX_FLOOR_S).contains(&f)
    {
        return bad(format!("--floor-s must be in [0, {MAX_FLOOR_S}] s (got {})", short_number(f)));
    }
    if !o.rt && o.rt_place != safeswarm_os::rt::Placement::Apart {
        return bad(format!("--rt-place {} places real-time processes: it needs --rt", o.rt_place.name()));
    }
    if !o.rt && o.rt_idle != safeswarm_os::idle::Idle::Poll {
        return bad(format!("--rt-idle {} says what idle CPUs do in real time: it needs --rt", o.rt_idle.name()));
    }
    validate_remote(o)
}

/// Checks that agents on other hosts come with one setting only: host B's
/// `world join` joins one run. [`validate`] checks it too; a command line
/// whose remote agents are known only once the scenario is read checks it
/// then.
///
/// # Errors
/// `remote` with more than one delay.
pub fn validate_remote(o: &StressOptions) -> Result<(), StressError> {
    if o.remote.is_some() && o.delays_us.len() > 1 {
        return Err(StressError::Usage(
            "--remote runs one setting (host B joins each run): give one --delay-us value".into(),
        ));
    }
    Ok(())
}

/// The overrides of a stress run: dt = 1/rate unless given, so that
/// simulated time runs at wall-clock speed.
#[must_use]
pub fn overrides(o: &StressOptions) -> Overrides {
    Overrides {
        duration: o.duration,
        dt: Some(o.dt.unwrap_or(1.0 / o.rate_hz)),
        agents: o.agents,
        safety_mode: o.safety_mode,
        wake: o.wake,
    }
}

/// Runs every setting in turn on `scenario` (already resolved with
/// [`overrides`]); `before` is told each setting as it starts.
///
/// # Errors
/// A run fails (iceoryx2, the agents, the name in use).
pub fn stress(
    scenario: &Scenario,
    o: &StressOptions,
    mut before: impl FnMut(usize, f64),
) -> Result<StressReport, StressError> {
    let n = scenario.system.n_agents();
    let ticks = scenario.ticks() + 1;
    let floor_ticks = o.floor_s.map_or(ticks, |s| (s * o.rate_hz).round() as u64);
    let mut rows = Vec::with_capacity(o.delays_us.len());
    for (k, &delay_us) in o.delays_us.iter().enumerate() {
        before(k, delay_us);
        let mut m = MultiOptions::new(o.run.clone());
        if let Some(d) = &o.exe {
            m.exe.clone_from(d);
        }
        m.mode = Mode::Realtime;
        m.rate_hz = Some(o.rate_hz);
        m.progress = o.progress;
        m.overrides = overrides(o);
        m.floor_ticks = floor_ticks;
        m.rt = o.rt;
        m.rt_place = o.rt_place;
        m.rt_idle = o.rt_idle;
        m.remote.clone_from(&o.remote);
        m.injection = Injection { delay_us, jitter_us: o.jitter_us, jitter: o.jitter, seed: o.seed };
        let (outcome, summary, timing) = runtime::run_multi_process(scenario, &m)?;
        rows.push(row(o, n, delay_us, outcome, summary, timing));
        // SIGINT, SIGTERM or SIGHUP ends the sweep with the rows so far.
        if safeswarm_os::signals::requested().is_some() {
            break;
        }
    }
    let first_unsafe_delay_us =
        rows.iter().filter(|r| !(r.safety_held && r.certificate_held)).map(|r| r.delay_us).min_by(f64::total_cmp);
    Ok(StressReport { scenario_name: scenario.name.clone(), rows, first_unsafe_delay_us })
}

fn row(o: &StressOptions, n: usize, delay_us: f64, outcome: Outcome, summary: Summary, t: Timing) -> StressRow {
    let stages = StageFigures::of(&t.run);
    let bridge = runtime::bridge_figures(&t);
    let floor = t.floor.as_ref().map(|f| FloorFigures {
        ticks: f.round_trip.len(),
        misses: t.floor_misses,
        stages: StageFigures::of(f),
    });
    let ratio_to_floor = floor.as_ref().and_then(|f| Ratio::of(&stages.round_trip, &f.stages.round_trip));
    // Every tick whose deadline passed, observed or not (a run stopped by
    // a runaway in its controls counts that tick; one stopped by a failed
    // control, not).
    let agent_ticks = t.run.deadline_ticks * n as u64;
    let buckets = &t.run.per_second;
    let per_second: Vec<u64> = buckets.iter().map(|b| b.misses).collect();
    let complete = &buckets[..buckets.len().saturating_sub(1)];
    let misses = Misses {
        total: summary.deadline_misses,
        agent_ticks,
        fraction: if agent_ticks > 0 { summary.deadline_misses as f64 / agent_ticks as f64 } else { 0.0 },
        per_agent: summary.deadline_misses_per_agent.clone(),
        per_second,
        clean_seconds: complete.iter().filter(|b| b.misses == 0 && b.ticks > 0).count() as u64,
        complete_seconds: complete.len() as u64,
    };
    StressRow {
        agents: n,
        rate_hz: o.rate_hz,
        period_us: 1e6 / o.rate_hz,
        delay_us,
        jitter_us: o.jitter_us,
        jitter: jitter_name(o.jitter),
        seed: o.seed,
        wake: o.wake.name(),
        safety_held: summary.safety_violations == 0 && summary.runaway.is_none(),
        certificate_held: summary.certificate_violations == 0,
        exit_code: outcome.code(),
        summary,
        misses,
        stages,
        floor,
        ratio_to_floor,
        bridge,
        rt: t.rt,
        cpu: t.cpu,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ratio_is_per_percentile_and_absent_without_a_floor() {
        let run = Percentiles { p50: 300.0, p90: 400.0, p99: 600.0, p999: 900.0, max: 1000.0 };
        let floor = Percentiles { p50: 200.0, p90: 400.0, p99: 500.0, p999: 900.0, max: 2000.0 };
        let r = Ratio::of(&run, &floor).expect("a floor");
        assert_eq!((r.p50, r.p90, r.p99, r.p999, r.max), (1.5, 1.0, 1.2, 1.0, 0.5));
        assert!(Ratio::of(&run, &Percentiles::default()).is_none());
    }

    #[test]
    fn options_are_checked() {
        let o = StressOptions {
            run: RunName::new("x").expect("name"),
            rate_hz: 1000.0,
            dt: None,
            agents: None,
            duration: None,
            delays_us: vec![0.0],
            jitter_us: 0.0,
            jitter: JitterKind::Uniform,
            seed: 0,
            floor_s: None,
            rt: false,
            rt_place: safeswarm_os::rt::Placement::Apart,
            rt_idle: safeswarm_os::idle::Idle::Poll,
            progress: false,
            exe: None,
            remote: None,
            safety_mode: None,
            wake: safeswarm_wire::wake::WakePath::Events,
        };
        assert!(validate(&o).is_ok());
        assert_eq!(overrides(&o).dt, Some(0.001));
        for bad in [
            StressOptions { rate_hz: 0.0, ..o.clone() },
            StressOptions { rate_hz: f64::NAN, ..o.clone() },
            StressOptions { delays_us: vec![], ..o.clone() },
            StressOptions { delays_us: vec![0.0, -1.0], ..o.clone() },
            StressOptions { jitter_us: f64::INFINITY, ..o.clone() },
            StressOptions { floor_s: Some(-1.0), ..o.clone() },
            StressOptions {
                delays_us: vec![0.0, 1.0],
                remote: Some(runtime::Remote {
                    ids: vec![1],
                    listen: "tcp/127.0.0.1:1".into(),
                    security: safeswarm_wire::remote::LinkSecurity::Plaintext,
                    bridge: std::path::PathBuf::from("/nonexistent"),
                }),
                ..o.clone()
            },
        ] {
            assert!(validate(&bad).is_err());
        }
    }
}
