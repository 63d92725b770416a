//! End-to-end tests of `world stress`: the real processes in real-time mode.
//! They read the report into typed rows and assert what it contains, counts
//! and concludes, never a latency figure. Their verdicts are known whatever
//! the machine's speed: the swap's first 0.6 s without injected delay, and
//! lanes of agents too far apart to ever sense each other (δ = 0, so a late
//! command can change a path but never safety).

mod common;

use std::path::{Path, PathBuf};

use common::{PAPER_BARRIER, Scratch, leftovers, run_name, scenario, world};
use serde::Deserialize;

/// p50/p90/p99/p99.9/max [µs].
#[derive(Debug, Deserialize)]
struct Percentiles {
    p50: f64,
    p90: f64,
    p99: f64,
    p999: f64,
    max: f64,
}

impl Percentiles {
    /// Ordered, finite and non-negative.
    fn check(&self, what: &str) {
        let v = [self.p50, self.p90, self.p99, self.p999, self.max];
        assert!(v.iter().all(|x| x.is_finite() && *x >= 0.0), "{what}: {self:?}");
        assert!(v.windows(2).all(|w| w[0] <= w[1]), "{what} not ordered: {self:?}");
    }
}

#[derive(Debug, Deserialize)]
struct Stages {
    round_trip: Percentiles,
    sense_delivery: Percentiles,
    agent_compute: Percentiles,
    command_delivery: Percentiles,
    integration: Percentiles,
    tick_lateness: Percentiles,
    tick_jitter: Percentiles,
    skipped_periods: u64,
}

impl Stages {
    fn check(&self, what: &str) {
        for (name, p) in [
            ("round_trip", &self.round_trip),
            ("sense_delivery", &self.sense_delivery),
            ("agent_compute", &self.agent_compute),
            ("command_delivery", &self.command_delivery),
            ("integration", &self.integration),
            ("tick_lateness", &self.tick_lateness),
            ("tick_jitter", &self.tick_jitter),
        ] {
            p.check(&format!("{what}.{name}"));
        }
        assert!(self.round_trip.max > 0.0, "{what}: a round trip takes time: {:?}", self.round_trip);
    }
}

#[derive(Debug, Deserialize)]
struct Misses {
    total: u64,
    agent_ticks: u64,
    fraction: f64,
    per_agent: Vec<u64>,
    per_second: Vec<u64>,
    clean_seconds: u64,
    complete_seconds: u64,
}

#[derive(Debug, Deserialize)]
struct Floor {
    ticks: u64,
    misses: u64,
    stages: Stages,
}

#[derive(Debug, Deserialize)]
struct Fault {
    kind: String,
}

/// A violation or a runaway.
#[derive(Debug, Deserialize)]
struct Event {
    tick: u64,
    kind: String,
    agents: Vec<usize>,
    detail: String,
}

/// One setting: its options, the run's summary (flattened) and the timing.
#[derive(Debug, Deserialize)]
struct Row {
    agents: usize,
    rate_hz: f64,
    period_us: f64,
    delay_us: f64,
    jitter_us: f64,
    jitter: String,
    seed: u64,
    scenario: String,
    ticks: u64,
    sim_time: f64,
    wall_time: f64,
    min_agent_distance: Option<f64>,
    min_obstacle_distance: Option<f64>,
    min_c: Option<f64>,
    #[serde(rename = "min_ln_H")]
    min_ln_h: Option<f64>,
    min_certificate_margin: Option<f64>,
    safety_violations: u64,
    certificate_violations: u64,
    assumption1_violations: u64,
    max_control_norm: Option<f64>,
    deadline_misses: u64,
    deadline_misses_per_agent: Vec<u64>,
    max_goal_error: Option<f64>,
    runaway: Option<Event>,
    faults: Vec<Fault>,
    stale_commands: u64,
    round_trip_us: Percentiles,
    verdict: String,
    safety_held: bool,
    certificate_held: bool,
    exit_code: u8,
    misses: Misses,
    stages: Stages,
    floor: Option<Floor>,
    ratio_to_floor: Option<Percentiles>,
    rt: Option<serde_json::Value>,
    cpu: Option<Cpu>,
}

