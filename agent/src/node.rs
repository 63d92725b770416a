//! The agent as a library (docs/extending.md): [`AgentNode::connect`] joins
//! a run as agent `id`, [`AgentNode::recv`] waits for the next event (a
//! sensing sample, the world's stop, the world gone, a termination signal)
//! and [`AgentNode::reply`] sends the control of a sample. The node keeps
//! the protocol (hello, echo, seals, stale and forged samples, liveness of
//! the world) to itself: a user's program sees only its own samples, which
//! hold what it senses within R.

use std::time::{Duration, Instant};

use iceoryx2::config::Config;
use iceoryx2::node::Node;
use iceoryx2::prelude::ipc;
use safeswarm_control::sampled::SafetyMode;
use safeswarm_control::system::{ControlError, ControlOutput};
use safeswarm_control::{AgentState, Neighbor, Perception, System};
use safeswarm_os::clock::now_ns;
use safeswarm_os::readable::wait_readable;
use safeswarm_os::signals;
use safeswarm_scenario::Scenario;
use safeswarm_wire::RunName;
use safeswarm_wire::auth::{KEY_TIMEOUT, Key};
use safeswarm_wire::messages::{Command, CommandStatus, Mode, RunInfo, Sensing};
use safeswarm_wire::naming::{LOOK_ENV, agent_node, create_agent_node, restrict_shared_memory};
use safeswarm_wire::run_info::{injection, overrides};
use safeswarm_wire::wake::WakePath;

use crate::age::{AgeEstimator, Timing};
use crate::delay::Delay;
use crate::error::{ConnectError, RecvError, ReplyError};
use crate::hooks::Hooks;
use crate::screen::{Screen, screen};
use crate::wake::TickWaker;
use crate::world_link::Link;
use safeswarm_wire::world_watch::WorldWatch;

/// Longest single wait: the world's liveness is checked at least this often,
/// so an agent notices a dead world within a second.
pub const POLL: Duration = Duration::from_millis(100);

/// What [`AgentNode::recv`] returns.
#[derive(Debug, Clone, PartialEq)]
pub enum AgentEvent {
    /// A tick's sensing sample, to answer with [`AgentNode::reply`].
    Sample(Sample),
    /// The world ended the run.
    Stop,
    /// The world's process is gone.
    WorldGone,
    /// SIGINT, SIGTERM or SIGHUP.
    Interrupted,
}

/// One tick's sensing: all an agent may know at that instant.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    /// The tick k.
    pub tick: u64,
    /// t = k dt [s].
    pub t: f64,
    /// Its own state.
    pub own: AgentState,
    /// The agents (index < N) and obstacles within R, in increasing index.
    pub neighbors: Vec<Neighbor>,
    /// The virtual leader, for an informed agent that senses it.
    pub leader: Option<AgentState>,
    /// The age and hold the agent assumes for this sample's command
    /// (docs/design.md §18; always on time in lockstep).
    pub timing: Timing,
    received_ns: u64,
    /// It came in the agent's slot of the wake segment, so its command goes
    /// back there.
    from_slot: bool,
}

impl Sample {
    /// The sample as the control law's input.
    #[must_use]
    pub fn perception(&self) -> Perception<'_> {
        Perception { own: self.own, neighbors: &self.neighbors, leader: self.leader, t: self.t }
    }
}

/// What a screened sensing sample tells the controller.
struct View {
    tick: u64,
    own: AgentState,
    neighbors: Vec<Neighbor>,
    leader: Option<AgentState>,
}

impl View {
    /// The sample's view, its neighbours in `neighbors` (emptied first: a
    /// recycled vector, so a tick allocates nothing).
    fn of(s: &Sensing, mut neighbors: Vec<Neighbor>) -> Self {
        neighbors.clear();
        neighbors.extend(s.neighbors());
        Self { tick: s.tick, own: s.own.into(), neighbors, leader: s.leader() }
    }
}

/// Agent `id` of a running world.
pub struct AgentNode {
    id: usize,
    config: Config,
    info: RunInfo,
    scenario: Scenario,
    link: Link,
    greeted: bool,
    forged_seen: bool,
    delay: Delay,
    age: AgeEstimator,
    /// The futex wake path (`--wake futex`; None: the events).
    ticks: Option<TickWaker>,
    /// The last sensing sample taken, reused ([`Link::latest`]).
    sensing: Box<Sensing>,
    /// The tick of the last sample acted on: a copy of it (the world sends
    /// both ways until it sees the agent answer in its slot) is not
    /// answered twice.
    acted: Option<u64>,
    /// The last sample acted on came in the agent's slot.
    slot_fed: bool,
    /// The neighbours' vector of the last sample handed back
    /// ([`AgentNode::recycle`]), reused by the next.
    spare: Vec<Neighbor>,
    pub(crate) hooks: Hooks,
    /// The world process, watched for its exit.
    world: WorldWatch,
    // Last: the ports above are dropped before their node.
    _node: Node<ipc::Service>,
}

