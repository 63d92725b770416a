//! One tick's commands: wait for them, classify each, step the links, and
//! apply the command, the agent's last one, or its fallback.

use std::time::{Duration, Instant};

use safeswarm_control::Vec3;
use safeswarm_os::clock::{Nanos, now_ns};
use safeswarm_os::signals;
use safeswarm_verify::Ledger;
use safeswarm_wire::messages::{Command, Mode, RUNAWAY_CONTROL_ERROR, flags};
use safeswarm_wire::services::COMMAND_BUFFER;

use super::{PUBLISHED_RING, Remote};
use crate::drive::{Collected, Controls, Tick};
use crate::fallback;
use crate::runtime::agent_link::{AgentLink, Expect, Health, LinkEvent, Verdict, classify};
use crate::runtime::connect::POLL;
use crate::runtime::error::RunError;

/// Ticks between two looks at the service of an agent whose commands come
/// in its slot of the wake segment (docs/runtime.md §18, "The service is
/// still read"): one fewer than the service's queue holds (16,
/// [`COMMAND_BUFFER`]), so one message a tick from another source is never
/// overwritten before it is counted (a look falls anywhere in its tick:
/// up to sixteen such messages come between two looks fifteen ticks
/// apart). At N = 256 looking every tick was an eighth of the world's tick
/// thread, every third tick a quarter of it at 500 Hz (docs/performance.md
/// §8).
const SERVICE_LOOK_TICKS: u64 = COMMAND_BUFFER as u64 - 1;

/// What reading one pending agent's commands found.
enum Read {
    /// This tick's command came.
    Got,
    /// Its control failed (a runaway).
    Failed,
    /// Still waited for; `non_finite`: it sent a non-finite command.
    Waiting { non_finite: bool },
}

