//! The controls of agent processes over iceoryx2: a [`Source`] for
//! [`crate::drive`]. Each tick it publishes every live agent's sensing,
//! waits for the commands (lockstep: all of them, or the agent timeout;
//! real time: until the deadline), classifies each ([`classify`]), steps
//! each agent's [`AgentLink`], and applies the command, the last one, or the
//! fallback. Monitors get every tick's truth.

mod collect;
mod futex;
mod outside;
mod publish;

pub use outside::{Segment, auto_path, make_segment, refuse_foreign};

use safeswarm_control::Perception;
use safeswarm_os::clock::{Nanos, now_ns};
use safeswarm_scenario::Scenario;
use safeswarm_verify::{Event, Ledger};
use safeswarm_wire::messages::{Command, Mode};
use safeswarm_wire::wake::WakeError;

use super::MultiOptions;
use super::agent_link::{AgentLink, Fault, Health, LinkEvent};
use super::cpu_meter::{CpuFigures, CpuMeter};
use super::error::RunError;
use super::schedule::Schedule;
use super::sensing_wire::Wire;
use super::stages::Timing;
use super::timer::DeadlineTimer;
use crate::drive::{Collected, Controls, Publish, Source, Tick};
use crate::fallback;

/// Ticks whose publication times are kept to time late commands.
const PUBLISHED_RING: usize = 64;

/// When this tick's pieces happened [ns, CLOCK_MONOTONIC].
#[derive(Debug, Clone, Copy, Default)]
struct Clock {
    /// Its scheduled start (real time).
    scheduled: u64,
    /// Its sensing went out.
    published: u64,
    /// The last command came (or the world gave up).
    last_in: u64,
    /// The last command of this host's agents came (with `--remote`).
    last_local_in: u64,
    /// The world began applying the controls.
    integrate_start: u64,
}

/// Agent processes as the source of the controls.
pub struct Remote<'s> {
    scenario: &'s Scenario,
    o: &'s MultiOptions,
    wire: Wire<'s>,
    timer: &'s DeadlineTimer,
    links: Vec<AgentLink>,
    /// The run's stages (and the floor's, measured before).
    pub timing: Timing,
    period_ns: u64,
    schedule: Schedule,
    clock: Clock,
    published_at: [u64; PUBLISHED_RING],
    /// Per agent, this tick: its truth flags, its command for this tick,
    /// and (real time) the newest late command newer than the applied one.
    flags: Vec<u32>,
    got: Vec<Option<Command>>,
    late: Vec<Option<Command>>,
    /// Healthy agents whose command for this tick has not come.
    pending: Vec<usize>,
    /// The futex wake path's segment and reply word (`--wake futex`).
    futex: futex::FutexWake,
    /// Real time: the processes' CPU per tick ([`Remote::cpu_figures`]).
    meter: CpuMeter,
    /// The neighbour buffer of sampled mode's held-command stage.
    held_scratch: Vec<safeswarm_control::Neighbor>,
}

