//! The one tick loop of every run mode: sense → control → observe → step.
//! Where the controls come from is a [`Source`]: the controllers in this
//! process ([`crate::inprocess`]), or agent processes over iceoryx2
//! ([`crate::runtime`]); another transport is another implementation.
//!
//! Each tick k (time t = k dt):
//! 1. [`Source::begin`] (real time: wait for the tick's start);
//! 2. the driver perceives every agent the source wants sensed
//!    ([`Truth::perceive`], the one sensing rule; a neighbour overflow is
//!    logged) and calls the source's hook with the view: [`Source::sensed`],
//!    agent by agent in index order, or, when the source lends worker
//!    threads ([`Source::workers`]), its [`AgentControl`] on every agent at
//!    once, the controls handed back in index order ([`Source::controlled`]);
//! 3. [`Source::collect`] fills every agent's control (its own, its last,
//!    or the world's fallback), clipped to the agent's `u_max` if it has one;
//! 4. the verifier observes the tick and the recorder writes it (in the
//!    loop, or queued to a thread beside it: [`crate::judging`]), the
//!    source publishes it ([`Publish::Tick`]);
//! 5. [`Source::between`], then the truth steps; a non-finite state is a
//!    runaway.
//!
//! A runaway ends the run before its tick is observed (the source publishes
//! it flagged, [`Publish::Runaway`]); the end is published as [`Publish::End`].

use std::path::PathBuf;

use safeswarm_control::system::ControlOutput;
use safeswarm_control::{Neighbor, Vec3};
use safeswarm_scenario::Scenario;
use safeswarm_verify::record::Recorder;
use safeswarm_verify::record_run::RunMeta;
use safeswarm_verify::{Event, EventKind, Ledger, Verifier};
use safeswarm_wire::messages::RUNAWAY_STATE;

use crate::judging::Judging;
pub use crate::judging::Observe;
use crate::truth::Truth;
use progress::Progress;
pub use source::{AgentControl, AgentTurn, Collected, Controls, Publish, Source, Tick, Workers};

mod progress;
mod source;

/// How a driven run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stop {
    /// Every tick ran, or the `stop` fallback ended it.
    Finished,
    /// A terminating signal.
    Interrupted,
    /// A control or a state ran away.
    Runaway,
}

/// How and where a driven run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Ended {
    /// Why.
    pub stop: Stop,
    /// The last tick begun.
    pub last_tick: u64,
    /// Ticks whose sensing phase ran on the source's worker threads.
    pub parallel_ticks: u64,
}

/// Options of [`drive`].
#[derive(Debug, Clone, Default)]
pub struct DriveOptions {
    /// `--record FILE.csv`.
    pub record: Option<PathBuf>,
    /// Progress bar on a terminal.
    pub progress: bool,
    /// Where the verifier and the recorder look at each tick.
    pub observe: Observe,
    /// What made the run, carried by an MCAP recording (`world replay`).
    pub run_meta: Option<RunMeta>,
}

/// The run's judges: the verifier (ground truth) and the world's ledger.
#[derive(Debug)]
pub struct Judges {
    /// Recomputes the certificate every tick.
    pub verifier: Verifier,
    /// The world's own counters and events.
    pub ledger: Ledger,
}

impl Judges {
    /// Fresh judges of `scenario`.
    #[must_use]
    pub fn new(scenario: &Scenario) -> Self {
        Self { verifier: Verifier::new(scenario), ledger: Ledger::new(scenario.system.n_agents()) }
    }
}

/// Runs `scenario` with controls from `source`; returns how it ended.
///
/// # Errors
/// The source fails, or the recording cannot be written.
pub fn drive<S: Source>(
    scenario: &Scenario,
    source: &mut S,
    judges: &mut Judges,
    options: &DriveOptions,
) -> Result<Ended, S::Error> {
    let mut recorder =
        options.record.as_ref().map(|p| Recorder::create_with(p, scenario, options.run_meta.as_ref())).transpose()?;
    let Judges { verifier, ledger } = judges;
    let beside = match options.observe {
        Observe::Beside => drive_beside(scenario, source, ledger, verifier, recorder.as_mut(), options),
        Observe::InLoop => None,
    };
    let ended = match beside {
        Some(ended) => ended,
        None => drive_ticks(scenario, source, ledger, Judging::in_loop(verifier, recorder.as_mut()), options),
    }?;
    if let Some(r) = recorder.as_mut() {
        // The faults (the world's ledger) and an end-of-run runaway were
        // not in any tick's events: the MCAP's /events gets them now.
        r.write_events(&ledger.merged(verifier.current().clone()))?;
        r.finish()?;
    }
    Ok(ended)
}

