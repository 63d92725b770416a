//! The falsifier's [`Source`]: every agent's control computed in this
//! process by the configured safety mode around an adversarial nominal
//! ([`Adversary`]), each from a sample that may be old (docs/falsify.md
//! §3). The source keeps, per agent, a ring of the perceptions the world
//! handed it; with a delay of D ticks agent i's command at tick k is
//! computed from its perception at tick k − d_i(k), d_i(k) drawn from a
//! hash of (seed, i, k) uniformly in [⌊D/2⌋, 2D − ⌊D/2⌋] (mean D), and at
//! the first ticks from its oldest perception. An agent may fall silent
//! ([`Silence`]): its last command stays in force. In sampled mode every
//! command in force that was not computed on the tick's own sample (a
//! delayed one, a held one) passes the world's held-command stage each
//! tick (`sampled_stage::apply`), as a real-time world's agent processes'
//! late and held commands do.

use safeswarm_control::age::AgeEstimator;
use safeswarm_control::sampled::SafetyMode;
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

/// `ms` milliseconds as whole ticks of `dt` seconds: round(ms / (1000 dt))
/// (a delay's D, a silence's longest L).
#[must_use]
pub fn ticks_of_ms(ms: f64, dt: f64) -> u64 {
    (ms / (1000.0 * dt)).round().max(0.0) as u64
}

impl Delay {
    /// `ms` milliseconds at a tick of `dt` seconds, D = [`ticks_of_ms`].
    #[must_use]
    pub fn of_ms(ms: f64, dt: f64, seed: u64) -> Self {
        Self { base_ticks: ticks_of_ms(ms, dt), seed }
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
    /// Per agent: the tick of the sample its command in force was computed
    /// on (a real-time world's `applied_tick`).
    sampled_at: Vec<u64>,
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
            sampled_at: vec![0; n],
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
    /// hold of `hold` ticks; notes the sample's tick.
    fn command(&mut self, i: usize, k: u64, age: u64, hold: u32) -> Result<ControlOutput, String> {
        let sample = self.history[i].get(k.saturating_sub(age), k);
        self.sampled_at[i] = sample.k;
        let safety = &mut self.system.safety;
        // As in an agent process (agent/src/node.rs): the sample's age and
        // the hold enter the rule in sampled mode only.
        if safety.mode == SafetyMode::Sampled {
            safety.age_ticks = u32::try_from(k - sample.k).unwrap_or(u32::MAX);
            safety.hold_ticks = hold;
            safety.u_in_force = self.applied[i];
        }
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
        if k < self.quiet_until[i] {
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

    /// In sampled mode each command not computed on this tick's sample
    /// (delayed or held) passes the world's held-command stage, as a
    /// real-time world's late and held commands do (docs/design.md §20,
    /// (S16): `applied_tick != k`).
    fn collect(&mut self, tick: Tick<'_>, ledger: &mut Ledger, c: &mut Controls) -> Result<Collected, SourceError> {
        if !self.safety || !crate::sampled_stage::applies(self.scenario) {
            return Ok(Collected::Go);
        }
        for i in (0..self.sampled_at.len()).filter(|&i| self.sampled_at[i] != tick.k) {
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
#[path = "source_tests.rs"]
mod tests;
