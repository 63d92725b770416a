//! What the tick loop asks of a run mode: a [`Source`] of controls, the
//! hooks the driver calls at each phase of a tick (module `drive`), and the
//! types they exchange.

use safeswarm_control::Perception;
use safeswarm_control::Vec3;
use safeswarm_control::system::ControlOutput;
use safeswarm_verify::Ledger;
use safeswarm_verify::record::RecordError;

use crate::truth::Truth;

/// Every agent's control over the next tick.
#[derive(Debug, Clone)]
pub struct Controls {
    /// u_i.
    pub u: Vec<Vec3>,
    /// û_i.
    pub nominal: Vec<Vec3>,
    /// The world replaced agent i's control this tick from the truth (the
    /// guarded mode's actuator stage, sampled mode's held-command check;
    /// cleared before each tick's collection).
    pub replaced: Vec<bool>,
}

/// A tick of the run as a source sees it.
#[derive(Debug, Clone, Copy)]
pub struct Tick<'a> {
    /// k.
    pub k: u64,
    /// t = k dt [s].
    pub t: f64,
    /// The truth at tick k.
    pub truth: &'a Truth,
}

/// What the collected controls mean for the run.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Collected {
    /// Every control is set; the run goes on.
    Go,
    /// Every control is set; the run ends after this tick (`stop` fallback).
    Last,
    /// Agent `agent`'s control ran away (`detail`): the run ends unobserved.
    Runaway {
        /// The agent.
        agent: usize,
        /// What ran away.
        detail: String,
    },
    /// A terminating signal: the run ends unobserved.
    Interrupted,
}

/// What a source publishes of the truth.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Publish {
    /// Tick k, observed.
    Tick,
    /// Tick k, where agent i ran away (its control not applied).
    Runaway(usize),
    /// The run's end.
    End,
}

/// What agent i's turn of a parallel sensing phase gave.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct AgentTurn {
    /// Entities within R that did not fit its sensing sample.
    pub dropped: usize,
    /// Its control ran away: the detail.
    pub runaway: Option<String>,
}

/// Agent i's control from its view: the hook a source lends the driver to
/// call on its worker threads (so it takes `&self` and is `Sync`).
pub trait AgentControl: Sync {
    /// Agent i's control from `view`.
    ///
    /// # Errors
    /// The control ran away: the detail.
    fn control(&self, i: usize, view: &Perception<'_>) -> Result<ControlOutput, String>;
}

/// What a source lends the driver to run the sensing phase on worker
/// threads (docs/runtime.md §22): the pool and the per-agent hook.
#[derive(Clone, Copy)]
pub struct Workers<'a> {
    /// The threads.
    pub pool: &'a rayon::ThreadPool,
    /// What the driver calls on them for every agent.
    pub control: &'a dyn AgentControl,
}

/// Where the controls come from.
pub trait Source {
    /// The run error of this source.
    type Error: From<RecordError>;

    /// Tick k begins.
    ///
    /// # Errors
    /// The source cannot go on.
    fn begin(&mut self, k: u64) -> Result<(), Self::Error>;

    /// Whether agent i is sent its sensing this tick (a dead process is not).
    fn senses(&self, i: usize) -> bool {
        let _ = i;
        true
    }

    /// Agent i's view at the tick; an in-process source computes its
    /// control at once (`Err`: it ran away, the detail).
    fn sensed(
        &mut self,
        tick: Tick<'_>,
        i: usize,
        view: &Perception<'_>,
        controls: &mut Controls,
    ) -> Result<(), String>;

    /// The worker threads on which the driver may run this tick's sensing
    /// phase, calling the hook for every agent at once (every agent is
    /// sensed: such a source has no dead process); `None` (the default): the
    /// driver senses the agents one by one ([`Source::sensed`]).
    fn workers(&self) -> Option<Workers<'_>> {
        None
    }

    /// Agent i's control from the workers' phase, handed back in index
    /// order up to the agent before the first whose control ran away.
    fn controlled(&mut self, i: usize, output: &ControlOutput, controls: &mut Controls) {
        let _ = (i, output, controls);
    }

    /// Every agent's control for the tick into `controls`.
    ///
    /// # Errors
    /// The source cannot go on.
    fn collect(
        &mut self,
        tick: Tick<'_>,
        ledger: &mut Ledger,
        controls: &mut Controls,
    ) -> Result<Collected, Self::Error>;

    /// Whether the guarded mode's actuator stage (docs/design.md §21) must
    /// pass the collected commands through the rule once more at the tick's
    /// truth (default yes); no for a source that computed every command by
    /// that rule from this tick's truth, or that applies the nominal alone
    /// (`--no-safety`).
    fn actuator_guard(&self) -> bool {
        true
    }

    /// The agents' own control terms this tick, when the source has them.
    fn outputs(&self) -> Option<&[ControlOutput]> {
        None
    }

    /// Publishes the truth at (k, t) under `controls`.
    fn publish(&mut self, tick: Tick<'_>, controls: &Controls, what: Publish) {
        let _ = (tick, controls, what);
    }

    /// After tick k was observed, before the truth steps (restarts).
    fn between(&mut self, k: u64, ledger: &mut Ledger) {
        let _ = (k, ledger);
    }

    /// The truth stepped.
    fn stepped(&mut self) {}

    /// The run ended after tick k, however it ended (its last tick, a
    /// stop, a runaway, a signal): what is still waiting to be counted is
    /// counted in `ledger`.
    fn finish(&mut self, k: u64, ledger: &mut Ledger) {
        let _ = (k, ledger);
    }

    /// The progress bar's message.
    fn progress(&self, ledger: &Ledger) -> String {
        let _ = ledger;
        String::new()
    }
}