impl AgentNode {
    /// Joins run `run` as agent `id` with the key the world hands every
    /// agent process on stdin (waits at most `KEY_TIMEOUT` for it).
    ///
    /// # Errors
    /// No key (not started by a world), no world runs the run, `id` is not
    /// one of its agents, or iceoryx2 fails.
    pub fn connect(run: &RunName, id: usize) -> Result<Self, ConnectError> {
        Self::connect_with_key(run, id, Key::from_stdin(KEY_TIMEOUT)?)
    }

    /// [`AgentNode::connect`] with a key already read.
    ///
    /// # Errors
    /// As [`AgentNode::connect`].
    pub fn connect_with_key(run: &RunName, id: usize, key: Key) -> Result<Self, ConnectError> {
        let config = agent_config(run)?;
        let name = agent_node(id).as_str().try_into().map_err(ConnectError::NodeName)?;
        let node = create_agent_node(run, &config, &name)?;
        let (info, scenario, world) = crate::startup::static_data(&node, run)?;
        // The process that spawned this one looks through the run's files
        // once its agents have connected; anyone else's agent, and one it
        // spawned after that (a restart), looks itself.
        if !world.is_parent() || std::env::var_os(LOOK_ENV).is_some() {
            restrict_shared_memory(run).map_err(ConnectError::Files)?;
        }
        let n = scenario.system.n_agents();
        if id >= n {
            return Err(ConnectError::NoSuchAgent { n });
        }
        let delay = Delay::new(injection(&info)?, id);
        let link = Link::open(&node, run, id, key, info.hash)?;
        let greeted = link.answer(u64::MAX, CommandStatus::Hello)? > 0;
        let hooks = Hooks::default();
        let ticks = (overrides(&info).wake == WakePath::Futex).then(|| TickWaker::new(run.clone(), id, n));
        let forged_seen = false;
        let age = AgeEstimator::new(info.mode == Mode::Realtime as u32);
        let sensing = Box::new(Sensing::stop(info.hash));
        Ok(Self {
            id,
            config,
            info,
            scenario,
            link,
            greeted,
            forged_seen,
            delay,
            age,
            ticks,
            sensing,
            acted: None,
            slot_fed: false,
            spare: Vec::new(),
            hooks,
            world,
            _node: node,
        })
    }

    /// The agent's id.
    #[must_use]
    pub fn id(&self) -> usize {
        self.id
    }

    /// The problem's parameters and every agent's model, constraint and
    /// nominal controller (static data; no state).
    #[must_use]
    pub fn system(&self) -> &System {
        &self.scenario.system
    }

    /// Whether the run applies δ (false under `world run --no-safety`).
    #[must_use]
    pub fn safety(&self) -> bool {
        safeswarm_wire::run_info::safety_on(&self.info)
    }