/// The run with its judges on a thread beside the loop; `None` (and a
/// warning) when no thread could be started, before any tick ran.
fn drive_beside<S: Source>(
    scenario: &Scenario,
    source: &mut S,
    ledger: &mut Ledger,
    verifier: &mut Verifier,
    recorder: Option<&mut Recorder>,
    options: &DriveOptions,
) -> Option<Result<Ended, S::Error>> {
    let channel = crate::judging::channel(scenario.system.n_agents(), scenario.obstacles.len());
    std::thread::scope(|s| {
        let (judging, thread) = match Judging::beside(s, &channel, verifier, recorder) {
            Ok(j) => j,
            Err(e) => {
                eprintln!("world: warning: no thread for the verifier ({e}): it runs in the tick loop");
                return None;
            }
        };
        let ended = drive_ticks(scenario, source, ledger, judging, options);
        let failed = thread.join().unwrap_or_else(|panic| std::panic::resume_unwind(panic));
        Some(match (failed, ended) {
            (Some(e), Ok(_)) => Err(e.into()),
            (Some(e), ended) => {
                eprintln!("world: the recording failed too: {e}");
                ended
            }
            (None, ended) => ended,
        })
    })
}

/// Every tick of the run with `judging` (dropped at the end, which ends a
/// thread beside the loop once it has judged every tick), then the end.
fn drive_ticks<S: Source>(
    scenario: &Scenario,
    source: &mut S,
    ledger: &mut Ledger,
    mut judging: Judging<'_>,
    options: &DriveOptions,
) -> Result<Ended, S::Error> {
    let mut run = Driver {
        scenario,
        truth: Truth::new(scenario),
        controls: Controls {
            u: vec![Vec3::zeros(); scenario.system.n_agents()],
            nominal: vec![Vec3::zeros(); scenario.system.n_agents()],
            replaced: vec![false; scenario.system.n_agents()],
        },
        neighbors: Vec::with_capacity(64),
        phase: Phase::default(),
        progress: Progress::new(scenario.ticks(), options.progress),
    };
    let mut stop = Stop::Finished;
    let mut last_tick = 0;
    for k in 0..=scenario.ticks() {
        last_tick = k;
        if let Some(s) = run.tick(k, source, ledger, &mut judging)? {
            stop = s;
            break;
        }
    }
    run.progress.finish();
    source.finish(last_tick, ledger);
    let end = Tick { k: last_tick, t: run.truth.time(scenario), truth: &run.truth };
    source.publish(end, &run.controls, Publish::End);
    Ok(Ended { stop, last_tick, parallel_ticks: run.phase.ticks })
}

/// Every applied control clipped to its agent's actuator bound,
/// ‖u_i‖ ≤ u_max_i, direction kept (docs/design.md §17): once, here, so the
/// in-process run, the agent processes and every fallback agree. An agent
/// without a bound keeps its u bit for bit.
fn clip_to_bounds(u: &mut [Vec3], u_max: &[Option<f64>]) {
    for (u, bound) in u.iter_mut().zip(u_max) {
        if let Some(m) = bound {
            *u = safeswarm_control::saturation::clip(u, *m);
        }
    }
}

/// The loop's state between ticks.
struct Driver<'a> {
    scenario: &'a Scenario,
    truth: Truth,
    controls: Controls,
    neighbors: Vec<Neighbor>,
    phase: Phase,
    progress: Progress,
}

/// The slots of a sensing phase on worker threads: one output and one turn
/// per agent, and how many ticks ran there.
#[derive(Default)]
struct Phase {
    outputs: Vec<ControlOutput>,
    turns: Vec<AgentTurn>,
    ticks: u64,
}

