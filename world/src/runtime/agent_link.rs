//! One agent as the world's tick loop sees it: an [`AgentLink`] state
//! machine (its health and its last applied command), and the pure rule
//! [`classify`] for what to do with a command that arrived.
//!
//! Lifecycle of a link, in call order:
//! 1. `new`: not greeted; nothing is sent to it before its hello;
//! 2. [`LinkEvent::Hello`]: greeted, healthy;
//! 3. each tick one of [`LinkEvent::Applied`] (on time, or a late command
//!    taken in real time), [`LinkEvent::Missed`] (real time: a deadline
//!    passed), [`LinkEvent::TimedOut`] (lockstep), [`LinkEvent::NonFinite`],
//!    [`LinkEvent::Exited`];
//! 4. after a death, [`LinkEvent::Restarted`] then [`LinkEvent::Rejoined`]
//!    (lockstep: its hello came) or [`LinkEvent::Applied`] (it answered).
//!
//! Every change of health returns the [`Fault`] the world logs and lists in
//! the summary; nothing else sets the health.

use safeswarm_control::Vec3;
use safeswarm_verify::EventKind;
use safeswarm_wire::messages::{Command, CommandStatus, Mode};

use super::HUNG_AFTER_MISSES;

/// Health of one agent as the world sees it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Health {
    /// Its commands are applied.
    Ok,
    /// Silent (lockstep timeout, 200 real-time misses in a row) or restarted
    /// and not answering yet: under its fallback, not waited for.
    Hung,
    /// Its process exited: under its fallback, no sensing sent.
    Dead,
    /// It sent a non-finite command: under its fallback, not waited for.
    Invalid,
}

/// What happened to an agent's link.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum LinkEvent {
    /// Its hello with the run's hash arrived.
    Hello,
    /// A command for `tick` is applied from now on.
    Applied {
        /// The command's tick.
        tick: u64,
    },
    /// Real time: tick `tick` passed without its command; `late_answer`:
    /// an older command arrived meanwhile (a slow agent, not a silent one).
    Missed {
        /// The tick missed.
        tick: u64,
        /// A late command arrived during the tick.
        late_answer: bool,
    },
    /// Lockstep: no command for `tick` within `ms` milliseconds.
    TimedOut {
        /// The tick.
        tick: u64,
        /// The timeout [ms].
        ms: u128,
    },
    /// It sent a non-finite command.
    NonFinite,
    /// Its process exited (`status` as the OS says, if reaped here).
    Exited {
        /// The exit status text.
        status: Option<String>,
    },
    /// A new process was started for it (`pid`).
    Restarted {
        /// The new process.
        pid: Option<u32>,
    },
    /// Lockstep: the restarted process said hello; it rejoins at `at`.
    Rejoined {
        /// The tick it rejoins at.
        at: u64,
    },
}

/// A change of an agent's standing the world reports.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Fault {
    /// What kind of event it is.
    pub kind: EventKind,
    /// What the agent did ("missed 200 deadlines in a row").
    pub what: String,
}

impl Fault {
    fn new(kind: EventKind, what: impl Into<String>) -> Self {
        Self { kind, what: what.into() }
    }

    /// Whether it puts the agent under its fallback.
    #[must_use]
    pub fn is_fault(&self) -> bool {
        matches!(self.kind, EventKind::AgentDead | EventKind::AgentHung | EventKind::AgentInvalid)
    }

    /// The log line of agent i's event: a fault says what the world does
    /// (`action`, the fallback's description).
    #[must_use]
    pub fn detail(&self, i: usize, action: &str) -> String {
        if self.is_fault() { format!("agent {i} {}; {action}", self.what) } else { format!("agent {i} {}", self.what) }
    }
}

/// The last command applied for an agent, as published in the truth.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Applied {
    /// u_i.
    pub u: Vec3,
    /// û_i.
    pub u_nominal: Vec3,
    /// B_i (20).
    pub barrier: f64,
    /// Active factors of B_i.
    pub active: u32,
}

/// One agent's link.
#[derive(Debug, Clone)]
pub struct AgentLink {
    /// The control applied now.
    pub applied: Applied,
    health: Health,
    greeted: bool,
    /// Deadline misses over the run (real time).
    misses: u32,
    consecutive_misses: u32,
    /// Tick of the command applied now: a late command is taken only if newer.
    applied_tick: Option<u64>,
}

impl Default for AgentLink {
    fn default() -> Self {
        Self {
            applied: Applied { u: Vec3::zeros(), u_nominal: Vec3::zeros(), barrier: 0.0, active: 0 },
            health: Health::Ok,
            greeted: false,
            misses: 0,
            consecutive_misses: 0,
            applied_tick: None,
        }
    }
}

impl AgentLink {
    /// Its health.
    #[must_use]
    pub fn health(&self) -> Health {
        self.health
    }

    /// Whether its hello came.
    #[must_use]
    pub fn greeted(&self) -> bool {
        self.greeted
    }

    /// Deadline misses so far.
    #[must_use]
    pub fn misses(&self) -> u32 {
        self.misses
    }

    /// Tick of the command applied now.
    #[must_use]
    pub fn applied_tick(&self) -> Option<u64> {
        self.applied_tick
    }

    /// Applies `c` (its tick and terms) from now on.
    pub fn apply(&mut self, c: &Command) -> Option<Fault> {
        self.applied = Applied { u: c.u(), u_nominal: c.u_nominal.into(), barrier: c.barrier, active: c.active };
        self.on(LinkEvent::Applied { tick: c.tick })
    }