    /// Waits for the next event. Blocks on the sensing listener or the futex tick
    /// word (no spinning), and checks the world's liveness at least every
    /// [`POLL`].
    ///
    /// # Errors
    /// iceoryx2 fails (a futex wake segment that cannot be used sends the
    /// agent to its events instead).
    pub fn recv(&mut self) -> Result<AgentEvent, RecvError> {
        let mut last_alive_check = None;
        // Real time: look before waiting, so the sample's age is known
        // (a sample already waiting was published before the last reply).
        let (mut look_first, mut waited) = (self.age.is_realtime(), false);
        loop {
            let before_wait = look_first;
            if !std::mem::take(&mut look_first) {
                waited = true;
                self.wait_next()?;
            }
            // A wait cut short by a stop/continue is not a request to stop.
            if signals::requested().is_some() {
                return Ok(AgentEvent::Interrupted);
            }
            let Some(from_slot) = self.take_sample(before_wait)? else {
                if !self.greeted {
                    self.greeted = self.link.answer(u64::MAX, CommandStatus::Hello)? > 0;
                }
                // After a wait only: the look before it is empty every slot-fed tick.
                if !before_wait && self.world_gone(&mut last_alive_check) {
                    return Ok(AgentEvent::WorldGone);
                }
                continue;
            };
            let sample = &*self.sensing;
            let (received_ns, from_slot) =
                match screen(&self.link, self.id, sample, self.hooks.fault, &mut self.forged_seen)? {
                    Screen::Stop => return Ok(AgentEvent::Stop),
                    Screen::Forged => continue,
                    Screen::Answered => {
                        self.greeted = true;
                        continue;
                    }
                    // Only a sample the world sealed for this process is
                    // answered in its slot: a process that does not hold the
                    // agent's key (an impostor that ignores the seals) answers
                    // over its own iceoryx2 port and cannot overwrite the true
                    // agent's command.
                    Screen::Act { received_ns, sealed } => (received_ns, from_slot && sealed),
                };
            self.greeted = true;
            if self.acted.is_some_and(|t| sample.tick <= t) {
                continue;
            }
            (self.acted, self.slot_fed) = (Some(sample.tick), from_slot);
            if let Some(t) = self.ticks.as_mut() {
                t.begin();
            }
            let tick = sample.tick;
            match self.injected(tick) {
                Injected::Hang => return Ok(self.hang()),
                Injected::Mute => continue,
                Injected::None => {}
            }
            let view = View::of(&self.sensing, std::mem::take(&mut self.spare));
            return Ok(AgentEvent::Sample(self.sample(view, received_ns, waited, from_slot)?));
        }
    }

    /// Takes the newest sample into the agent's buffer: from its slot of
    /// the wake segment, else from its service; whether it came from the
    /// slot (`None`: no new sample). An agent fed by its slot does not look
    /// at its service before it waits: while the world writes its slot
    /// nothing else comes there each tick (one iceoryx2 receive a tick
    /// saved); after a wait it looks, for a world that has left the
    /// segment or never wrote it.
    fn take_sample(&mut self, before_wait: bool) -> Result<Option<bool>, RecvError> {
        if self.ticks.as_mut().is_some_and(|t| t.read_slot(&mut self.sensing)) {
            return Ok(Some(true));
        }
        if before_wait && self.slot_fed {
            return Ok(None);
        }
        Ok(self.link.latest(!self.on_tick_word(), &mut self.sensing)?.then_some(false))
    }

    /// Whether this agent sleeps on the futex tick word (its sensing
    /// events are no longer sent).
    fn on_tick_word(&self) -> bool {
        self.ticks.as_ref().is_some_and(TickWaker::on_segment)
    }

    /// One wait, up to [`POLL`]: on the futex tick word once the ticks have
    /// begun on that path (and while the segment can be used), else on the
    /// sensing listener. The world's stop comes only as its sealed `Stop`
    /// sample, on either path.
    fn wait_next(&mut self) -> Result<(), RecvError> {
        if self.ticks.as_mut().is_some_and(TickWaker::wait) {
            return Ok(());
        }
        wait_readable(&self.link.listener, POLL).map_err(RecvError::Wait)?;
        Ok(())
    }

    /// The agent's view of a screened sensing sample; in sampled mode its
    /// age and hold enter the system's safety config.
    fn sample(&mut self, s: View, received_ns: u64, waited: bool, from_slot: bool) -> Result<Sample, RecvError> {
        let timing = self.age.on_sample(s.tick, waited);
        let safety = &mut self.scenario.system.safety;
        if safety.mode == SafetyMode::Sampled {
            safety.age_ticks = timing.age_ticks;
            safety.hold_ticks = timing.hold_ticks;
            safety.u_in_force = self.age.u_in_force();
        }
        let sample = Sample {
            tick: s.tick,
            t: s.tick as f64 * self.scenario.dt,
            own: s.own,
            neighbors: s.neighbors,
            leader: s.leader,
            timing,
            received_ns,
            from_slot,
        };
        self.hooks.log(&sample)?;
        Ok(sample)
    }

    /// Hands a sample back once it is answered: the next sample reuses its
    /// neighbours' vector instead of allocating one (optional; a loop that
    /// drops its samples allocates one per tick).
    pub fn recycle(&mut self, sample: Sample) {
        self.spare = sample.neighbors;
    }

