//! The per-agent stage of an in-process tick on a pool of worker threads
//! (docs/runtime.md §22): agent i's view and control depend only on the
//! tick's truth, so they are computed in any order, each into its own
//! slot, and read back in agent order (the verifier's neighbour searches
//! and certificate pairs run on the same pool, the same way). The run is bit-identical whatever
//! the thread count; below [`PARALLEL_MIN_AGENTS`] agents the tick stays
//! sequential (the pool's wake-ups would cost more than they save).

use std::num::NonZeroUsize;
use std::sync::Arc;

use rayon::prelude::*;
use safeswarm_control::Perception;
use safeswarm_control::system::ControlOutput;
use safeswarm_scenario::Scenario;
use safeswarm_scenario::capacity::MAX_NEIGHBORS;

use crate::drive::{AgentControl, AgentTurn, Tick, Workers};

/// Fewest agents for which a tick's sensing and control run on the pool
/// (at 64 agents the whole stage takes about 15 µs on this machine, the
/// order of waking a worker twice).
pub const PARALLEL_MIN_AGENTS: usize = 256;

/// Most worker threads of an in-process run.
pub const MAX_THREADS: usize = 256;

/// Fewest agents a worker takes at a time (fewer, smaller jobs cost more
/// in scheduling than the work they share out).
const MIN_AGENTS_PER_JOB: usize = 32;

/// Why the worker threads could not be had.
#[derive(Debug, thiserror::Error)]
pub enum ThreadsError {
    /// The count asked for is out of bounds.
    #[error("the thread count must be in [1, {MAX_THREADS}] (got {0})")]
    OutOfRange(usize),
    /// The OS would not start the threads.
    #[error("starting {threads} worker threads: {source}")]
    Pool {
        /// How many.
        threads: usize,
        /// rayon's reason.
        source: rayon::ThreadPoolBuildError,
    },
}

/// The thread count of a run: `requested`, or every core the OS gives this
/// process when `None` (1 if it cannot tell).
///
/// # Errors
/// `requested` is 0 or above [`MAX_THREADS`].
pub fn thread_count(requested: Option<usize>) -> Result<usize, ThreadsError> {
    match requested {
        None => Ok(std::thread::available_parallelism().map_or(1, NonZeroUsize::get).min(MAX_THREADS)),
        Some(t) if (1..=MAX_THREADS).contains(&t) => Ok(t),
        Some(t) => Err(ThreadsError::OutOfRange(t)),
    }
}

/// The worker threads of a run (none with one thread or fewer than
/// [`PARALLEL_MIN_AGENTS`] agents: the sequential path, no pool at all).
pub struct Parallel {
    pool: Option<Arc<rayon::ThreadPool>>,
    threads: usize,
}

impl Parallel {
    /// `threads` workers for a run of `n_agents` (none with 1 thread or
    /// below the threshold).
    ///
    /// # Errors
    /// `threads` is out of bounds, or the OS would not start them.
    pub fn new(threads: usize, n_agents: usize) -> Result<Self, ThreadsError> {
        let threads = thread_count(Some(threads))?;
        let pool = (threads > 1 && n_agents >= PARALLEL_MIN_AGENTS)
            .then(|| {
                rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .thread_name(|k| format!("control-{k}"))
                    .build()
                    .map(Arc::new)
                    .map_err(|source| ThreadsError::Pool { threads, source })
            })
            .transpose()?;
        Ok(Self { pool, threads })
    }

    /// The thread count.
    #[must_use]
    pub fn threads(&self) -> usize {
        self.threads
    }

    /// Whether the run's ticks run on the pool.
    #[must_use]
    pub fn applies(&self) -> bool {
        self.pool.is_some()
    }

    /// The pool, if the run has one (for the verifier).
    #[must_use]
    pub fn pool(&self) -> Option<Arc<rayon::ThreadPool>> {
        self.pool.clone()
    }

    /// What the run lends the driver's sensing phase: the pool, if the run
    /// has one, and `control` to call on it.
    #[must_use]
    pub fn workers<'a>(&'a self, control: &'a dyn AgentControl) -> Option<Workers<'a>> {
        self.pool.as_deref().map(|pool| Workers { pool, control })
    }
}

/// The sensing phase of a tick on `workers`: agent i perceives the tick's
/// truth by the one sensing rule ([`Truth::perceive`](crate::truth::Truth::perceive))
/// and its control goes into `outputs[i]` (unchanged if it ran away), what
/// it found into `turns[i]`. Both hold one slot per agent.
pub fn sense_and_control(
    workers: Workers<'_>,
    scenario: &Scenario,
    tick: Tick<'_>,
    outputs: &mut [ControlOutput],
    turns: &mut [AgentTurn],
) {
    workers.pool.install(|| {
        outputs.par_iter_mut().zip(turns.par_iter_mut()).enumerate().with_min_len(MIN_AGENTS_PER_JOB).for_each_init(
            || Vec::with_capacity(MAX_NEIGHBORS),
            |neighbors, (i, (out, turn))| {
                let (view, report) = tick.truth.perceive(scenario, i, neighbors);
                turn.dropped = report.dropped;
                turn.runaway = workers.control.control(i, &view).map(|o| *out = o).err();
            },
        );
    });
}

/// The controllers of an in-process run: the hook its sensing phase calls
/// for every agent, on the workers or one by one.
#[derive(Debug, Clone, Copy)]
pub struct Controllers<'a> {
    /// The run's scenario.
    pub scenario: &'a Scenario,
    /// Apply δ_i (false: `--no-safety`).
    pub safety: bool,
}

impl AgentControl for Controllers<'_> {
    fn control(&self, i: usize, view: &Perception<'_>) -> Result<ControlOutput, String> {
        control_of((self.scenario, self.safety), i, view)
    }
}

/// Agent i's control from its view, or why it ran away (a non-finite
/// input or output, or a control beyond the scenario's bound).
///
/// # Errors
/// The control ran away: the detail.
pub fn control_of(
    (scenario, safety): (&Scenario, bool),
    i: usize,
    view: &Perception<'_>,
) -> Result<ControlOutput, String> {
    let o = scenario.system.control(i, view, safety).map_err(|e| e.to_string())?;
    match scenario.runaway(&o.u) {
        Some(detail) => Err(detail),
        None => Ok(o),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_thread_count_is_every_core_or_within_its_bounds() {
        assert!(thread_count(None).is_ok_and(|t| (1..=MAX_THREADS).contains(&t)));
        assert_eq!(thread_count(Some(1)).ok(), Some(1));
        assert_eq!(thread_count(Some(MAX_THREADS)).ok(), Some(MAX_THREADS));
        for bad in [0, MAX_THREADS + 1] {
            let e = thread_count(Some(bad)).map_err(|e| e.to_string());
            assert_eq!(e, Err(format!("the thread count must be in [1, {MAX_THREADS}] (got {bad})")));
        }
    }

    #[test]
    fn the_pool_takes_a_tick_from_the_threshold_and_never_with_one_thread() {
        let pool = |threads, n| Parallel::new(threads, n).unwrap_or_else(|e| panic!("{e}"));
        let one = pool(1, 4096);
        assert!(!one.applies() && one.pool().is_none());
        let small = pool(2, PARALLEL_MIN_AGENTS - 1);
        assert!(!small.applies() && small.pool().is_none());
        let two = pool(2, PARALLEL_MIN_AGENTS);
        assert!(two.applies() && two.pool().is_some());
        assert_eq!((small.threads(), two.threads()), (2, 2));
    }
}
