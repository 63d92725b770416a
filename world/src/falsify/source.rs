//! The falsifier's [`Source`]: every agent's control computed in this
//! process by the configured safety mode around an adversarial nominal
//! ([`Adversary`]), each from a sample that may be old (docs/falsify.md
//! §3). The source keeps, per agent, a ring of the perceptions the world
//! handed it; with a delay of D ticks agent i's command at tick k is
//! computed from its perception at tick k − d_i(k), d_i(k) drawn from a
//! hash of (seed, i, k) uniformly in [⌊D/2⌋, 2D − ⌊D/2⌋] (mean D), and at
//! the first ticks from its oldest perception. An agent may fall silent
//! ([`Silence`]): its last command stays in force, and in sampled mode the
//! world's held-command stage checks it each tick (`sampled_stage::apply`),
//! as for an agent process.

use safeswarm_control::age::AgeEstimator;
use safeswarm_control::system::ControlOutput;
use safeswarm_control::{AgentState, Neighbor, Perception, System, Vec3};
use safeswarm_scenario::Scenario;
use safeswarm_verify::Ledger;
use safeswarm_verify::record::RecordError;
use safeswarm_verify::stall::{GOAL_TOLERANCE, STALL_SPEED, STALL_WINDOW};

use super::adversary::{Agent, View};
use super::draw::mix;
use super::silence::Silence;
use super::spec::Adversary;
use crate::drive::{Collected, Controls, Source, Tick};

/// Salt of the delay's draws.
const SALT_DELAY: u64 = 0x64656c61;

/// Why the source could not go on (it records nothing, so only in name).
#[derive(Debug, thiserror::Error)]
pub enum SourceError {
    /// A recording could not be written.
    #[error(transparent)]
    Record(#[from] RecordError),
}

/// The injected delay and jitter of a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Delay {
    /// D: the mean age of a sample [ticks] (0: every sample fresh).
    pub base_ticks: u64,
    /// The seed of the jitter's draws (the adversary's).
    pub seed: u64,
}

impl Delay {
    /// `ms` milliseconds at a tick of `dt` seconds, D = round(ms / (1000 dt)).
    #[must_use]
    pub fn of_ms(ms: f64, dt: f64, seed: u64) -> Self {
        Self { base_ticks: (ms / (1000.0 * dt)).round().max(0.0) as u64, seed }
    }

    /// The shortest and longest age [ticks]: ⌊D/2⌋ and 2D − ⌊D/2⌋.
    #[must_use]
    pub fn bounds(&self) -> (u64, u64) {
        let lo = self.base_ticks / 2;
        (lo, 2 * self.base_ticks - lo)
    }

    /// d_i(k): the age of agent i's sample at tick k [ticks].
    #[must_use]
    pub fn age(&self, agent: usize, k: u64) -> u64 {
        let (lo, hi) = self.bounds();
        if hi == lo {
            return lo;
        }
        lo + mix(&[self.seed, agent as u64, k, SALT_DELAY]) % (hi - lo + 1)
    }
}

/// One stored perception.
#[derive(Debug, Clone, Default)]
struct Stored {
    k: u64,
    own: AgentState,
    neighbors: Vec<Neighbor>,
    leader: Option<AgentState>,
    t: f64,
}

/// One agent's last perceptions, by tick (a ring of the longest age + 1).
#[derive(Debug, Clone)]
struct History {
    slots: Vec<Stored>,
}

impl History {
    fn new(longest: u64) -> Self {
        Self { slots: vec![Stored::default(); longest as usize + 1] }
    }

    /// Stores the perception of tick k (reusing the slot's buffer).
    fn store(&mut self, k: u64, view: &Perception<'_>) {
        let len = self.slots.len() as u64;
        let slot = &mut self.slots[(k % len) as usize];
        slot.k = k;
        slot.own = view.own;
        slot.neighbors.clear();
        slot.neighbors.extend_from_slice(view.neighbors);
        slot.leader = view.leader;
        slot.t = view.t;
    }

    /// The perception of tick `wanted`, or the oldest kept after tick `now`
    /// was stored.
    fn get(&self, wanted: u64, now: u64) -> &Stored {
        let len = self.slots.len() as u64;
        let oldest = (now + 1).saturating_sub(len);
        &self.slots[(wanted.max(oldest) % len) as usize]
    }
}

/// What the source notes of the truth for liveness: per agent the last
/// tick it moved (‖q‖ ≥ [`STALL_SPEED`]) and its last distance to its goal.
#[derive(Debug, Clone)]
struct EndWatch {
    moved: Vec<u64>,
    distance: Vec<Option<f64>>,
    last: u64,
}

