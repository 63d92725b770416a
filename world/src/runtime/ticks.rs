//! The world's tick loop of a multi-process run: sense → publish → wait for
//! the commands (WaitSet over one listener per agent and a deadline timer) →
//! validate → observe → publish the truth → integrate.

use std::collections::HashMap;
use std::time::{Duration, Instant};

use anyhow::Context;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::{CallbackProgression, WaitSetAttachmentId, ipc};
use iceoryx2::service::port_factory::PortFactory as _;
use safeswarm_control::{Neighbor, Vec3};
use safeswarm_interfaces::clock::{Nanos, now_ns};
use safeswarm_interfaces::messages::{
    Command, CommandStatus, Mode, RUNAWAY_CONTROL_ERROR, RUNAWAY_STATE, Sensing, SensingKind, TruthEntry, TruthHeader,
    TruthKind, flags,
};
use safeswarm_interfaces::run_info::run_info;
use safeswarm_interfaces::{Scenario, rt, signals};
use safeswarm_verify::record::Recorder;
use safeswarm_verify::{Event, EventKind, Ledger, Summary, Verifier};

use super::children::Children;
use super::gate::Gate;
use super::namespace::Namespace;
use super::ports::Ports;
use super::schedule::Schedule;
use super::stages::{Stages, Timing};
use super::timer::DeadlineTimer;
use super::{HUNG_AFTER_MISSES, MultiOptions};
use crate::fallback;
use crate::inprocess::Progress;
use crate::outcome::Outcome;
use crate::truth::Truth;

/// Ticks whose publication times are kept to time late commands.
const PUBLISHED_RING: usize = 64;

/// Longest single WaitSet wait: children are checked for death at least
/// this often.
const POLL: Duration = Duration::from_millis(50);

/// The real-time scheduling the processes of a run hold, read back from the
/// kernel once every agent has connected.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct RtReport {
    /// The world.
    pub world: rt::Grant,
    /// Agent i (`refused` stays empty: agents print their own refusals).
    pub agents: Vec<rt::Grant>,
}

/// Health of one agent as the world sees it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Health {
    Ok,
    Hung,
    Dead,
    Invalid,
}

#[derive(Debug, Clone)]
struct Slot {
    u: Vec3,
    u_nominal: Vec3,
    barrier: f64,
    active: u32,
    health: Health,
    misses: u32,
    consecutive_misses: u32,
    greeted: bool,
    /// Tick of the command applied now: a late command is taken only if newer.
    applied_tick: Option<u64>,
}

/// A command that ends its agent's or the run's normal course.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Bad {
    /// Non-finite values: the agent lies (fault, fallback).
    NonFinite,
    /// The agent's control could not be computed: a runaway (stops the run).
    ControlError,
}

/// What ended the tick loop early.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Stop {
    Finished,
    Interrupted,
    Runaway,
    Fallback,
}