/// A stress row's `cpu`.
#[derive(Debug, Deserialize)]
struct Cpu {
    window_s: f64,
    world: Vec<ThreadCpu>,
    agents_measured: usize,
    agent_mean_us: f64,
    agent_max_us: f64,
    cpus: f64,
    available_cpus: usize,
}

#[derive(Debug, Deserialize)]
struct ThreadCpu {
    name: String,
    us_per_tick: f64,
}

impl Row {
    /// Safe: no violation of any kind, verdict and exit code agreeing.
    fn assert_safe(&self) {
        assert_eq!((self.safety_violations, self.certificate_violations), (0, 0), "{self:?}");
        assert!(self.runaway.is_none(), "{:?}", self.runaway);
        assert!(self.safety_held && self.certificate_held, "{self:?}");
        assert_eq!((self.verdict.as_str(), self.exit_code), ("safe", 0), "{self:?}");
    }

    /// Every process's CPU per tick was read, between a quarter and three
    /// quarters of the run: the tick loop's thread and every agent ran,
    /// and together they used no more CPUs than there are.
    fn assert_cpu_read(&self) {
        let c = self.cpu.as_ref().expect("a real-time run reports its CPU per tick");
        assert!(c.window_s > 0.0 && c.window_s <= self.wall_time, "{c:?}");
        let tick_loop = c.world.iter().find(|t| t.name == "world").expect("the tick loop's thread");
        assert!(tick_loop.us_per_tick > 0.0 && tick_loop.us_per_tick <= self.period_us, "{c:?}");
        assert_eq!(c.agents_measured, self.agents, "every agent read twice: {c:?}");
        assert!(c.agent_mean_us > 0.0 && c.agent_mean_us <= c.agent_max_us, "{c:?}");
        assert!(c.cpus > 0.0 && c.cpus <= c.available_cpus as f64 * 1.05, "{c:?}");
    }

    /// The miss counts agree with one another and with the summary's.
    fn assert_misses_add_up(&self) {
        let m = &self.misses;
        assert_eq!(m.per_agent, self.deadline_misses_per_agent);
        assert_eq!(m.per_agent.len(), self.agents);
        assert_eq!(m.total, m.per_agent.iter().sum::<u64>(), "the total is the sum over agents");
        assert_eq!(m.total, self.deadline_misses);
        assert_eq!(m.total, m.per_second.iter().sum::<u64>(), "and the sum over seconds");
        assert_eq!(m.agent_ticks, self.ticks * self.agents as u64, "every tick's deadline passed");
        assert!((m.fraction - m.total as f64 / m.agent_ticks as f64).abs() < 1e-12, "{m:?}");
        assert_eq!(m.complete_seconds + 1, m.per_second.len() as u64, "the last second is partial");
        assert!(m.clean_seconds <= m.complete_seconds);
    }
}

#[derive(Debug, Deserialize)]
struct Report {
    scenario_name: String,
    rows: Vec<Row>,
    first_unsafe_delay_us: Option<f64>,
}

/// Runs `world stress SCENARIO` with `args`; returns (exit code, stdout, stderr).
fn stress(path: &Path, run: &str, args: &[&str]) -> (i32, String, String) {
    let out = world().arg("stress").arg(path).args(["--run-name", run]).args(args).output().expect("world runs");
    let text = |b: &[u8]| String::from_utf8_lossy(b).into_owned();
    (out.status.code().unwrap_or(-1), text(&out.stdout), text(&out.stderr))
}

fn parse<T: serde::de::DeserializeOwned>(stdout: &str) -> T {
    serde_json::from_str(stdout).unwrap_or_else(|e| panic!("stdout is not a report ({e}): {stdout}"))
}

