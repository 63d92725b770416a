//! Tests of the falsifier's source: delays, silences and the stage.

use safeswarm_verify::Summary;

use super::*;
use crate::drive::{DriveOptions, Judges, drive};

#[test]
fn a_delay_has_mean_d_within_half_of_it_either_way() {
    assert_eq!(Delay::of_ms(20.0, 0.001, 1).bounds(), (10, 30));
    assert_eq!(Delay::of_ms(5.0, 0.001, 1).bounds(), (2, 8));
    assert_eq!(Delay::of_ms(0.0, 0.001, 1).bounds(), (0, 0));
    let d = Delay::of_ms(100.0, 0.001, 3);
    let ages: Vec<u64> = (0..10_000).map(|k| d.age(2, k)).collect();
    assert!(ages.iter().all(|a| (50..=150).contains(a)));
    let mean = ages.iter().sum::<u64>() as f64 / ages.len() as f64;
    assert!((mean - 100.0).abs() < 2.0, "mean {mean}");
    assert_eq!(d.age(2, 77), Delay::of_ms(100.0, 0.001, 3).age(2, 77));
}

/// One run of `scenarios/two-agents.toml` as [`silenced`] drove it.
struct Run {
    /// The verifier's summary with the ledger merged in.
    summary: Summary,
    /// Each tick's controls as the agents left them (before the stage).
    own: Vec<Vec<Vec3>>,
    /// Each tick's controls after the stage.
    applied: Vec<Vec<Vec3>>,
    /// Each tick: agent 0's hold estimate when it answered, `None` when it
    /// was silent.
    hold0: Vec<Option<u32>>,
    /// Each tick: the age its rule was given when agent 0 answered.
    age0: Vec<u32>,
}

/// `scenarios/two-agents.toml` in `mode` for `seconds`, under a `rush` of
/// 30 m/s² at `delay_ms` with `silence_ms` of silences.
fn silenced(mode: SafetyMode, (delay_ms, silence_ms): (f64, f64), seconds: f64) -> Run {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/two-agents.toml");
    let mut sc = Scenario::load(&path).unwrap_or_else(|e| panic!("{e}"));
    sc.system.safety.mode = mode;
    sc.duration = seconds;
    let adversary = crate::falsify::spec::parse("rush:mag=30:seed=4").unwrap_or_else(|e| panic!("{e}"));
    let lags = (Delay::of_ms(delay_ms, sc.dt, 4), Silence::of_ms(silence_ms, sc.dt, adversary.seed));
    let inner = Adversarial::new(&sc, adversary, true, lags);
    let mut source = Recorded { inner, own: Vec::new(), applied: Vec::new(), hold0: Vec::new(), age0: Vec::new() };
    let mut judges = Judges::new(&sc);
    drive(&sc, &mut source, &mut judges, &DriveOptions::default()).unwrap_or_else(|e| panic!("{e}"));
    let summary = judges.ledger.merged(judges.verifier.summary(0.0));
    Run { summary, own: source.own, applied: source.applied, hold0: source.hold0, age0: source.age0 }
}

/// The source, with what each tick did kept.
struct Recorded<'a> {
    inner: Adversarial<'a>,
    own: Vec<Vec<Vec3>>,
    applied: Vec<Vec<Vec3>>,
    hold0: Vec<Option<u32>>,
    age0: Vec<u32>,
}

impl Source for Recorded<'_> {
    type Error = SourceError;
    fn actuator_guard(&self) -> bool {
        self.inner.actuator_guard()
    }
    fn begin(&mut self, k: u64) -> Result<(), SourceError> {
        self.inner.begin(k)
    }
    fn sensed(&mut self, t: Tick<'_>, i: usize, v: &Perception<'_>, c: &mut Controls) -> Result<(), String> {
        let got = self.inner.sensed(t, i, v, c);
        if i == 0 {
            let answered = self.inner.sampled_at[0] == t.k;
            self.hold0.push(answered.then_some(self.inner.system.safety.hold_ticks));
            self.age0.push(self.inner.system.safety.age_ticks);
        }
        got
    }
    fn collect(&mut self, t: Tick<'_>, l: &mut Ledger, c: &mut Controls) -> Result<Collected, SourceError> {
        self.own.push(c.u.clone());
        let got = self.inner.collect(t, l, c);
        self.applied.push(c.u.clone());
        got
    }
    fn outputs(&self) -> Option<&[ControlOutput]> {
        self.inner.outputs()
    }
}