    /// Sends the control of `sample`: u and its parts, or `ControlError`
    /// when it could not be computed. Its compute time is from the
    /// sample's receipt to now (plus a stress run's injected delay).
    ///
    /// # Errors
    /// iceoryx2 fails.
    pub fn reply(&mut self, sample: &Sample, outcome: Result<ControlOutput, ControlError>) -> Result<(), ReplyError> {
        self.delay.apply();
        if let Ok(o) = &outcome {
            self.age.on_reply(o.u);
        }
        let mut c = command_of(outcome, self.link.blank(sample.tick, CommandStatus::Ok));
        c.received_ns = sample.received_ns;
        let computed = now_ns();
        c.compute_ns = computed.saturating_sub(sample.received_ns);
        self.hooks.before_send(&self.link, &mut c)?;
        // One clock read for both unless a test fault sent a forgery first.
        c.sent_ns = if self.hooks.fault.is_some() { now_ns() } else { computed };
        if sample.from_slot && self.send_in_slot(c) {
            if let Some(t) = self.ticks.as_mut() {
                t.replied(sample.tick);
            }
        } else if self.ticks.as_mut().is_some_and(TickWaker::counts_in) {
            self.link.publish(c)?;
            if let Some(t) = self.ticks.as_mut() {
                t.replied(sample.tick);
            }
        } else {
            self.link.send(c)?;
        }
        Ok(())
    }

    /// Seals `c` and writes it into the agent's slot of the wake segment;
    /// false when the agent has left the segment (then it goes over
    /// iceoryx2).
    fn send_in_slot(&self, mut c: Command) -> bool {
        self.link.key.seal(&mut c);
        self.ticks.as_ref().is_some_and(|t| t.write_slot(&c))
    }

    /// Whether the world is gone, looked at once every [`POLL`] since
    /// `last` (set on the first call: one clock read after the first wait
    /// that brought no sample, none of `elapsed`'s).
    fn world_gone(&self, last: &mut Option<Instant>) -> bool {
        match *last {
            None => *last = Some(Instant::now()),
            Some(since) if since.elapsed() >= POLL => {
                *last = Some(Instant::now());
                return !self.world_alive();
            }
            Some(_) => {}
        }
        false
    }

    fn world_alive(&self) -> bool {
        self.world.alive(&self.config, Some(self.info.world_pid))
    }

    /// What an injected fault (`--inject`) makes of the sample of `tick`.
    fn injected(&mut self, tick: u64) -> Injected {
        if self.hooks.hangs_at(tick) {
            return Injected::Hang;
        }
        if !self.hooks.mutes(tick) {
            return Injected::None;
        }
        if let Some(t) = self.ticks.as_mut() {
            t.left_unanswered();
        }
        Injected::Mute
    }

    /// A hung agent (injected fault): it stops answering but stays alive
    /// and stoppable, until a termination signal or the world's death.
    fn hang(&self) -> AgentEvent {
        loop {
            let _ = wait_readable(&self.link.listener, POLL);
            let _ = self.link.listener.try_wait(|_| {});
            if signals::requested().is_some() {
                return AgentEvent::Interrupted;
            }
            if !self.world_alive() {
                return AgentEvent::WorldGone;
            }
        }
    }
}

/// What an injected fault makes of a sample the agent is about to act on.
enum Injected {
    /// Nothing: act on it.
    None,
    /// Hang from now on (`hang`).
    Hang,
    /// Leave it unanswered and wait for the next (`mute`).
    Mute,
}

/// The run's iceoryx2 configuration as an agent uses it: its node does not
/// scan every node of the run for dead ones when it is created or dropped
/// (iceoryx2's default). N agents each scanning N nodes made the start of
/// N = 256 agents take more CPU than two cores have (docs/runtime.md §24);
/// the world, which holds the run, still cleans up after dead processes,
/// and a service opened still has its own dead nodes removed (a restarted
/// agent's ports replace the dead one's).
fn agent_config(run: &RunName) -> Result<Config, ConnectError> {
    let mut config = run.config()?;
    config.global.node.cleanup_dead_nodes_on_creation = false;
    config.global.node.cleanup_dead_nodes_on_destruction = false;
    Ok(config)
}

/// The command `blank` (status ok) filled from the control's outcome: u_i,
/// its parts and diagnostics, or `ControlError` when it could not be
/// computed.
fn command_of(outcome: Result<ControlOutput, ControlError>, mut blank: Command) -> Command {
    let Ok(o) = outcome else {
        blank.status = CommandStatus::ControlError as u32;
        return blank;
    };
    let mut c = blank;
    c.u = o.u.into();
    c.u_nominal = o.u_nominal.into();
    c.delta = o.delta.into();
    c.barrier = o.barrier;
    c.a = o.a;
    c.b = o.b.into();
    c.c = o.c;
    c.h0 = o.h0;
    c.active = o.active;
    c.lost_links = o.lost_links;
    c
}