    /// Steps the state machine; returns the fault to report, if any.
    pub fn on(&mut self, event: LinkEvent) -> Option<Fault> {
        match event {
            LinkEvent::Hello => {
                self.greeted = true;
                None
            }
            LinkEvent::Applied { tick } => {
                self.applied_tick = Some(tick);
                self.consecutive_misses = 0;
                self.health = Health::Ok;
                None
            }
            LinkEvent::Missed { late_answer, .. } => self.missed(late_answer),
            LinkEvent::TimedOut { tick, ms } => {
                self.health = Health::Hung;
                Some(Fault::new(EventKind::AgentHung, format!("sent no command for tick {tick} within {ms} ms")))
            }
            LinkEvent::NonFinite => (self.health == Health::Ok).then(|| {
                self.health = Health::Invalid;
                Fault::new(EventKind::AgentInvalid, "sent a non-finite command")
            }),
            LinkEvent::Exited { status } => {
                self.health = Health::Dead;
                Some(Fault::new(EventKind::AgentDead, status.map_or_else(|| "died".into(), |s| format!("died ({s})"))))
            }
            LinkEvent::Restarted { pid } => {
                self.health = Health::Hung;
                self.consecutive_misses = 0;
                let pid = pid.map_or_else(|| "pid unknown".into(), |p| format!("pid {p}"));
                Some(Fault::new(EventKind::AgentRestarted, format!("restarted ({pid}); it rejoins when it answers")))
            }
            LinkEvent::Rejoined { at } => {
                self.health = Health::Ok;
                Some(Fault::new(EventKind::AgentRecovered, format!("(restarted) connected; it rejoins at tick {at}")))
            }
        }
    }

    /// A real-time deadline passed without this tick's command.
    fn missed(&mut self, late_answer: bool) -> Option<Fault> {
        self.misses += 1;
        // A late answer is a miss, not silence.
        self.consecutive_misses = if late_answer { 0 } else { self.consecutive_misses + 1 };
        (self.consecutive_misses >= HUNG_AFTER_MISSES).then(|| {
            self.health = Health::Hung;
            Fault::new(EventKind::AgentHung, format!("missed {HUNG_AFTER_MISSES} deadlines in a row"))
        })
    }

    /// The recovery report of a faulty agent whose current command came.
    #[must_use]
    pub fn recovered() -> Fault {
        Fault::new(EventKind::AgentRecovered, "answers again; its commands are applied")
    }
}

/// What the world expects of agent i's commands at a tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Expect {
    /// The current tick k.
    pub tick: u64,
    /// The run's scenario hash.
    pub hash: u64,
    /// Tick of the command applied now.
    pub applied: Option<u64>,
    /// Lockstep or real time.
    pub mode: Mode,
    /// The agent is healthy (waited for); a faulty one only rejoins with a
    /// valid command for this tick.
    pub healthy: bool,
}

/// What to do with one authentic command.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// This tick's valid command: apply it.
    OnTime,
    /// Real time: valid, for an earlier tick and newer than the applied one:
    /// counted stale, and the agent's last command if no newer late one came.
    Late,
    /// Older than what the world applies, or a replay: counted, dropped.
    Stale,
    /// Another run's hash, a future tick, an unknown status: counted, dropped.
    Rejected,
    /// Non-finite values: rejected, and the agent is faulty.
    NonFinite,
    /// The agent's control could not be computed: a runaway, the run stops.
    ControlFailed,
    /// A hello or an echo: nothing to do.
    Ignored,
}

/// The verdict on command `c` (docs/runtime.md §7: which commands count).
#[must_use]
pub fn classify(c: &Command, e: &Expect) -> Verdict {
    if !e.healthy {
        return classify_faulty(c, e);
    }
    let status = CommandStatus::from_wire(c.status);
    let hello = status == Some(CommandStatus::Hello);
    if c.hash != e.hash || (c.tick == u64::MAX && !hello) {
        return Verdict::Rejected;
    }
    let k = e.tick;
    let newer = e.applied.is_none_or(|a| a < c.tick);
    match status {
        Some(CommandStatus::Hello | CommandStatus::Echo) => Verdict::Ignored,
        Some(CommandStatus::Ok) if c.tick == k => {
            if c.is_finite() {
                Verdict::OnTime
            } else {
                Verdict::NonFinite
            }
        }
        // On time, or late and newer than the applied command, a failed
        // control is a runaway.
        Some(CommandStatus::ControlError) if c.tick == k || (c.tick < k && newer) => Verdict::ControlFailed,
        Some(CommandStatus::Ok) if c.tick < k && e.mode == Mode::Realtime && !c.is_finite() => Verdict::NonFinite,
        Some(CommandStatus::Ok) if c.tick < k && e.mode == Mode::Realtime && newer => Verdict::Late,
        Some(_) if c.tick < k => Verdict::Stale,
        _ => Verdict::Rejected,
    }
}

/// A faulty agent rejoins only with a valid command for this tick; its
/// other answers (NaN, a failed control, a foreign hash) are counted.
fn classify_faulty(c: &Command, e: &Expect) -> Verdict {
    let ok = c.status == CommandStatus::Ok as u32;
    if c.hash == e.hash && c.tick == e.tick && ok && c.is_finite() {
        Verdict::OnTime
    } else if c.tick < e.tick {
        Verdict::Stale
    } else if c.status == CommandStatus::Hello as u32 {
        Verdict::Ignored
    } else {
        Verdict::Rejected
    }
}

#[cfg(test)]
mod tests;