/// Runs the scenario with one process per agent; returns the outcome, the
/// world's own summary (from the same verifier as in-process runs) and the
/// timing.
///
/// # Errors
/// The run name is in use (a [`super::NamespaceError`] in the chain), iceoryx2
/// fails, or the agents do not connect.
#[allow(clippy::too_many_lines)]
pub fn run_multi_process(scenario: &Scenario, o: &MultiOptions) -> anyhow::Result<(Outcome, Summary, Timing)> {
    let start = Instant::now();
    let namespace = Namespace::acquire(&o.run)?;
    let n = scenario.system.n_agents();
    let entries = n + scenario.obstacles.len();
    // With the run lock held, a service that exists was left by a dead
    // world whose processes are still attached.
    let ports = Ports::create(namespace.node(), &o.run, n, entries)?;
    let rate_hz = match o.mode {
        Mode::Lockstep => 0.0,
        Mode::Realtime => o.rate_hz.unwrap_or(1.0 / scenario.dt),
    };
    let info = run_info(scenario, &o.overrides, o.mode, rate_hz, o.safety, &o.injection)?;
    ports.info.send_copy(info).context("publishing the run's static data")?;

    let mut faults = o.agent_faults.clone();
    faults.resize(n, None);
    let mut children = Children::new(&o.exe, &o.run, n, faults);
    children.sensing_log_dir.clone_from(&o.sensing_log_dir);
    let world_rt = o.rt.then(|| {
        let (world_cpus, agent_cpus) = rt::placement(&rt::available_cpus(), n);
        children.agent_rt = Some(agent_cpus);
        let g = rt::request(rt::WORLD_PRIORITY, &world_cpus);
        for r in &g.refused {
            eprintln!("world: warning: real time: {r}");
        }
        g
    });
    if let Some(summary) = &o.monitor {
        children.spawn_monitor(summary.as_deref())?;
    }
    let remote = o.remote.as_ref().map_or(&[][..], |r| &r.ids[..]);
    let mut remote_keys = Vec::with_capacity(remote.len());
    for i in 0..n {
        if remote.contains(&i) {
            remote_keys.push(children.remote_agent(i)?);
        } else {
            children.spawn_agent(i)?;
        }
    }
    let bridge = o.remote.as_ref().map(|r| super::remote::spawn(r, &o.run, &remote_keys)).transpose()?;

    let result = Loop::new(scenario, o, &ports, &mut children, info.hash, rate_hz).and_then(|mut l| {
        l.timing.rt = world_rt.map(|world| RtReport { world, agents: Vec::new() });
        l.run(start)
    });

    // Teardown, whatever happened: stop the agents, end the monitors' view.
    for (i, a) in ports.agents.iter().enumerate() {
        let _ = a.sensing.send_copy(children.sealed(i, Sensing::stop(info.hash)));
        let _ = a.wake.notify();
    }
    children.stop_agents(Duration::from_millis(500));
    let bridge_figures = bridge.and_then(super::remote::Bridge::finish);
    let monitor_status = children.stop_monitor(Duration::from_secs(5));
    drop(ports);
    let left = namespace.release(Duration::from_millis(500));
    if !left.is_empty() {
        eprintln!(
            "world: {} process(es) of run {} still attached (pids {left:?}); their files stay until the next run",
            left.len(),
            o.run
        );
    }
    let (outcome, mut summary, mut timing) = result?;
    timing.bridge = bridge_figures;
    summary.wall_time = start.elapsed().as_secs_f64();
    if let Some(Some(status)) = o.monitor.as_ref().map(|_| monitor_status)
        && !status.success()
        && status.code() != Some(3)
    {
        eprintln!("world: the monitor exited with {status}");
    }
    Ok((outcome, summary, timing))
}

struct Loop<'a> {
    scenario: &'a Scenario,
    o: &'a MultiOptions,
    ports: &'a Ports,
    children: &'a mut Children,
    hash: u64,
    period_ns: u64,
    n: usize,
    slots: Vec<Slot>,
    verifier: Verifier,
    ledger: Ledger,
    timing: Timing,
    gate: Gate,
}

impl<'a> Loop<'a> {
    fn new(
        scenario: &'a Scenario,
        o: &'a MultiOptions,
        ports: &'a Ports,
        children: &'a mut Children,
        hash: u64,
        rate_hz: f64,
    ) -> anyhow::Result<Self> {
        let n = scenario.system.n_agents();
        let slot = Slot {
            u: Vec3::zeros(),
            u_nominal: Vec3::zeros(),
            barrier: 0.0,
            active: 0,
            health: Health::Ok,
            misses: 0,
            consecutive_misses: 0,
            greeted: false,
            applied_tick: None,
        };
        let period_ns = if rate_hz > 0.0 { (1e9 / rate_hz).round() as u64 } else { 0 };
        Ok(Self {
            scenario,
            o,
            ports,
            children,
            hash,
            period_ns,
            n,
            slots: vec![slot; n],
            verifier: Verifier::new(scenario),
            ledger: Ledger::new(n),
            timing: Timing {
                run: Stages::new(Nanos(period_ns)),
                local_round_trip: o.remote.as_ref().map(|_| super::Latency::new()),
                ..Timing::default()
            },
            gate: Gate::default(),
        })
    }

    fn fault(&mut self, tick: u64, i: usize, kind: EventKind, what: &str) {
        let action = fallback::describe(self.scenario.fallback);
        self.report(tick, i, kind, format!("agent {i} {what}; {action}"));
    }

    /// Logs an event of agent i at `tick` and records it in the summary's
    /// `faults`.
    fn report(&mut self, tick: u64, i: usize, kind: EventKind, detail: String) {
        eprintln!("world: tick {tick}: {detail}");
        self.ledger.fault(Event { tick, t: tick as f64 * self.scenario.dt, kind, agents: vec![i], detail });
    }