impl Driver<'_> {
    /// Tick k; `Some` ends the run.
    fn tick<S: Source>(
        &mut self,
        k: u64,
        source: &mut S,
        ledger: &mut Ledger,
        judging: &mut Judging<'_>,
    ) -> Result<Option<Stop>, S::Error> {
        let scenario = self.scenario;
        let t = self.truth.time(scenario);
        source.begin(k)?;
        self.truth.tabulate(source.workers().map(|w| w.pool));
        if let Some(stop) = self.sense(k, t, source, ledger, judging) {
            return Ok(Some(stop));
        }
        let tick = Tick { k, t, truth: &self.truth };
        self.controls.replaced.fill(false);
        let last = match source.collect(tick, ledger, &mut self.controls)? {
            Collected::Go => false,
            Collected::Last => true,
            Collected::Runaway { agent, detail } => {
                judging.runaway(k, agent, detail);
                source.publish(tick, &self.controls, Publish::Runaway(agent));
                return Ok(Some(Stop::Runaway));
            }
            Collected::Interrupted => return Ok(Some(Stop::Interrupted)),
        };
        clip_to_bounds(&mut self.controls.u, &scenario.u_max);
        if crate::guard_stage::applies(scenario) && source.actuator_guard() {
            let pool = source.workers().map(|w| w.pool);
            let (truth, c) = (&self.truth, &mut self.controls);
            let replaced =
                crate::guard_stage::apply(scenario, truth, (&mut c.u, &mut c.replaced), &mut self.neighbors, pool);
            ledger.guard_overrides(replaced);
        }
        let frame = self.truth.frame((k, t), &self.controls.u, &self.controls.nominal, source.outputs());
        judging.observe(&frame)?;
        source.publish(tick, &self.controls, Publish::Tick);
        self.progress.set(k, || source.progress(ledger));
        if last || k == scenario.ticks() {
            return Ok(Some(Stop::Finished));
        }
        source.between(k, ledger);
        self.truth.step_on(scenario, &self.controls.u, source.workers().map(|w| w.pool));
        source.stepped();
        Ok(self.truth.first_non_finite().map(|i| {
            judging.runaway(k + 1, i, RUNAWAY_STATE.into());
            // Tick k's replacements are not tick k + 1's (a monitor counts them).
            self.controls.replaced.fill(false);
            let after = Tick { k: k + 1, t: self.truth.time(scenario), truth: &self.truth };
            source.publish(after, &self.controls, Publish::Runaway(i));
            Stop::Runaway
        }))
    }

    /// The sensing phase: perceives every agent the source senses and hands
    /// it the view, on the source's workers if it lends them; `Some` when a
    /// control ran away.
    fn sense<S: Source>(
        &mut self,
        k: u64,
        t: f64,
        source: &mut S,
        ledger: &mut Ledger,
        judging: &mut Judging<'_>,
    ) -> Option<Stop> {
        let tick = Tick { k, t, truth: &self.truth };
        if let Some(workers) = source.workers() {
            let n = self.scenario.system.n_agents();
            self.phase.outputs.resize(n, ControlOutput::default());
            self.phase.turns.resize(n, AgentTurn::default());
            crate::parallel::sense_and_control(
                workers,
                self.scenario,
                tick,
                &mut self.phase.outputs,
                &mut self.phase.turns,
            );
            self.phase.ticks += 1;
            return self.hand_back(k, t, source, ledger, judging);
        }
        for i in 0..self.scenario.system.n_agents() {
            if !source.senses(i) {
                continue;
            }
            let (view, report) = self.truth.perceive(self.scenario, i, &mut self.neighbors);
            overflow(ledger, (k, t), i, report.dropped);
            if let Err(detail) = source.sensed(tick, i, &view, &mut self.controls) {
                judging.runaway(k, i, detail);
                return Some(Stop::Runaway);
            }
        }
        None
    }

    /// After a phase on the workers: logs every agent's overflow and hands
    /// its control back to the source, in index order, until the first
    /// whose control ran away (`Some`).
    fn hand_back<S: Source>(
        &mut self,
        k: u64,
        t: f64,
        source: &mut S,
        ledger: &mut Ledger,
        judging: &mut Judging<'_>,
    ) -> Option<Stop> {
        for (i, (turn, output)) in self.phase.turns.iter().zip(&self.phase.outputs).enumerate() {
            overflow(ledger, (k, t), i, turn.dropped);
            if let Some(detail) = &turn.runaway {
                judging.runaway(k, i, detail.clone());
                return Some(Stop::Runaway);
            }
            source.controlled(i, output, &mut self.controls);
        }
        None
    }
}

/// Logs that `dropped` entities within R did not fit agent i's sensing
/// sample at tick (k, t), if any did.
fn overflow(ledger: &mut Ledger, (k, t): (u64, f64), i: usize, dropped: usize) {
    if dropped > 0 {
        ledger.fault(Event {
            tick: k,
            t,
            kind: EventKind::NeighborOverflow,
            agents: vec![i],
            detail: format!("{dropped} entities within R did not fit the sensing sample"),
        });
    }
}

#[cfg(test)]
mod tests {
    use safeswarm_control::Perception;
    use safeswarm_verify::record::RecordError;

    use super::*;

    /// A source that lends two workers whose hook runs away at agent
    /// `runaway`, and notes which hook the driver called.
    struct Lending {
        pool: rayon::ThreadPool,
        hook: RunsAway,
        sensed: usize,
        controlled: Vec<usize>,
    }

    struct RunsAway {
        runaway: usize,
    }

    impl AgentControl for RunsAway {
        fn control(&self, i: usize, view: &Perception<'_>) -> Result<ControlOutput, String> {
            if i == self.runaway {
                return Err(format!("agent {i} runs away"));
            }
            Ok(ControlOutput { u: view.own.q, ..ControlOutput::default() })
        }
    }