/// Four agents in lanes 5 m apart (beyond R = 2 m), each driven 3 m along
/// its own lane: nobody ever senses anybody, so δ = 0 and the run is safe
/// whatever the commands' timing.
fn lanes(dir: &Scratch) -> PathBuf {
    lanes_scenario(dir, "lanes", 4, "1.0")
}

/// `agents` agents in lanes 5 m apart (beyond R), each 3 m from its target
/// along its lane, swapping with gain `k1` [1/s²] (k2 = 1 /s), for 1 s.
fn lanes_scenario(dir: &Scratch, name: &str, agents: u32, k1: &str) -> PathBuf {
    let mut text = format!(
        r#"name = "{name}"
dim = 2
[simulation]
duration = 1.0
{PAPER_BARRIER}
[defaults]
dynamics = {{ model = "double_integrator" }}
constraint = {{ kind = "none" }}
nominal = {{ kind = "swap", k1 = {k1}, k2 = 1.0 }}
"#
    );
    for i in 0..agents {
        let y = 5.0 * f64::from(i);
        text.push_str(&format!("[[agents]]\np = [0.0, {y}]\ntarget = [3.0, {y}]\n"));
    }
    let path = dir.path(&format!("{name}.toml"));
    std::fs::write(&path, text).expect("lanes scenario");
    path
}

#[test]
fn a_short_stress_run_reports_every_field() {
    let run = run_name("stress-fields");
    let args = ["--rate-hz", "500", "--duration", "0.6", "--floor-s", "0.3", "--json"];
    let (code, out, err) = stress(&scenario("swap.toml"), &run, &args);
    assert_eq!(code, 0, "the swap's first 0.6 s are safe at any delay-free rate: {err}");
    let r: Row = parse(&out);
    r.assert_safe();
    assert_eq!((r.scenario.as_str(), r.agents, r.ticks), ("swap", 8, 301), "0.6 s at 500 Hz is ticks 0..=300");
    assert_eq!((r.rate_hz, r.period_us, r.delay_us, r.jitter_us), (500.0, 2000.0, 0.0, 0.0));
    assert_eq!((r.jitter.as_str(), r.seed), ("uniform", 0), "the defaults");
    assert!((r.sim_time - 0.6).abs() < 1e-9, "dt = 1/rate: {}", r.sim_time);
    assert!(r.wall_time > 0.0);
    // The swap starts 1.22 m apart on a circle, inside its disc, among obstacles.
    let d = r.min_agent_distance.expect("pairs were observed");
    assert!(d > 0.3 && d <= 1.23, "r < min distance ≤ the start's spacing: {d}");
    assert!(r.min_obstacle_distance.is_some_and(|d| d > 0.3), "{:?}", r.min_obstacle_distance);
    assert!(r.min_c.is_some_and(|c| c > 0.0), "{:?}", r.min_c);
    assert!(r.min_ln_h.is_some_and(f64::is_finite), "{:?}", r.min_ln_h);
    assert!(r.min_certificate_margin.is_some_and(|m| m >= 0.0), "{:?}", r.min_certificate_margin);
    assert_eq!(r.assumption1_violations, 0);
    assert!(r.max_control_norm.is_some_and(|u| u > 0.0), "the agents move");
    assert!(r.max_goal_error.is_some_and(|e| e > 0.0 && e <= 3.2), "at most the circle's diameter");
    assert!(r.faults.is_empty(), "{:?}", r.faults);
    r.round_trip_us.check("round_trip_us");
    r.stages.check("stages");
    assert!(r.stages.skipped_periods < r.ticks, "{:?}", r.stages);
    assert_eq!(r.round_trip_us.max, r.stages.round_trip.max, "the summary's round trip is the stage's");
    r.assert_misses_add_up();
    let floor = r.floor.as_ref().expect("--floor-s 0.3: a floor");
    assert_eq!(floor.ticks, 150, "0.3 s of floor at 500 Hz");
    assert!(floor.misses <= floor.ticks);
    floor.stages.check("floor");
    let x = r.ratio_to_floor.as_ref().expect("a ratio to the floor");
    for v in [x.p50, x.p90, x.p99, x.p999, x.max] {
        assert!(v.is_finite() && v > 0.0, "{x:?}");
    }
    assert!((x.p50 - r.stages.round_trip.p50 / floor.stages.round_trip.p50).abs() < 1e-9, "{x:?}");
    assert!(r.rt.is_none(), "no --rt, no grant report");
    r.assert_cpu_read();
    assert!(leftovers(&run).is_empty(), "left behind: {:?}", leftovers(&run));
}