    #[allow(clippy::too_many_lines)]
    fn run(&mut self, start: Instant) -> anyhow::Result<(Outcome, Summary, Timing)> {
        let waitset = signals::waitset().create::<ipc::Service>().map_err(|e| anyhow::anyhow!("WaitSet: {e:?}"))?;
        let timer = DeadlineTimer::new().context("creating the deadline timer")?;
        let mut which: HashMap<WaitSetAttachmentId<ipc::Service>, usize> = HashMap::new();
        let mut guards = Vec::with_capacity(self.n + 1);
        for (i, a) in self.ports.agents.iter().enumerate() {
            let g = waitset.attach_notification(&a.done).map_err(|e| anyhow::anyhow!("attaching agent {i}: {e:?}"))?;
            which.insert(WaitSetAttachmentId::from_guard(&g), i);
            guards.push(g);
        }
        let tg = waitset.attach_notification(&timer).map_err(|e| anyhow::anyhow!("attaching the timer: {e:?}"))?;
        let timer_id = WaitSetAttachmentId::from_guard(&tg);
        let mut woken: Vec<usize> = Vec::with_capacity(self.n);
        let mut timer_fired = false;
        let mut interrupted = false;
        // One wait: marks which listeners fired; drains them.
        let mut wait = |timeout: Duration, woken: &mut Vec<usize>, timer_fired: &mut bool, interrupted: &mut bool| {
            woken.clear();
            let r = waitset.wait_and_process_once_with_timeout(
                |id| {
                    if id == timer_id {
                        *timer_fired = true;
                    } else if let Some(&i) = which.get(&id) {
                        woken.push(i);
                    }
                    CallbackProgression::Continue
                },
                timeout,
            );
            if let Err(e) = r {
                eprintln!("world: WaitSet wait failed: {e:?}");
            }
            // A wait cut short by a stop/continue is not a request to stop:
            // only a received SIGINT, SIGTERM or SIGHUP is.
            *interrupted = signals::requested().is_some();
        };

        // Connection: every agent says hello (or dies trying).
        let connect_start = Instant::now();
        while self.slots.iter().any(|s| !s.greeted) {
            if connect_start.elapsed() > self.o.connect_timeout {
                let missing: Vec<usize> = (0..self.n).filter(|&i| !self.slots[i].greeted).collect();
                anyhow::bail!(
                    "agents {missing:?} did not connect within {:.1} s (run {})",
                    self.o.connect_timeout.as_secs_f64(),
                    self.o.run
                );
            }
            wait(POLL, &mut woken, &mut timer_fired, &mut interrupted);
            if interrupted {
                anyhow::bail!("interrupted while the agents were connecting");
            }
            let _ = self.ports.info.update_connections();
            for i in 0..self.n {
                let a = &self.ports.agents[i];
                let _ = a.done.try_wait(|_| {});
                let credential = self.children.credential(i);
                while let Some(s) = self.gate.receive(i, 0, &a.command, credential, &mut self.ledger) {
                    if CommandStatus::from_wire(s.status) == Some(CommandStatus::Hello) && s.hash == self.hash {
                        self.slots[i].greeted = true;
                    }
                }
                if !self.slots[i].greeted
                    && let Some(status) = self.children.exited(i)
                {
                    anyhow::bail!("agent {i} exited with {status} before connecting (run {})", self.o.run);
                }
            }
        }

        // A monitor the world spawned sees the run from tick 0: wait for its
        // truth subscription (handing it the static data meanwhile).
        if self.o.monitor.is_some() {
            let start = Instant::now();
            while self.ports.truth_service.dynamic_config().number_of_subscribers() == 0 {
                let _ = self.ports.info.update_connections();
                let exited = self.children.monitor.as_mut().is_none_or(|m| !matches!(m.try_wait(), Ok(None)));
                if exited || start.elapsed() > self.o.connect_timeout {
                    eprintln!("world: the monitor did not subscribe; the run starts without waiting for it");
                    break;
                }
                wait(Duration::from_millis(2), &mut woken, &mut timer_fired, &mut interrupted);
                if interrupted {
                    anyhow::bail!("interrupted while waiting for the monitor");
                }
            }
        }
        if let Some(r) = self.timing.rt.as_mut() {
            r.agents = (0..self.n).map(|i| self.children.pid(i).map(rt::inspect).unwrap_or_default()).collect();
        }

        // The raw floor first, on the same processes and ports.
        if self.o.floor_ticks > 0 {
            let floor = self.floor(&mut wait, &mut woken, &mut timer_fired, &mut interrupted, &timer)?;
            self.timing.floor = Some(floor);
        }

        let scenario = self.scenario;
        let n = self.n;
        let ticks = scenario.ticks();
        let o = self.o;
        let remote: &[usize] = o.remote.as_ref().map_or(&[], |r| &r.ids);
        let mut truth = Truth::new(scenario);
        let mut recorder = self.o.record.as_ref().map(|p| Recorder::create(p, scenario)).transpose()?;
        let mut neighbors: Vec<Neighbor> = Vec::with_capacity(64);
        let mut controls = vec![Vec3::zeros(); n];
        let mut nominal = vec![Vec3::zeros(); n];
        let mut got: Vec<Option<Command>> = vec![None; n];
        // Real time: the newest valid command for an earlier tick, newer than
        // the one applied, that arrived during this one. It becomes the
        // agent's last command.
        let mut late: Vec<Option<Command>> = vec![None; n];
        // When each recent tick's sensing went out, for the stages of late commands.
        let mut published_at = [0u64; PUBLISHED_RING];
        let mut entry_flags = vec![0u32; n];
        let mut progress = Progress::new(ticks, self.o.progress);
        let realtime = self.o.mode == Mode::Realtime;
        let mut schedule = Schedule::new(self.period_ns);
        let mut stop = Stop::Finished;
        let mut last_tick = 0;
        'ticks: for k in 0..=ticks {
            last_tick = k;
            let t = truth.time(scenario);
            let mut scheduled = 0;
            if realtime {
                let (start, late) = schedule.wait(k);
                scheduled = start;
                self.timing.run.record_tick_start(start + late, late);
            }
            // Late joiners get the static data on the next connection update.
            let _ = self.ports.info.update_connections();
            // Sense and publish.
            let published = now_ns();
            published_at[(k % PUBLISHED_RING as u64) as usize] = published;
            for i in 0..n {
                got[i] = None;
                late[i] = None;
                entry_flags[i] = 0;
                if self.slots[i].health == Health::Dead {
                    continue;
                }
                let (leader, report) = truth.sense(scenario, i, &mut neighbors);
                if report.dropped > 0 {
                    self.ledger.fault(Event {
                        tick: k,
                        t,
                        kind: EventKind::NeighborOverflow,
                        agents: vec![i],
                        detail: format!("{} entities within R did not fit the sensing sample", report.dropped),
                    });
                }
                let mut s = Sensing::new(k, self.hash, truth.agents()[i], &neighbors, leader);
                s.sent_ns = now_ns();
                let a = &self.ports.agents[i];
                let _ = a.sensing.send_copy(self.children.sealed(i, s));
                let _ = a.wake.notify();
            }
            // Wait for the commands.
            let deadline = if realtime { scheduled + self.period_ns } else { u64::MAX };
            if realtime {
                timer.arm(deadline).context("arming the deadline timer")?;
            }
            timer_fired = false;
            let wait_start = Instant::now();
            let mut pending: Vec<usize> = (0..n).filter(|&i| self.slots[i].health == Health::Ok).collect();
            let mut last_in = published;
            let mut last_local_in = published;
            while !pending.is_empty() {
                let timeout = if realtime { POLL } else { POLL.min(self.o.agent_timeout) };
                wait(timeout, &mut woken, &mut timer_fired, &mut interrupted);
                if interrupted {
                    stop = Stop::Interrupted;
                    break 'ticks;
                }
                for &i in &woken {
                    let _ = self.ports.agents[i].done.try_wait(|_| {});
                }
                // Poll every pending subscriber: cheap (shared memory), and
                // immune to a lost wake-up.
                let mut bad = None;
                pending.retain(|&i| {
                    let (sub, credential) = (&self.ports.agents[i].command, self.children.credential(i));
                    while let Some(c) = self.gate.receive(i, k, sub, credential, &mut self.ledger) {
                        let hello = c.status == CommandStatus::Hello as u32;
                        if c.hash != self.hash || (c.tick == u64::MAX && !hello) {
                            self.ledger.rejected();
                            entry_flags[i] |= flags::REJECTED;
                            continue;
                        }
                        match CommandStatus::from_wire(c.status) {
                            Some(CommandStatus::Hello) => continue,
                            Some(CommandStatus::Ok) if c.tick == k => {
                                if !c.is_finite() {
                                    self.ledger.rejected();
                                    entry_flags[i] |= flags::REJECTED;
                                    bad.get_or_insert((i, Bad::NonFinite));
                                    continue;
                                }
                                let arrived = now_ns();
                                last_in = last_in.max(arrived);
                                if !remote.contains(&i) {
                                    last_local_in = last_local_in.max(arrived);
                                }
                                self.timing.run.record_agent_stages(&c, published, Some(arrived));
                                got[i] = Some(c);
                                return false;
                            }
                            // On time, or late and newer than the applied
                            // command, a failed control is a runaway.
                            Some(CommandStatus::ControlError)
                                if c.tick == k
                                    || (c.tick < k && self.slots[i].applied_tick.is_none_or(|a| a < c.tick)) =>
                            {
                                bad = Some((i, Bad::ControlError));
                                return false;
                            }
                            Some(CommandStatus::Echo) => {}
                            Some(CommandStatus::Ok) if c.tick < k && realtime && !c.is_finite() => {
                                self.ledger.rejected();
                                entry_flags[i] |= flags::REJECTED;
                                bad.get_or_insert((i, Bad::NonFinite));
                            }
                            Some(CommandStatus::Ok) if c.tick < k => {
                                self.ledger.stale();
                                let newer = self.slots[i].applied_tick.is_none_or(|a| a < c.tick)
                                    && late[i].is_none_or(|l| l.tick < c.tick);
                                if realtime && newer {
                                    if k - c.tick < PUBLISHED_RING as u64 {
                                        let sense_sent = published_at[(c.tick % PUBLISHED_RING as u64) as usize];
                                        self.timing.run.record_agent_stages(&c, sense_sent, None);
                                    }
                                    late[i] = Some(c);
                                }
                            }
                            Some(_) if c.tick < k => self.ledger.stale(),
                            _ => {
                                self.ledger.rejected();
                                entry_flags[i] |= flags::REJECTED;
                            }
                        }
                    }
                    true
                });
                if let Some((i, why)) = bad {
                    if why == Bad::ControlError {
                        controls[i] = Vec3::repeat(f64::NAN);
                        let at = (k, t);
                        self.stop_runaway(&truth, &controls, &nominal, &mut entry_flags, at, i, RUNAWAY_CONTROL_ERROR);
                        stop = Stop::Runaway;
                        break 'ticks;
                    }
                    if self.slots[i].health == Health::Ok {
                        self.slots[i].health = Health::Invalid;
                        self.fault(k, i, EventKind::AgentInvalid, "sent a non-finite command");
                        pending.retain(|&j| j != i);
                    }
                }
                if realtime && (timer_fired || now_ns() >= deadline) {
                    break;
                }
                if !realtime && wait_start.elapsed() >= self.o.agent_timeout {
                    break;
                }
                if woken.is_empty() {
                    self.check_deaths(k, &mut pending);
                }
            }
            if !pending.is_empty() {
                self.check_deaths(k, &mut pending);
            }
            // A hung or lying agent rejoins when it answers the current tick
            // with a valid command; it is not waited for.
            #[allow(clippy::needless_range_loop)] // i indexes slots, ports, got and children alike
            for i in 0..n {
                if matches!(self.slots[i].health, Health::Hung | Health::Invalid) {
                    let (sub, credential) = (&self.ports.agents[i].command, self.children.credential(i));
                    while let Some(c) = self.gate.receive(i, k, sub, credential, &mut self.ledger) {
                        if c.hash == self.hash && c.tick == k && c.status == CommandStatus::Ok as u32 && c.is_finite() {
                            got[i] = Some(c);
                        } else if c.tick < k {
                            self.ledger.stale();
                        } else if c.status != CommandStatus::Hello as u32 {
                            // Under its fallback the agent's bad answers
                            // (NaN, a failed control, a foreign hash) are counted.
                            self.ledger.rejected();
                        }
                    }
                    if got[i].is_some() {
                        self.report(
                            k,
                            i,
                            EventKind::AgentRecovered,
                            format!("agent {i} answers again; its commands are applied"),
                        );
                    } else if self.children.exited(i).is_some() {
                        self.slots[i].health = Health::Dead;
                        self.fault(k, i, EventKind::AgentDead, "died");
                    }
                }
            }
            // A tick with missing commands took at least until the world gave up.
            if !pending.is_empty() {
                last_in = now_ns();
            }
            self.timing.run.round_trip.record(Nanos::between(published, last_in));
            if let Some(l) = self.timing.local_round_trip.as_mut() {
                let local_late = pending.iter().any(|i| !remote.contains(i));
                l.record(Nanos::between(published, if local_late { last_in } else { last_local_in }));
            }
            if realtime {
                self.timing.run.record_tick_misses(pending.len());
            }
            let integrate_start = now_ns();
            // Misses and hangs.
            for &i in &pending {
                if realtime {
                    let s = &mut self.slots[i];
                    s.misses += 1;
                    // A late answer is a miss, not silence.
                    s.consecutive_misses = if late[i].is_some() { 0 } else { s.consecutive_misses + 1 };
                    entry_flags[i] |= flags::MISSED;
                    self.ledger.deadline_miss(i);
                    if s.consecutive_misses >= HUNG_AFTER_MISSES {
                        s.health = Health::Hung;
                        self.fault(
                            k,
                            i,
                            EventKind::AgentHung,
                            &format!("missed {HUNG_AFTER_MISSES} deadlines in a row"),
                        );
                    }
                } else {
                    self.slots[i].health = Health::Hung;
                    let ms = self.o.agent_timeout.as_millis();
                    self.fault(k, i, EventKind::AgentHung, &format!("sent no command for tick {k} within {ms} ms"));
                }
            }
            // Controls: the new command, the last one, or the fallback.
            for i in 0..n {
                let s = &mut self.slots[i];
                if let Some(c) = got[i].or(if s.health == Health::Ok { late[i] } else { None }) {
                    let u = c.u();
                    if let Some(detail) = scenario.runaway(&u) {
                        controls[i] = u;
                        self.stop_runaway(&truth, &controls, &nominal, &mut entry_flags, (k, t), i, &detail);
                        stop = Stop::Runaway;
                        break 'ticks;
                    }
                    s.applied_tick = Some(c.tick);
                    s.consecutive_misses = 0;
                    if s.health != Health::Ok {
                        s.health = Health::Ok;
                    }
                    s.u = u;
                    s.u_nominal = c.u_nominal.into();
                    s.barrier = c.barrier;
                    s.active = c.active;
                } else if s.health != Health::Ok {
                    entry_flags[i] |= flags::FAULT;
                    if s.health == Health::Dead {
                        entry_flags[i] |= flags::DEAD;
                    }
                    match fallback::action(scenario, &truth, i, self.o.safety) {
                        fallback::Action::Apply(a) => {
                            (s.u, s.u_nominal) = (a.u, a.u_nominal);
                            (s.barrier, s.active) = a.barrier.unwrap_or((s.barrier, s.active));
                        }
                        fallback::Action::Hold => {}
                        fallback::Action::StopRun => stop = Stop::Fallback,
                        fallback::Action::Runaway(detail) => {
                            self.stop_runaway(&truth, &controls, &nominal, &mut entry_flags, (k, t), i, &detail);
                            stop = Stop::Runaway;
                            break 'ticks;
                        }
                    }
                }
                if !self.o.safety {
                    entry_flags[i] |= flags::NO_SAFETY;
                }
                controls[i] = s.u;
                nominal[i] = s.u_nominal;
            }
            let frame = truth.frame((k, t), &controls, &nominal, None);
            let record = self.verifier.observe(&frame);
            if let Some(r) = recorder.as_mut() {
                r.write_tick(&frame, record)?;
            }
            self.publish_truth(&truth, &controls, &nominal, &entry_flags, k, t, TruthKind::Tick, last_in - published);
            progress.set(k, || format!("{} misses", self.ledger.deadline_misses()));
            if stop == Stop::Fallback || k == ticks {
                break;
            }
            if self.o.restart_dead {
                self.restart_dead(k);
            }
            truth.step(scenario, &controls);
            self.timing.run.integration.record(Nanos::between(integrate_start, now_ns()));
            if let Some(i) = truth.first_non_finite() {
                let at = (k + 1, truth.time(scenario));
                self.stop_runaway(&truth, &controls, &nominal, &mut entry_flags, at, i, RUNAWAY_STATE);
                stop = Stop::Runaway;
                break;
            }
        }
        progress.finish();
        self.timing.run.skipped_periods = schedule.skipped;
        // The end marker: monitors finish on it.
        let t = truth.time(scenario);
        self.publish_truth(&truth, &controls, &nominal, &entry_flags, last_tick, t, TruthKind::End, 0);
        if let Some(r) = recorder.as_mut() {
            r.finish().context("finishing the recording")?;
        }
        if stop == Stop::Interrupted {
            let sig = signals::requested().map_or_else(|| "interrupted".to_owned(), signals::name);
            eprintln!("world: {sig} at tick {last_tick}; stopping every process of run {}", self.o.run);
        }
        let mut summary = self.ledger.merged(self.verifier.summary(start.elapsed().as_secs_f64()));
        summary.round_trip_us = Some(self.timing.run.round_trip.percentiles());
        let outcome = match Outcome::of(&summary) {
            Outcome::Clean if stop == Stop::Interrupted => Outcome::Degraded,
            outcome => outcome,
        };
        if stop == Stop::Interrupted {
            summary.verdict = "interrupted".into();
        }
        Ok((outcome, summary, std::mem::take(&mut self.timing)))
    }

    /// Marks pending agents whose process has exited as dead.
    fn check_deaths(&mut self, k: u64, pending: &mut Vec<usize>) {
        let mut died = Vec::new();
        pending.retain(|&i| match self.children.exited(i) {
            Some(status) => {
                died.push((i, status));
                false
            }
            None => true,
        });
        for (i, status) in died {
            self.slots[i].health = Health::Dead;
            self.fault(k, i, EventKind::AgentDead, &format!("died ({status})"));
        }
    }

    /// Respawns dead agents. In lockstep the world waits (up to the connect
    /// timeout) for the new process's hello, so it rejoins at the next tick
    /// however slow its start; in real time it rejoins when it answers.
    fn restart_dead(&mut self, k: u64) {
        for i in 0..self.n {
            if self.slots[i].health == Health::Dead && self.children.pid(i).is_none() {
                match self.children.spawn_agent(i) {
                    Ok(()) => {
                        self.slots[i].health = Health::Hung;
                        self.slots[i].consecutive_misses = 0;
                        let pid = self.children.pid(i);
                        self.report(
                            k,
                            i,
                            EventKind::AgentRestarted,
                            format!("agent {i} restarted (pid {pid:?}); it rejoins when it answers"),
                        );
                        if self.o.mode == Mode::Lockstep && self.await_hello(k, i) {
                            self.slots[i].health = Health::Ok;
                            let detail = format!("agent {i} (restarted) connected; it rejoins at tick {}", k + 1);
                            self.report(k, i, EventKind::AgentRecovered, detail);
                        }
                    }
                    Err(e) => eprintln!("world: tick {k}: restarting agent {i} failed: {e}"),
                }
            }
        }
    }

    /// Blocks on agent i's command event until its hello arrives, its
    /// process exits, or the connect timeout passes.
    fn await_hello(&mut self, k: u64, i: usize) -> bool {
        let start = Instant::now();
        while start.elapsed() < self.o.connect_timeout && signals::requested().is_none() {
            // The new process reads the static data from history, which is
            // delivered on the world's next connection update.
            let _ = self.ports.info.update_connections();
            let a = &self.ports.agents[i];
            let _ = a.done.timed_wait(|_| {}, POLL);
            let credential = self.children.credential(i);
            while let Some(s) = self.gate.receive(i, k, &a.command, credential, &mut self.ledger) {
                if s.status == CommandStatus::Hello as u32 && s.hash == self.hash {
                    return true;
                }
            }
            if self.children.exited(i).is_some() {
                return false;
            }
        }
        false
    }

    /// Ends the run on agent i's runaway at (tick, t): records it and
    /// publishes that tick's truth flagged [`flags::RUNAWAY`] so monitors
    /// see it (its control is not applied).
    #[allow(clippy::too_many_arguments)]
    fn stop_runaway(
        &mut self,
        truth: &Truth,
        controls: &[Vec3],
        nominal: &[Vec3],
        entry_flags: &mut [u32],
        (tick, t): (u64, f64),
        i: usize,
        detail: &str,
    ) {
        self.verifier.runaway(tick, i, detail.to_owned());
        entry_flags[i] |= flags::RUNAWAY;
        self.publish_truth(truth, controls, nominal, entry_flags, tick, t, TruthKind::Tick, 0);
    }

    #[allow(clippy::too_many_arguments)]
    fn publish_truth(
        &self,
        truth: &Truth,
        controls: &[Vec3],
        nominal: &[Vec3],
        entry_flags: &[u32],
        k: u64,
        t: f64,
        kind: TruthKind,
        round_trip_ns: u64,
    ) {
        let agents = truth.agents();
        let obstacles = truth.obstacles();
        let Ok(sample) = self.ports.truth.loan_slice_uninit(agents.len() + obstacles.len()) else {
            return;
        };
        let mut sample = sample.write_from_fn(|j| {
            if j < agents.len() {
                let s = &self.slots[j];
                TruthEntry {
                    body: agents[j].into(),
                    u: controls[j].into(),
                    u_nominal: nominal[j].into(),
                    barrier: s.barrier,
                    flags: entry_flags[j],
                    misses: s.misses,
                    active: s.active,
                    reserved: 0,
                }
            } else {
                TruthEntry { body: obstacles[j - agents.len()].into(), ..TruthEntry::default() }
            }
        });
        *sample.user_header_mut() = TruthHeader {
            tick: k,
            t,
            hash: self.hash,
            sent_ns: now_ns(),
            round_trip_ns,
            kind: kind as u32,
            n_agents: agents.len() as u32,
            n_obstacles: obstacles.len() as u32,
            has_leader: u32::from(truth.leader.is_some()),
            leader: truth.leader.map(Into::into).unwrap_or_default(),
        };
        let _ = sample.send();
        let _ = self.ports.truth_wake.notify();
    }

    /// The raw floor: the same fan-out with `Echo` samples (agents answer at
    /// once, no control, no integration), at the run's rate.
    fn floor(
        &mut self,
        wait: &mut impl FnMut(Duration, &mut Vec<usize>, &mut bool, &mut bool),
        woken: &mut Vec<usize>,
        timer_fired: &mut bool,
        interrupted: &mut bool,
        timer: &DeadlineTimer,
    ) -> anyhow::Result<Stages> {
        let mut st = Stages::new(Nanos(self.period_ns));
        let n = self.n;
        let realtime = self.o.mode == Mode::Realtime;
        let mut schedule = Schedule::new(self.period_ns);
        let own = safeswarm_control::AgentState::default();
        for k in 0..self.o.floor_ticks {
            let mut scheduled = 0;
            if realtime {
                let (start, late) = schedule.wait(k);
                scheduled = start;
                st.record_tick_start(start + late, late);
            }
            let published = now_ns();
            for (i, a) in self.ports.agents.iter().enumerate() {
                let mut s = Sensing::new(k, self.hash, own, &[], None);
                s.kind = SensingKind::Echo as u32;
                s.sent_ns = now_ns();
                let _ = a.sensing.send_copy(self.children.sealed(i, s));
                let _ = a.wake.notify();
            }
            let deadline = if realtime { scheduled + self.period_ns } else { u64::MAX };
            if realtime {
                timer.arm(deadline)?;
            }
            *timer_fired = false;
            let mut pending: Vec<usize> = (0..n).collect();
            let mut last_in = published;
            let wait_start = Instant::now();
            while !pending.is_empty() {
                wait(POLL, woken, timer_fired, interrupted);
                if *interrupted {
                    anyhow::bail!("interrupted during the floor measurement");
                }
                for &i in woken.iter() {
                    let _ = self.ports.agents[i].done.try_wait(|_| {});
                }
                pending.retain(|&i| {
                    let mut done = false;
                    let (sub, credential) = (&self.ports.agents[i].command, self.children.credential(i));
                    while let Some(s) = self.gate.receive(i, k, sub, credential, &mut self.ledger) {
                        if s.tick == k && s.status == CommandStatus::Echo as u32 {
                            let arrived = now_ns();
                            last_in = last_in.max(arrived);
                            st.record_agent_stages(&s, published, Some(arrived));
                            done = true;
                        }
                    }
                    !done
                });
                if (realtime && (*timer_fired || now_ns() >= deadline)) || wait_start.elapsed() > self.o.agent_timeout {
                    break;
                }
            }
            if !pending.is_empty() {
                self.timing.floor_misses += 1;
                last_in = now_ns();
            }
            st.round_trip.record(Nanos::between(published, last_in));
            if realtime {
                st.record_tick_misses(pending.len());
            }
        }
        // Let late echoes drain so the run starts clean.
        std::thread::sleep(Duration::from_millis(20));
        for (i, a) in self.ports.agents.iter().enumerate() {
            let credential = self.children.credential(i);
            while self.gate.receive(i, 0, &a.command, credential, &mut self.ledger).is_some() {}
            let _ = a.done.try_wait(|_| {});
        }
        st.skipped_periods = schedule.skipped;
        Ok(st)
    }
}