    impl Source for Lending {
        type Error = RecordError;

        fn begin(&mut self, _k: u64) -> Result<(), RecordError> {
            Ok(())
        }

        fn sensed(&mut self, _: Tick<'_>, _: usize, _: &Perception<'_>, _: &mut Controls) -> Result<(), String> {
            self.sensed += 1;
            Ok(())
        }

        fn workers(&self) -> Option<Workers<'_>> {
            Some(Workers { pool: &self.pool, control: &self.hook })
        }

        fn controlled(&mut self, i: usize, output: &ControlOutput, controls: &mut Controls) {
            controls.u[i] = output.u;
            self.controlled.push(i);
        }

        fn collect(&mut self, _: Tick<'_>, _: &mut Ledger, _: &mut Controls) -> Result<Collected, RecordError> {
            Ok(Collected::Go)
        }
    }

    #[test]
    fn the_driver_runs_a_lent_phase_and_hands_back_in_order_up_to_the_runaway() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/swap.toml");
        let scenario = Scenario::load(&path).expect("swap");
        let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build().expect("two threads");
        let mut source = Lending { pool, hook: RunsAway { runaway: 5 }, sensed: 0, controlled: Vec::new() };
        let mut judges = Judges::new(&scenario);
        let ended = drive(&scenario, &mut source, &mut judges, &DriveOptions::default()).expect("drive");
        assert_eq!((ended.stop, ended.last_tick, ended.parallel_ticks), (Stop::Runaway, 0, 1));
        assert_eq!(source.controlled, [0, 1, 2, 3, 4], "in index order, none from the runaway on");
        assert_eq!(source.sensed, 0, "the one-by-one hook is not called when workers are lent");
        let runaway = judges.verifier.current().violations.iter().find(|e| e.kind == EventKind::Runaway);
        assert_eq!(runaway.map(|e| e.agents.clone()), Some(vec![5]));
    }

    /// A source whose agent 2 asks for 10⁶ m/s² at ticks 3–5 and every
    /// other request is zero; notes the agents flagged replaced in each
    /// tick's published truth.
    #[derive(Default)]
    struct Pushes {
        replaced: Vec<Vec<usize>>,
    }

    impl Source for Pushes {
        type Error = RecordError;

        fn begin(&mut self, _k: u64) -> Result<(), RecordError> {
            Ok(())
        }

        fn sensed(&mut self, _: Tick<'_>, _: usize, _: &Perception<'_>, _: &mut Controls) -> Result<(), String> {
            Ok(())
        }

        fn collect(&mut self, tick: Tick<'_>, _: &mut Ledger, c: &mut Controls) -> Result<Collected, RecordError> {
            c.u.fill(Vec3::zeros());
            if (3..=5).contains(&tick.k) {
                c.u[2] = Vec3::new(1e6, 0.0, 0.0);
            }
            Ok(Collected::Go)
        }

        fn publish(&mut self, _: Tick<'_>, controls: &Controls, what: Publish) {
            if matches!(what, Publish::Tick) {
                self.replaced.push((0..controls.replaced.len()).filter(|&i| controls.replaced[i]).collect());
            }
        }
    }

    #[test]
    fn the_actuator_stage_flags_the_controls_it_replaced_on_their_ticks_alone() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/swap.toml");
        let guarded = Some(safeswarm_control::sampled::SafetyMode::Guarded);
        let scenario = Scenario::load(&path).expect("swap").with_safety_mode(guarded).with_timing(Some(0.01), None);
        let scenario = scenario.expect("ten ticks");
        let mut source = Pushes::default();
        let mut judges = Judges::new(&scenario);
        drive(&scenario, &mut source, &mut judges, &DriveOptions::default()).expect("drive");
        let want: Vec<Vec<usize>> = (0..=10).map(|k| if (3..=5).contains(&k) { vec![2] } else { vec![] }).collect();
        assert_eq!(source.replaced, want, "agent 2 at ticks 3-5, nobody else, never later");
    }

    #[test]
    fn only_bounded_agents_are_clipped() {
        let mut u = vec![Vec3::new(3.0, 4.0, 0.0), Vec3::new(3.0, 4.0, 0.0), Vec3::new(0.3, 0.4, 0.0)];
        clip_to_bounds(&mut u, &[None, Some(1.0), Some(1.0)]);
        assert_eq!(u[0], Vec3::new(3.0, 4.0, 0.0));
        assert!((u[1] - Vec3::new(0.6, 0.8, 0.0)).norm() <= 1e-15);
        assert_eq!(u[2], Vec3::new(0.3, 0.4, 0.0));
    }
}