#[test]
fn a_delay_longer_than_the_period_misses_for_every_agent() {
    let dir = Scratch::new("stress-late");
    let run = run_name("stress-late");
    // 200 Hz: a 5 ms period; every agent takes 8 ms.
    let args = ["--rate-hz", "200", "--duration", "1.5", "--floor-s", "0", "--delay-us", "8000", "--json"];
    let (code, out, err) = stress(&lanes(&dir), &run, &args);
    assert_eq!(code, 0, "misses alone neither degrade nor break a run whose agents never meet: {err}");
    let r: Row = parse(&out);
    r.assert_safe();
    assert_eq!((r.agents, r.ticks), (4, 301), "1.5 s at 200 Hz is ticks 0..=300");
    r.assert_misses_add_up();
    for (i, &m) in r.misses.per_agent.iter().enumerate() {
        // Every tick but the few an agent answers on time by chance is late.
        assert!(m * 10 >= r.ticks * 9, "agent {i}: {m} misses of {} ticks", r.ticks);
    }
    // The late commands are applied, not silence: nobody is declared hung.
    assert!(r.faults.iter().all(|f| f.kind != "agent_hung"), "{:?}", r.faults);
    assert!(r.stale_commands > 0, "late commands are counted");
    assert!(r.floor.is_none() && r.ratio_to_floor.is_none(), "--floor-s 0: no floor");
    assert!(r.stages.agent_compute.p50 >= 8000.0, "the injected delay shows in agent compute: {:?}", r.stages);
    let e = r.max_goal_error.expect("a swap has goals");
    assert!(e > 0.0 && e < 3.0, "each started 3 m from its target and moved towards it: {e}");
    assert!(r.max_control_norm.is_some_and(|u| u > 0.0), "the late commands move the agents");
    assert!(leftovers(&run).is_empty(), "left behind: {:?}", leftovers(&run));
}

#[test]
fn a_sweep_prints_a_row_per_setting() {
    let dir = Scratch::new("stress-sweep");
    let run = run_name("stress-sweep");
    let path = lanes(&dir);
    let args = ["--rate-hz", "500", "--duration", "0.3", "--floor-s", "0.1", "--delay-us", "0,100,3000"];
    let (code, out, err) = stress(&path, &run, &args);
    assert_eq!(code, 0, "safe at every delay: {err}");
    let lines: Vec<&str> = out.lines().collect();
    let header = lines.iter().position(|l| l.starts_with("delay_us")).unwrap_or_else(|| panic!("no table: {out}"));
    let rows: Vec<Vec<&str>> = lines[header + 1..]
        .iter()
        .take_while(|l| !l.trim().is_empty())
        .map(|l| l.split_whitespace().collect())
        .collect();
    let delays: Vec<&str> = rows.iter().map(|r| r[0]).collect();
    assert_eq!(delays, ["0", "100", "3000"], "{out}");
    for r in &rows {
        assert_eq!(r[r.len() - 2..], ["held", "held"], "safety and certificate: {out}");
    }
    assert!(out.contains("held at every setting"), "{out}");

    let mut json_args = args.to_vec();
    json_args.push("--json");
    let (code, out, err) = stress(&path, &run, &json_args);
    assert_eq!(code, 0, "{err}");
    let r: Report = parse(&out);
    assert_eq!(r.scenario_name, "lanes");
    let delays: Vec<f64> = r.rows.iter().map(|r| r.delay_us).collect();
    assert_eq!(delays, [0.0, 100.0, 3000.0]);
    for row in &r.rows {
        row.assert_safe();
        row.assert_misses_add_up();
        assert_eq!((row.ticks, row.floor.as_ref().map(|f| f.ticks)), (151, Some(50)), "0.3 s and 0.1 s at 500 Hz");
    }
    // At 3 ms of a 2 ms period every agent misses.
    assert!(r.rows[2].misses.per_agent.iter().all(|&m| m > 0), "{:?}", r.rows[2].misses);
    assert_eq!(r.first_unsafe_delay_us, None, "{out}");
    assert!(leftovers(&run).is_empty());
}