#[test]
fn a_silent_agents_command_is_held_and_sampled_mode_checks_it_on_the_truth() {
    // Paper mode has no held-command stage: a silence holds the last
    // command unchanged for whole runs of ticks.
    let (quiet, held) = (silenced(SafetyMode::Paper, (0.0, 0.0), 2.0), silenced(SafetyMode::Paper, (0.0, 100.0), 2.0));
    let repeats = |u: &[Vec<Vec3>]| u.windows(2).filter(|w| w[0][0] == w[1][0]).count();
    assert!(repeats(&held.applied) > repeats(&quiet.applied) + 100);
    // Sampled mode: without delay or silences every command is this tick's
    // and none is checked; with silences the stage replaces held ones.
    let fresh = silenced(SafetyMode::Sampled, (0.0, 0.0), 2.0);
    let staged = silenced(SafetyMode::Sampled, (0.0, 100.0), 2.0);
    assert_eq!(fresh.summary.beyond.guard_overrides, 0);
    assert!(staged.summary.beyond.guard_overrides > 0, "the stage acted on held commands");
    // A replacement is for its tick alone: the agent's own command is what
    // the next tick starts from.
    let replaced = |k: usize| staged.own[k][0] != staged.applied[k][0];
    let next = (1..staged.own.len()).filter(|&k| replaced(k - 1) && staged.hold0[k].is_none()).collect::<Vec<_>>();
    assert!(!next.is_empty(), "some replaced tick is followed by a silent one");
    assert!(next.iter().all(|&k| staged.own[k][0] == staged.own[k - 1][0]), "the held command, not the replacement");
}

#[test]
fn a_delayed_command_passes_the_stage_as_a_late_one_does_in_real_time() {
    // A command computed on an older sample is one a real-time world
    // applies late (`applied_tick != k`): the stage checks it.
    let delayed = silenced(SafetyMode::Sampled, (20.0, 0.0), 2.0);
    assert!(delayed.summary.beyond.guard_overrides > 0);
    let paper = silenced(SafetyMode::Paper, (20.0, 0.0), 2.0);
    assert_eq!(paper.summary.beyond.guard_overrides, 0, "paper mode has no stage");
    // The sample's age enters the rule in sampled mode only, as in an
    // agent process: the guarded rule acts on the old sample as it is.
    assert!(delayed.age0.iter().any(|&a| a >= 10), "ages of 10–30 ticks at 20 ms");
    let guarded = silenced(SafetyMode::Guarded, (20.0, 0.0), 2.0);
    assert!(guarded.age0.iter().all(|&a| a == 0));
}

#[test]
fn after_a_silence_the_agent_estimates_its_hold_from_the_gap() {
    let run = silenced(SafetyMode::Sampled, (0.0, 100.0), 4.0);
    let answers: Vec<(usize, u32)> = run.hold0.iter().enumerate().filter_map(|(k, h)| h.map(|h| (k, h))).collect();
    let first_gap = answers.windows(2).position(|w| w[1].0 - w[0].0 > 1).expect("agent 0 falls silent");
    assert!(answers[..=first_gap].iter().all(|&(_, h)| h == 1), "hold 1 before any silence");
    let (before, after) = (answers[first_gap], answers[first_gap + 1]);
    assert_eq!(after.1 as usize, after.0 - before.0, "the gap it just saw, L + 1 ticks");
}

#[test]
fn the_history_gives_the_wanted_tick_or_the_oldest_kept() {
    let mut h = History::new(3);
    for k in 0..10 {
        let own = AgentState::new(Vec3::new(k as f64, 0.0, 0.0), Vec3::zeros());
        h.store(k, &Perception { own, neighbors: &[], leader: None, t: k as f64 });
        assert_eq!(h.get(k.saturating_sub(2), k).k, k.saturating_sub(2));
        assert_eq!(h.get(0, k).k, k.saturating_sub(3), "clamped to the oldest");
    }
}