impl<'s> Remote<'s> {
    /// The source over `wire`, whose agents all said hello (`links`), and
    /// the run's wake segment ([`make_segment`]; `None`: the events path).
    #[must_use]
    pub fn new(
        scenario: &'s Scenario,
        o: &'s MultiOptions,
        wire: Wire<'s>,
        links: Vec<AgentLink>,
        (timer, period_ns): (&'s DeadlineTimer, u64),
        timing: Timing,
        segment: Option<Result<Segment, WakeError>>,
    ) -> Self {
        let n = links.len();
        let mut remote = Self {
            scenario,
            o,
            wire,
            timer,
            links,
            timing,
            period_ns,
            schedule: Schedule::new(period_ns),
            clock: Clock::default(),
            published_at: [0; PUBLISHED_RING],
            flags: vec![0; n],
            got: vec![None; n],
            late: vec![None; n],
            pending: Vec::with_capacity(n),
            futex: futex::FutexWake::default(),
            meter: CpuMeter::new(scenario.ticks() + 1, o.mode == Mode::Realtime),
            held_scratch: Vec::new(),
        };
        remote.adopt_segment(segment);
        remote
    }

    /// The processes' CPU per tick between a quarter and three quarters of
    /// a real-time run (`None` in lockstep, or for a run cut short).
    pub fn cpu_figures(&mut self) -> Option<CpuFigures> {
        self.meter.finish()
    }

    /// Real time: what each agent process holds as the run ends (policy,
    /// priority, CPUs, locked memory, code on huge pages), read from the
    /// kernel into the timing's report. Read after the last tick, not after
    /// the hellos: an agent asks for real time once it is connected, before
    /// it answers its first tick, so only an answer proves its request is
    /// done (a look right after the hellos could still find it on the
    /// world's CPUs). A dead agent's entry says so (`unknown (process
    /// gone?)`).
    pub fn read_agent_grants(&mut self) {
        let children = &self.wire.children;
        if let Some(rt) = self.timing.rt.as_mut() {
            rt.agents = (0..self.links.len())
                .map(|i| children.pid(i).map(safeswarm_os::rt::inspect).unwrap_or_default())
                .collect();
        }
    }

    /// Periods skipped by a late loop (re-phased).
    #[must_use]
    pub fn skipped_periods(&self) -> u64 {
        self.schedule.skipped
    }

    fn realtime(&self) -> bool {
        self.o.mode == Mode::Realtime
    }

    /// Steps agent i's link by `event` at tick k and reports the fault.
    fn on(&mut self, k: u64, i: usize, event: LinkEvent, ledger: &mut Ledger) {
        if let Some(f) = self.links[i].on(event) {
            self.report(k, i, &f, ledger);
        }
    }

    /// Logs agent i's event at tick k and lists it in the summary's `faults`.
    fn report(&self, k: u64, i: usize, f: &Fault, ledger: &mut Ledger) {
        let detail = f.detail(i, fallback::describe(self.scenario.fallback));
        eprintln!("world: tick {k}: {detail}");
        ledger.fault(Event { tick: k, t: k as f64 * self.scenario.dt, kind: f.kind, agents: vec![i], detail });
    }

    /// Respawns dead agents. In lockstep the world waits (up to the connect
    /// timeout) for the new process's hello, so it rejoins at the next tick
    /// however slow its start; in real time it rejoins when it answers.
    fn restart_dead(&mut self, k: u64, ledger: &mut Ledger) {
        for i in 0..self.links.len() {
            if self.links[i].health() != Health::Dead || self.wire.children.pid(i).is_some() {
                continue;
            }
            if let Err(e) = self.wire.children.spawn_agent(i) {
                eprintln!("world: tick {k}: restarting agent {i} failed: {e}");
                continue;
            }
            let pid = self.wire.children.pid(i);
            self.slot_restarted(i);
            self.on(k, i, LinkEvent::Restarted { pid }, ledger);
            if self.o.mode == Mode::Lockstep && self.wire.await_hello(i, k, ledger, self.o.connect_timeout) {
                self.on(k, i, LinkEvent::Rejoined { at: k + 1 }, ledger);
            }
        }
    }
}

impl Source for Remote<'_> {
    type Error = RunError;

    fn begin(&mut self, k: u64) -> Result<(), RunError> {
        let children = &*self.wire.children;
        self.meter.at_tick(k, || (0..self.links.len()).map(|i| children.pid(i)).collect());
        if self.realtime() {
            if self.clock.scheduled == 0 {
                // The first tick: 1 ms from now, not from when the schedule
                // was made (the prime and the judging thread came between,
                // and a first tick due before them would start with its
                // deadline mostly gone).
                self.schedule = Schedule::new(self.period_ns);
            }
            let (start, late) = self.schedule.wait(k);
            self.clock.scheduled = start;
            self.timing.run.record_tick_start(start + late, late);
        }
        // Late joiners get the static data on the next connection update.
        self.wire.update_connections();
        self.prepare_wake(k);
        self.clock.published = now_ns();
        self.published_at[(k % PUBLISHED_RING as u64) as usize] = self.clock.published;
        self.flags.fill(0);
        self.got.fill(None);
        self.late.fill(None);
        Ok(())
    }

    fn senses(&self, i: usize) -> bool {
        self.links[i].health() != Health::Dead
    }

    /// The agents' commands come late, stale or from a fallback: the
    /// guarded mode's stage passes them through the rule at the tick's truth,
    /// unless the run applies the nominal alone (`--no-safety`).
    fn actuator_guard(&self) -> bool {
        self.o.safety
    }

    fn sensed(&mut self, tick: Tick<'_>, i: usize, view: &Perception<'_>, _: &mut Controls) -> Result<(), String> {
        self.before_sample(i);
        let hash = self.wire.hash;
        let route = self.futex.route(i);
        self.wire.publish_in_place(i, route, |s| s.set_in_use(tick.k, hash, view.own, view.neighbors, view.leader));
        Ok(())
    }

    fn collect(&mut self, tick: Tick<'_>, ledger: &mut Ledger, controls: &mut Controls) -> Result<Collected, RunError> {
        self.collect_commands(tick, ledger, controls)
    }

    fn publish(&mut self, tick: Tick<'_>, controls: &Controls, what: Publish) {
        self.publish_truth(tick, controls, what);
    }

    fn between(&mut self, k: u64, ledger: &mut Ledger) {
        if self.o.restart_dead {
            self.restart_dead(k, ledger);
        }
    }

    fn stepped(&mut self) {
        self.timing.run.integration.record(Nanos::between(self.clock.integrate_start, now_ns()));
    }

    fn finish(&mut self, k: u64, ledger: &mut Ledger) {
        self.count_leftovers(k, ledger);
    }

    fn progress(&self, ledger: &Ledger) -> String {
        format!("{} misses", ledger.deadline_misses())
    }
}