#[test]
fn a_sweep_that_runs_away_names_the_first_unsafe_delay() {
    let dir = Scratch::new("stress-runaway");
    let run = run_name("stress-runaway");
    // k1 = 10⁶ 1/s² at 3 m from the target: ‖û‖ = 3·10⁶ m/s² > the runaway
    // norm 10⁶ with the first command applied, on time or late, under the
    // paper's δ (the guarded mode, the default, would hold it back: its rule
    // never applies a command that leaves the invariant set).
    let path = lanes_scenario(&dir, "runaway", 2, "1000000.0");
    let args = ["--rate-hz", "500", "--floor-s", "0", "--delay-us", "0,3000", "--safety", "paper"];
    let (code, out, err) = stress(&path, &run, &args);
    assert_eq!(code, 3, "a runaway is a violation: {err}");
    assert!(out.contains("first broke at an injected delay of 0"), "{out}");
    let mut json_args = args.to_vec();
    json_args.push("--json");
    let (code, out, err) = stress(&path, &run, &json_args);
    assert_eq!(code, 3, "{err}");
    let r: Report = parse(&out);
    assert_eq!(r.rows.len(), 2);
    for row in &r.rows {
        assert_eq!((row.exit_code, row.verdict.as_str()), (3, "violated"), "{row:?}");
        assert!(!row.safety_held, "a runaway breaks safety: {row:?}");
        assert!(row.certificate_held, "no pair to certify 5 m apart: {row:?}");
        let e = row.runaway.as_ref().expect("the runaway is reported");
        assert_eq!(e.kind, "runaway");
        assert!(e.agents.len() == 1 && e.agents[0] < 2, "{e:?}");
        assert!(e.detail.contains("‖u‖ = 3.0000e6"), "the first command's norm: {e:?}");
        assert!(e.tick <= row.ticks + 1, "the run stops at the runaway: {e:?}, {} ticks", row.ticks);
    }
    assert_eq!(r.first_unsafe_delay_us, Some(0.0));
    assert!(leftovers(&run).is_empty());
}

#[test]
fn bad_stress_options_exit_2_with_the_rule() {
    let run = run_name("stress-bad");
    for (args, needle) in [
        (&["--rate-hz", "0"][..], "--rate-hz"),
        (&["--rate-hz", "1000", "--delay-us=0,-5"][..], "--delay-us"),
        (&["--rate-hz", "1000", "--jitter-us", "inf"][..], "--jitter-us"),
        (&["--rate-hz", "1000", "--floor-s=-1"][..], "--floor-s"),
        (&["--rate-hz", "1000", "--agents", "100000"][..], "--agents = 100000: a run over the wire"),
        (&["--rate-hz", "1000", "--agents", "0"][..], "--agents: must be in 1..="),
        (&["--rate-hz", "1000", "--agents", "7"][..], "must be even for a circle placement"),
    ] {
        let (code, _, err) = stress(&scenario("swap.toml"), &run, args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{err}");
    }
}