/// The falsifier's source of controls.
pub struct Adversarial<'a> {
    scenario: &'a Scenario,
    /// The scenario's system, whose sample age is set per command.
    system: System,
    adversary: Adversary,
    safety: bool,
    delay: Delay,
    silence: Silence,
    history: Vec<History>,
    outputs: Vec<ControlOutput>,
    applied: Vec<Vec3>,
    /// Per agent: the hold it estimates from the gaps between its answers,
    /// as an agent process does (`safeswarm_control::age`).
    holds: Vec<AgeEstimator>,
    /// Per agent: the first tick it answers again after a silence.
    quiet_until: Vec<u64>,
    /// Per agent: silent this tick, its last command held.
    held: Vec<bool>,
    scratch: Vec<Neighbor>,
    watch: EndWatch,
}

impl<'a> Adversarial<'a> {
    /// Controls of `scenario` (its mode set) from `adversary`, filtered by
    /// the mode when `safety`, under `delay` and `silence`.
    #[must_use]
    pub fn new(scenario: &'a Scenario, adversary: Adversary, safety: bool, (delay, silence): (Delay, Silence)) -> Self {
        let n = scenario.system.n_agents();
        Self {
            scenario,
            system: scenario.system.clone(),
            adversary,
            safety,
            delay,
            silence,
            history: vec![History::new(delay.bounds().1); n],
            outputs: vec![ControlOutput::default(); n],
            applied: vec![Vec3::zeros(); n],
            holds: vec![AgeEstimator::new(true); n],
            quiet_until: vec![0; n],
            held: vec![false; n],
            scratch: Vec::new(),
            watch: EndWatch { moved: vec![0; n], distance: vec![None; n], last: 0 },
        }
    }

    /// The agents at rest for the last [`STALL_WINDOW`] seconds of the run
    /// and farther than [`GOAL_TOLERANCE`] from their goal at its end.
    #[must_use]
    pub fn at_rest_off_goal(&self) -> Vec<usize> {
        let window = (STALL_WINDOW / self.scenario.dt).round() as u64;
        let w = &self.watch;
        (0..w.moved.len())
            .filter(|&i| w.last.saturating_sub(w.moved[i]) >= window)
            .filter(|&i| w.distance[i].is_some_and(|d| d > GOAL_TOLERANCE))
            .collect()
    }

    /// Agent i's command at tick k from its sample `age` ticks old, for a
    /// hold of `hold` ticks.
    fn command(&mut self, i: usize, k: u64, age: u64, hold: u32) -> Result<ControlOutput, String> {
        let sample = self.history[i].get(k.saturating_sub(age), k);
        let safety = &mut self.system.safety;
        safety.age_ticks = u32::try_from(k - sample.k).unwrap_or(u32::MAX);
        safety.hold_ticks = hold;
        safety.u_in_force = self.applied[i];
        let view = Perception { own: sample.own, neighbors: &sample.neighbors, leader: sample.leader, t: sample.t };
        let agent = Agent { index: i, target: self.scenario.targets[i], dim: self.system.dim };
        let own = self.system.agents[i].nominal;
        let adversary = self.adversary;
        let o = self
            .system
            .control_with(i, &view, self.safety, |input| {
                use safeswarm_control::nominal::NominalController as _;
                adversary.nominal(&agent, &View::of(input), || own.nominal(input))
            })
            .map_err(|e| e.to_string())?;
        match self.scenario.runaway(&o.u) {
            Some(detail) => Err(detail),
            None => Ok(o),
        }
    }

    /// Notes agent i's truth at tick k.
    fn watch(&mut self, tick: Tick<'_>, i: usize) {
        let x = tick.truth.agents()[i];
        let w = &mut self.watch;
        if x.q.norm() >= STALL_SPEED {
            w.moved[i] = tick.k;
        }
        w.distance[i] = self.scenario.targets[i].map(|g| (x.p - g).norm());
        w.last = tick.k;
    }
}