impl Remote<'_> {
    /// Tick k's controls into `controls`.
    pub(super) fn collect_commands(
        &mut self,
        tick: Tick<'_>,
        ledger: &mut Ledger,
        controls: &mut Controls,
    ) -> Result<Collected, RunError> {
        self.start_wake();
        let deadline = if self.realtime() { self.clock.scheduled + self.period_ns } else { u64::MAX };
        if self.realtime() {
            self.timer.arm(deadline).map_err(RunError::Timer)?;
        }
        self.pending.clear();
        self.pending.extend((0..self.links.len()).filter(|&i| self.links[i].health() == Health::Ok));
        self.clock.last_in = self.clock.published;
        self.clock.last_local_in = self.clock.published;
        if let Some(stop) = self.wait_commands(tick.k, deadline, ledger, controls) {
            return Ok(stop);
        }
        if !self.pending.is_empty() {
            self.check_deaths(tick.k, ledger);
        }
        self.rejoin_faulty(tick.k, ledger);
        // A tick with missing commands took at least until the world gave up.
        if !self.pending.is_empty() {
            self.clock.last_in = now_ns();
        }
        self.timing.run.round_trip.record(Nanos::between(self.clock.published, self.clock.last_in));
        self.record_local_round_trip();
        if self.realtime() {
            self.timing.run.record_tick_misses(self.pending.len());
        }
        self.clock.integrate_start = now_ns();
        self.missed(tick.k, ledger);
        Ok(self.resolve(tick, controls, ledger))
    }

    /// Waits until every pending command came, the deadline passed (real
    /// time) or the agent timeout (lockstep); `Some` ends the run.
    fn wait_commands(
        &mut self,
        k: u64,
        deadline: u64,
        ledger: &mut Ledger,
        controls: &mut Controls,
    ) -> Option<Collected> {
        // Checked every tick, not only when a wait is cut short: with no
        // agent left to wait for (all hung or dead) nothing else would see
        // the signal, and the schedule's sleeps return at once once one is
        // recorded, so the run would race to its end.
        if signals::requested().is_some() {
            return Some(Collected::Interrupted);
        }
        let (realtime, wait_start) = (self.realtime(), Instant::now());
        let (faulty_until, nudge_at) = self.half_period(deadline);
        while !self.pending.is_empty() || (realtime && now_ns() < faulty_until && self.faulty_unanswered()) {
            // This wait ends at the nudge, not at the deadline.
            let nudging = !self.pending.is_empty() && self.nudge_due() && nudge_at < deadline;
            let (limit, timeout) = self.next_wait(faulty_until, if nudging { nudge_at } else { deadline });
            let wake = self.wait_once(limit, timeout);
            if wake.interrupted {
                return Some(Collected::Interrupted);
            }
            if self.pending.is_empty() {
                self.read_faulty(k, ledger);
                continue;
            }
            if let Some(agent) = self.read_pending(k, ledger) {
                controls.u[agent] = Vec3::repeat(f64::NAN);
                return Some(Collected::Runaway { agent, detail: RUNAWAY_CONTROL_ERROR.into() });
            }
            let (now, timed_out) = (now_ns(), wake.agents.is_empty() && !wake.replies);
            if !self.pending.is_empty() && self.nudge_due() && (now >= nudge_at || (!realtime && timed_out)) {
                self.nudge_sleepers();
            }
            // The futex wait's `timer` is against the limit it was given:
            // a wait that ended at the nudge is not the deadline.
            let over = if realtime {
                (wake.timer && !nudging) || now >= deadline
            } else {
                wait_start.elapsed() >= self.o.agent_timeout
            };
            if over {
                break;
            }
            // Woken by nothing (a time-out, not the nudge's half period):
            // look for dead agents. Not when replies came: at N = 64 that
            // was a wait4 per pending agent each time a few more replies
            // were in, a fifth of the world's time.
            if timed_out && !nudging {
                self.check_deaths(k, ledger);
            }
        }
        None
    }

    /// Half a period after the samples went out (at the deadline at the
    /// latest) [ns]: until then the world waits for faulty agents' answers,
    /// and then it nudges the agents still asleep (the futex path; `u64::MAX`
    /// in lockstep, which nudges after a wait that timed out). A hung agent
    /// rejoins when it answers the current tick; over a bridge its answer
    /// comes after the local agents' (every healthy agent answered, the wait
    /// would end before it could); the other half of the period leaves the
    /// tick's integration on schedule. A wave whose waker stopped first is
    /// still asleep then.
    fn half_period(&self, deadline: u64) -> (u64, u64) {
        let faulty_until = self.clock.published.saturating_add(self.period_ns / 2).min(deadline);
        (faulty_until, if self.realtime() { faulty_until } else { u64::MAX })
    }

    /// The next wait's limit [ns] and time-out: half a period after the
    /// samples (`faulty_until`) when only faulty agents' answers are awaited,
    /// else `limit` (the deadline, or the nudge before it).
    fn next_wait(&self, faulty_until: u64, limit: u64) -> (u64, Duration) {
        if self.pending.is_empty() {
            (faulty_until, faulty_wait(faulty_until))
        } else {
            (limit, if self.realtime() { POLL } else { POLL.min(self.o.agent_timeout) })
        }
    }

    /// Reads every pending agent's commands (cheap, shared memory, and
    /// immune to a lost wake-up); returns an agent whose control failed.
    fn read_pending(&mut self, k: u64, ledger: &mut Ledger) -> Option<usize> {
        let pending = std::mem::take(&mut self.pending);
        let mut invalid = Vec::new();
        for &i in &pending {
            match self.read_agent(i, k, ledger) {
                Read::Got => {}
                Read::Failed => {
                    self.pending = pending;
                    return Some(i);
                }
                Read::Waiting { non_finite } => {
                    if non_finite {
                        invalid.push(i);
                    } else {
                        self.pending.push(i);
                    }
                }
            }
        }
        for i in invalid {
            self.on(k, i, LinkEvent::NonFinite, ledger);
        }
        None
    }

    /// Reads agent i's commands until this tick's comes: first its slot of
    /// the wake segment (futex path), then its service.
    fn read_agent(&mut self, i: usize, k: u64, ledger: &mut Ledger) -> Read {
        let mut non_finite = false;
        if let Some(c) = self.slot_command(i, k, ledger)
            && let Some(r) = self.take_command(i, k, c, ledger, &mut non_finite)
        {
            // What came over the service meanwhile (answers, forged or
            // stale commands) is still read and counted, as on the events
            // path: every SERVICE_LOOK_TICKS ticks, and when the run ends
            // ([`Remote::count_leftovers`]).
            if Self::service_due(i, k) {
                while let Some(c) = self.wire.receive(i, k, ledger) {
                    let _ = self.take_command(i, k, c, ledger, &mut non_finite);
                }
            }
            return r;
        }
        // An agent that answers in its slot of a segment in use answers
        // nowhere else (one that leaves marks the segment closed, and the
        // world leaves it too): its service is looked at when due.
        if self.slot_only(i) && !Self::service_due(i, k) {
            return Read::Waiting { non_finite };
        }
        while let Some(c) = self.wire.receive(i, k, ledger) {
            if let Some(r) = self.take_command(i, k, c, ledger, &mut non_finite) {
                return r;
            }
        }
        Read::Waiting { non_finite }
    }

    /// Whether the world looks at agent i's service at tick k after its
    /// command came in its slot: every [`SERVICE_LOOK_TICKS`]-th tick, the
    /// agents' turns spread over the ticks.
    fn service_due(i: usize, k: u64) -> bool {
        (k + i as u64).is_multiple_of(SERVICE_LOOK_TICKS)
    }

    /// The run ended after tick k (however it ended): what is still on
    /// every agent's service, whatever its health (a dead agent's queue
    /// too), is read and counted, forged (`rejected_messages`) or too
    /// late (`stale_commands`), so a look skipped in the last ticks loses
    /// nothing.
    pub(super) fn count_leftovers(&mut self, k: u64, ledger: &mut Ledger) {
        let expect = Expect { tick: k, hash: self.wire.hash, applied: None, mode: self.o.mode, healthy: false };
        for i in 0..self.links.len() {
            while let Some(c) = self.wire.receive(i, k, ledger) {
                match classify(&c, &expect) {
                    Verdict::Rejected | Verdict::NonFinite => ledger.rejected(),
                    Verdict::OnTime | Verdict::Late | Verdict::Stale => ledger.stale(),
                    Verdict::ControlFailed | Verdict::Ignored => {}
                }
            }
        }
    }

    /// What agent i's authentic command `c` does at tick k: this tick's
    /// (or a failed control) ends the read; a rejected, late or stale one
    /// is counted and the read goes on.
    fn take_command(
        &mut self,
        i: usize,
        k: u64,
        c: Command,
        ledger: &mut Ledger,
        non_finite: &mut bool,
    ) -> Option<Read> {
        {
            let expect = Expect {
                tick: k,
                hash: self.wire.hash,
                applied: self.links[i].applied_tick(),
                mode: self.o.mode,
                healthy: true,
            };
            match classify(&c, &expect) {
                Verdict::OnTime => {
                    let arrived = now_ns();
                    self.clock.last_in = self.clock.last_in.max(arrived);
                    if !self.is_remote(i) {
                        self.clock.last_local_in = self.clock.last_local_in.max(arrived);
                    }
                    self.timing.run.record_agent_stages(&c, self.clock.published, Some(arrived));
                    self.got[i] = Some(c);
                    return Some(Read::Got);
                }
                Verdict::ControlFailed => return Some(Read::Failed),
                v @ (Verdict::NonFinite | Verdict::Rejected) => {
                    *non_finite |= v == Verdict::NonFinite;
                    ledger.rejected();
                    self.flags[i] |= flags::REJECTED;
                }
                Verdict::Late => {
                    ledger.stale();
                    self.keep_late(i, k, c);
                }
                Verdict::Stale => ledger.stale(),
                Verdict::Ignored => {}
            }
        }
        None
    }

    /// Agent i runs on another host (`--remote`).
    fn is_remote(&self, i: usize) -> bool {
        self.o.remote.as_ref().is_some_and(|r| r.ids.contains(&i))
    }

    /// With `--remote`: the round trip of this host's agents alone (a local
    /// agent still pending took until the world gave up).
    fn record_local_round_trip(&mut self) {
        let local_late = self.pending.iter().any(|&i| !self.is_remote(i));
        let end = if local_late { self.clock.last_in } else { self.clock.last_local_in };
        if let Some(l) = self.timing.local_round_trip.as_mut() {
            l.record(Nanos::between(self.clock.published, end));
        }
    }

    /// A late command becomes agent i's last one if it is the newest.
    fn keep_late(&mut self, i: usize, k: u64, c: Command) {
        if self.late[i].is_some_and(|l| l.tick >= c.tick) {
            return;
        }
        if k - c.tick < PUBLISHED_RING as u64 {
            let sense_sent = self.published_at[(c.tick % PUBLISHED_RING as u64) as usize];
            self.timing.run.record_agent_stages(&c, sense_sent, None);
        }
        self.late[i] = Some(c);
    }

    /// Pending agents whose process exited are dead. Looked at one by one
    /// only when some child has exited (one system call otherwise; every
    /// time while another child of the world, a monitor or a bridge it
    /// started, has exited and is not reaped yet: as before).
    fn check_deaths(&mut self, k: u64, ledger: &mut Ledger) {
        if !self.wire.children.any_exited() {
            return;
        }
        let mut died = Vec::new();
        let children = &mut *self.wire.children;
        self.pending.retain(|&i| match children.exited(i) {
            Some(status) => {
                died.push((i, status));
                false
            }
            None => true,
        });
        for (i, status) in died {
            self.expect_fewer_replies(i);
            self.on(k, i, LinkEvent::Exited { status: Some(status.to_string()) }, ledger);
        }
    }

    /// A hung or lying agent rejoins when it answers the current tick with
    /// a valid command; it is not waited for. One that exited is dead.
    fn rejoin_faulty(&mut self, k: u64, ledger: &mut Ledger) {
        self.read_faulty(k, ledger);
        // Asked once a tick, and only when a faulty agent stayed silent: a
        // tick with none makes no system call here.
        let mut any_exited = None;
        for i in 0..self.links.len() {
            if !is_faulty(self.links[i].health()) {
                continue;
            }
            if self.got[i].is_some() {
                self.report(k, i, &AgentLink::recovered(), ledger);
            } else if *any_exited.get_or_insert_with(|| self.wire.children.any_exited())
                && self.wire.children.exited(i).is_some()
            {
                self.on(k, i, LinkEvent::Exited { status: None }, ledger);
            }
        }
    }

    /// Reads the commands of the hung or lying agents not yet answered:
    /// one for the current tick is kept (it rejoins), others are counted.
    fn read_faulty(&mut self, k: u64, ledger: &mut Ledger) {
        for i in 0..self.links.len() {
            if !is_faulty(self.links[i].health()) || self.got[i].is_some() {
                continue;
            }
            let expect = Expect { tick: k, hash: self.wire.hash, applied: None, mode: self.o.mode, healthy: false };
            if let Some(c) = self.slot_command(i, k, ledger) {
                self.faulty_answer(i, &c, &expect, ledger);
            }
            while let Some(c) = self.wire.receive(i, k, ledger) {
                self.faulty_answer(i, &c, &expect, ledger);
            }
        }
    }

    /// A faulty agent's command `c`: one for the current tick is kept.
    fn faulty_answer(&mut self, i: usize, c: &Command, expect: &Expect, ledger: &mut Ledger) {
        match classify(c, expect) {
            Verdict::OnTime => self.got[i] = Some(*c),
            Verdict::Stale => ledger.stale(),
            Verdict::Rejected => ledger.rejected(),
            _ => {}
        }
    }

    /// Whether a hung or lying agent has not answered the current tick.
    fn faulty_unanswered(&self) -> bool {
        (0..self.links.len()).any(|i| is_faulty(self.links[i].health()) && self.got[i].is_none())
    }

    /// The agents still pending missed the tick: counted (real time), hung
    /// after too many misses in a row, or at once in lockstep.
    fn missed(&mut self, k: u64, ledger: &mut Ledger) {
        let pending = std::mem::take(&mut self.pending);
        for &i in &pending {
            let event = match self.o.mode {
                Mode::Realtime => {
                    self.flags[i] |= flags::MISSED;
                    ledger.deadline_miss(i);
                    LinkEvent::Missed { tick: k, late_answer: self.late[i].is_some() }
                }
                Mode::Lockstep => LinkEvent::TimedOut { tick: k, ms: self.o.agent_timeout.as_millis() },
            };
            self.on(k, i, event, ledger);
        }
        self.pending = pending;
    }

    /// Every agent's control: its new command, its last one, or the fallback;
    /// in sampled mode a healthy agent's command not computed on this tick's
    /// sample only if it passes the held-command stage ([`Remote::stage_held`]).
    fn resolve(&mut self, tick: Tick<'_>, controls: &mut Controls, ledger: &mut Ledger) -> Collected {
        let mut last = false;
        for i in 0..self.links.len() {
            let healthy = self.links[i].health() == Health::Ok;
            if let Some(c) = self.got[i].or(if healthy { self.late[i] } else { None }) {
                let u = c.u();
                // In the guarded mode an oversize command is the actuator
                // stage's to replace (docs/design.md §21), not a reason to
                // end everyone's run; with --no-safety it still is one.
                let staged = self.o.safety && crate::guard_stage::applies(self.scenario);
                if let Some(detail) = self.scenario.runaway(&u).filter(|_| !staged) {
                    controls.u[i] = u;
                    return Collected::Runaway { agent: i, detail };
                }
                self.links[i].apply(&c);
            } else if !healthy {
                match self.fall_back(tick, i) {
                    Ok(stop) => last |= stop,
                    Err(detail) => return Collected::Runaway { agent: i, detail },
                }
            }
            if !self.o.safety {
                self.flags[i] |= flags::NO_SAFETY;
            }
            controls.u[i] = self.links[i].applied.u;
            controls.nominal[i] = self.links[i].applied.u_nominal;
            if healthy
                && self.links[i].applied_tick() != Some(tick.k)
                && let Err(detail) = self.stage_held(tick, i, controls, ledger)
            {
                return Collected::Runaway { agent: i, detail };
            }
        }
        if last { Collected::Last } else { Collected::Go }
    }

    /// Sampled mode (not with `--no-safety`): healthy agent i's command in
    /// force was computed on an earlier tick's sample (late, or held while
    /// its next ones are late); it is applied this tick only if it meets
    /// (S1) on the truth, else the rule's own control from the truth is,
    /// and counted (`guard_overrides`; docs/design.md §20, (S16)). `Err`:
    /// that control ran away.
    fn stage_held(
        &mut self,
        tick: Tick<'_>,
        i: usize,
        controls: &mut Controls,
        ledger: &mut Ledger,
    ) -> Result<(), String> {
        if !self.o.safety || !crate::sampled_stage::applies(self.scenario) {
            return Ok(());
        }
        crate::sampled_stage::apply(self.scenario, tick.truth, i, controls, ledger, &mut self.held_scratch)
    }

    /// Applies faulty agent i's fallback; `Ok(true)`: it ends the run after
    /// this tick; `Err`: it ran away.
    fn fall_back(&mut self, tick: Tick<'_>, i: usize) -> Result<bool, String> {
        self.flags[i] |= flags::FAULT;
        if self.links[i].health() == Health::Dead {
            self.flags[i] |= flags::DEAD;
        }
        let applied = &mut self.links[i].applied;
        match fallback::action(self.scenario, tick.truth, i, self.o.safety) {
            fallback::Action::Apply(a) => {
                (applied.u, applied.u_nominal) = (a.u, a.u_nominal);
                (applied.barrier, applied.active) = a.barrier.unwrap_or((applied.barrier, applied.active));
                Ok(false)
            }
            fallback::Action::Hold => Ok(false),
            fallback::Action::StopRun => Ok(true),
            fallback::Action::Runaway(detail) => Err(detail),
        }
    }
}

/// A hung or lying agent: alive, its commands not applied until it answers.
pub(super) fn is_faulty(h: Health) -> bool {
    matches!(h, Health::Hung | Health::Invalid)
}

/// The wait for faulty agents' answers alone, up to `until` [ns]: in whole
/// milliseconds (a WaitSet's unit; rounded up, so no wait returns at once),
/// at most [`POLL`].
fn faulty_wait(until: u64) -> Duration {
    Duration::from_millis(until.saturating_sub(now_ns()).div_ceil(1_000_000).max(1)).min(POLL)
}