impl Source for Adversarial<'_> {
    type Error = SourceError;

    /// At 0 ms every command is computed from this tick's truth, as in
    /// `world run --in-process`, which skips the actuator stage: so does
    /// this source, and the agents' own rule alone is what those runs test.
    /// Under delay or silences the stage acts (docs/design.md §21); the
    /// liveness reference (no safety) never has it.
    fn actuator_guard(&self) -> bool {
        self.safety && (self.delay.base_ticks > 0 || self.silence.longest_ticks > 0)
    }

    fn begin(&mut self, _k: u64) -> Result<(), SourceError> {
        Ok(())
    }

    fn sensed(
        &mut self,
        tick: Tick<'_>,
        i: usize,
        view: &Perception<'_>,
        controls: &mut Controls,
    ) -> Result<(), String> {
        let k = tick.k;
        self.history[i].store(k, view);
        self.watch(tick, i);
        self.held[i] = k < self.quiet_until[i];
        if self.held[i] {
            // Silent: its last command stays in force (collect checks it).
            controls.u[i] = self.applied[i];
            controls.nominal[i] = self.outputs[i].u_nominal;
            return Ok(());
        }
        let hold = self.holds[i].on_sample(k, true).hold_ticks;
        let o = self.command(i, k, self.delay.age(i, k), hold)?;
        controls.u[i] = o.u;
        controls.nominal[i] = o.u_nominal;
        self.applied[i] = o.u;
        self.outputs[i] = o;
        self.quiet_until[i] = k + 1 + self.silence.after(i, k);
        Ok(())
    }

    /// In sampled mode each held command passes the world's held-command
    /// stage, as an agent process's does (docs/design.md §20, (S16)).
    fn collect(&mut self, tick: Tick<'_>, ledger: &mut Ledger, c: &mut Controls) -> Result<Collected, SourceError> {
        if !self.safety || !crate::sampled_stage::applies(self.scenario) {
            return Ok(Collected::Go);
        }
        for i in (0..self.held.len()).filter(|&i| self.held[i]) {
            let staged = crate::sampled_stage::apply(self.scenario, tick.truth, i, c, ledger, &mut self.scratch);
            if let Err(detail) = staged {
                return Ok(Collected::Runaway { agent: i, detail });
            }
        }
        Ok(Collected::Go)
    }

    fn outputs(&self) -> Option<&[ControlOutput]> {
        Some(&self.outputs)
    }
}

#[cfg(test)]
mod tests {
    use safeswarm_control::sampled::SafetyMode;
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

    /// `scenarios/two-agents.toml` in `mode` for `seconds`, under a `rush`
    /// of 30 m/s² and `silence_ms` of silences: (the verifier's summary
    /// with the ledger merged in, the controls of every tick).
    fn silenced(mode: SafetyMode, silence_ms: f64, seconds: f64) -> (Summary, Vec<Vec<Vec3>>) {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/two-agents.toml");
        let mut sc = Scenario::load(&path).unwrap_or_else(|e| panic!("{e}"));
        sc.system.safety.mode = mode;
        sc.duration = seconds;
        let adversary = crate::falsify::spec::parse("rush:mag=30:seed=4").unwrap_or_else(|e| panic!("{e}"));
        let silence = Silence::of_ms(silence_ms, sc.dt, adversary.seed);
        let mut source = Recorded {
            inner: Adversarial::new(&sc, adversary, true, (Delay::of_ms(0.0, sc.dt, 4), silence)),
            u: Vec::new(),
        };
        let mut judges = Judges::new(&sc);
        drive(&sc, &mut source, &mut judges, &DriveOptions::default()).unwrap_or_else(|e| panic!("{e}"));
        (judges.ledger.merged(judges.verifier.summary(0.0)), source.u)
    }

    /// The source, with each tick's collected controls kept.
    struct Recorded<'a> {
        inner: Adversarial<'a>,
        u: Vec<Vec<Vec3>>,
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
            self.inner.sensed(t, i, v, c)
        }
        fn collect(&mut self, t: Tick<'_>, l: &mut Ledger, c: &mut Controls) -> Result<Collected, SourceError> {
            let got = self.inner.collect(t, l, c);
            self.u.push(c.u.clone());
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
        let (_, quiet) = silenced(SafetyMode::Paper, 0.0, 2.0);
        let (_, held) = silenced(SafetyMode::Paper, 100.0, 2.0);
        let repeats = |u: &[Vec<Vec3>]| u.windows(2).filter(|w| w[0][0] == w[1][0]).count();
        assert!(repeats(&held) > repeats(&quiet) + 100, "{} vs {}", repeats(&held), repeats(&quiet));
        // Sampled mode: without silences every command is this tick's and
        // none is checked; with them the stage replaces held ones.
        let (fresh, _) = silenced(SafetyMode::Sampled, 0.0, 2.0);
        let (staged, _) = silenced(SafetyMode::Sampled, 100.0, 2.0);
        assert_eq!(fresh.beyond.guard_overrides, 0);
        assert!(staged.beyond.guard_overrides > 0, "the stage acted on held commands");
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
}
