//! One agent process (docs/runtime.md §1): wait for the sensing sample, compute
//! u_i = û_i + δ_i with `control`, publish the command and its diagnostics.
//! Blocks on its sensing event in a WaitSet (no spinning); every bounded
//! wait that times out checks that the world is still alive.

use std::time::{Duration, Instant};

use iceoryx2::config::Config;
use iceoryx2::node::Node;
use iceoryx2::prelude::{CallbackProgression, ipc};
use safeswarm_control::{Neighbor, Perception};
use safeswarm_interfaces::auth::Key;
use safeswarm_interfaces::clock::now_ns;
use safeswarm_interfaces::messages::{Command, CommandStatus, RunInfo, Sensing, SensingKind};
use safeswarm_interfaces::naming::{WORLD_NODE, agent_node, create_node, presence};
use safeswarm_interfaces::run_info::{injection, scenario_of};
use safeswarm_interfaces::services::{self, Access};
use safeswarm_interfaces::{RunName, Scenario, signals};

use crate::delay::Delay;
use crate::fault::Fault;

/// How long an agent waits for the world's static data at start.
pub const STARTUP_TIMEOUT: Duration = Duration::from_secs(10);
/// Longest single wait: the world's liveness is checked at least this often,
/// so an agent notices a dead world within a second.
pub const POLL: Duration = Duration::from_millis(100);

/// Why the agent stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Exit {
    /// The world ended the run.
    Stopped,
    /// SIGINT, SIGTERM or SIGHUP.
    Interrupted,
    /// The world's process is gone.
    WorldGone,
}

/// A failure of the agent process.
#[derive(Debug, thiserror::Error)]
pub enum AgentError {
    /// Bad run name.
    #[error(transparent)]
    Name(#[from] safeswarm_interfaces::naming::RunNameError),
    /// The run's directory or names cannot be used.
    #[error(transparent)]
    Root(#[from] safeswarm_interfaces::user_root::RootError),
    /// The agent's node could not be created.
    #[error("creating the agent's node: {0}")]
    Node(#[from] safeswarm_interfaces::naming::NodeError),
    /// An iceoryx2 service.
    #[error(transparent)]
    Service(#[from] services::ServiceError),
    /// Another iceoryx2 failure.
    #[error("agent {agent}: {what}: {detail}")]
    Ipc {
        /// The agent.
        agent: usize,
        /// What it was doing.
        what: &'static str,
        /// The error.
        detail: String,
    },
    /// No world published the run's static data.
    #[error("agent {agent}: no world is running run {run:?} ({why}, after {:.1} s)", waited.as_secs_f64())]
    NoWorld {
        /// The agent.
        agent: usize,
        /// The run.
        run: String,
        /// What showed it.
        why: &'static str,
        /// How long it waited.
        waited: Duration,
    },
    /// The scenario could not be rebuilt.
    #[error("agent {agent}: {source}")]
    Scenario {
        /// The agent.
        agent: usize,
        /// Why.
        source: safeswarm_interfaces::run_info::RunInfoError,
    },
    /// The id is not an agent of the run.
    #[error("agent {agent}: the run has agents 0..{n} only")]
    NoSuchAgent {
        /// The id given.
        agent: usize,
        /// N.
        n: usize,
    },
}

fn ipc(agent: usize, what: &'static str) -> impl Fn(&dyn std::fmt::Debug) -> AgentError {
    move |e| AgentError::Ipc { agent, what, detail: format!("{e:?}") }
}

/// The agent's ports on its own services: sensing in (subscriber and its
/// wake-up listener), commands out (publisher and the world's notifier).
struct Link<'k> {
    id: usize,
    key: &'k Key,
    hash: u64,
    subscriber: iceoryx2::port::subscriber::Subscriber<ipc::Service, Sensing, ()>,
    listener: iceoryx2::port::listener::Listener<ipc::Service>,
    publisher: iceoryx2::port::publisher::Publisher<ipc::Service, Command, ()>,
    notifier: iceoryx2::port::notifier::Notifier<ipc::Service>,
}

impl<'k> Link<'k> {
    /// Opens agent `id`'s services of the run the world created.
    fn open(node: &Node<ipc::Service>, run: &RunName, id: usize, key: &'k Key, hash: u64) -> Result<Self, AgentError> {
        let sensing = services::sensing(node, run, id, Access::Open)?;
        let subscriber = sensing.subscriber_builder().create().map_err(|e| ipc(id, "subscribing to sensing")(&e))?;
        let wake = services::event(node, run, &services::sensing_event(id), services::SENSING_LISTENERS, Access::Open)?;
        let listener = wake.listener_builder().create().map_err(|e| ipc(id, "creating the sensing listener")(&e))?;
        let command = services::command(node, run, id, Access::Open)?;
        let publisher =
            command.publisher_builder().create().map_err(|e| ipc(id, "creating the command publisher")(&e))?;
        let done = services::event(node, run, &services::command_event(id), services::COMMAND_LISTENERS, Access::Open)?;
        let notifier = done.notifier_builder().create().map_err(|e| ipc(id, "creating the command notifier")(&e))?;
        Ok(Self { id, key, hash, subscriber, listener, publisher, notifier })
    }

    /// Sends a command as it is (its MAC already set); the number of
    /// receivers (0 before the world subscribed).
    fn send_sealed(&self, c: Command) -> Result<usize, AgentError> {
        let n = self.publisher.send_copy(c).map_err(|e| ipc(self.id, "sending a command")(&e))?;
        self.notifier.notify().map_err(|e| ipc(self.id, "notifying the world")(&e))?;
        Ok(n)
    }

    /// Seals `c` with the agent's key and sends it.
    fn send(&self, mut c: Command) -> Result<usize, AgentError> {
        self.key.seal(&mut c);
        self.send_sealed(c)
    }

    /// Answers tick `tick` with a bare status (hello, rejected, echo …).
    fn answer(&self, tick: u64, status: CommandStatus) -> Result<usize, AgentError> {
        self.send(Command::empty(tick, self.hash, status))
    }

    /// The newest sensing sample waiting, if any (older ones are dropped:
    /// newest wins).
    fn latest(&self) -> Result<Option<Sensing>, AgentError> {
        let _ = self.listener.try_wait(|_| {});
        let mut latest = None;
        while let Some(sample) = self.subscriber.receive().map_err(|e| ipc(self.id, "receiving sensing")(&e))? {
            latest = Some(*sample.payload());
        }
        Ok(latest)
    }
}

/// What the agent does with a received sample before any control.
enum Screen {
    /// A tick to answer with a control; the sample counted as received
    /// (after its seal was checked) at `received_ns` [ns].
    Act { received_ns: u64 },
    /// Answered already (echo, rejected): wait for the next.
    Answered,
    /// Not sealed by the world: answered as rejected, and it does not count
    /// as the world having heard the agent.
    Forged,
    /// The world ended the run.
    Stop,
}

/// Screens a received sample: only the world's sealed ticks of this run
/// with finite own state are acted on; an echo is answered at once.
fn screen(
    link: &Link<'_>,
    sample: &Sensing,
    fault: Option<Fault>,
    forged_seen: &mut bool,
) -> Result<Screen, AgentError> {
    let id = link.id;
    if !link.key.sealed_sensing(sample) && !fault.is_some_and(Fault::ignores_seals) {
        // Not the world's (written into shared memory by another process):
        // never acted on, answered as rejected.
        if !*forged_seen {
            eprintln!("agent {id}: ignored a sensing sample (tick {}) the world did not seal", sample.tick);
            *forged_seen = true;
        }
        link.answer(sample.tick, CommandStatus::Rejected)?;
        return Ok(Screen::Forged);
    }
    let received_ns = now_ns();
    match SensingKind::from_wire(sample.kind) {
        Some(SensingKind::Stop) => return Ok(Screen::Stop),
        Some(SensingKind::Echo) => {
            let mut c = Command::empty(sample.tick, link.hash, CommandStatus::Echo);
            c.received_ns = received_ns;
            c.sent_ns = now_ns();
            link.send(c)?;
            return Ok(Screen::Answered);
        }
        Some(SensingKind::Tick) => {}
        None => {
            link.answer(sample.tick, CommandStatus::Rejected)?;
            return Ok(Screen::Answered);
        }
    }
    if sample.hash != link.hash || !sample.own.is_finite() {
        link.answer(sample.tick, CommandStatus::Rejected)?;
        return Ok(Screen::Answered);
    }
    Ok(Screen::Act { received_ns })
}

/// The command for tick `tick` from the control's outcome: u_i, its parts
/// and diagnostics, or `ControlError` when it could not be computed.
fn command_of(
    outcome: Result<safeswarm_control::system::ControlOutput, safeswarm_control::system::ControlError>,
    tick: u64,
    hash: u64,
) -> Command {
    let Ok(o) = outcome else {
        return Command::empty(tick, hash, CommandStatus::ControlError);
    };
    let mut c = Command::empty(tick, hash, CommandStatus::Ok);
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

/// A hung agent (injected fault): it stops answering but stays alive and
/// stoppable, until a termination signal or the world's death.
fn hang(waitset: &iceoryx2::waitset::WaitSet<ipc::Service>, config: &Config, world_pid: u32) -> Exit {
    loop {
        let _ = waitset.wait_and_process_once_with_timeout(|_| CallbackProgression::Continue, POLL);
        if signals::requested().is_some() {
            return Exit::Interrupted;
        }
        if !presence(config, WORLD_NODE).alive.contains(&world_pid) {
            return Exit::WorldGone;
        }
    }
}

/// Sends the injected fault's forged command, if it has one for `c`, before
/// the true one (`tamper` reuses the true command's MAC on altered contents).
fn send_forgery(link: &Link<'_>, f: Fault, c: &Command) -> Result<(), AgentError> {
    let Some(mut forged) = f.forgery(c) else {
        return Ok(());
    };
    forged.sent_ns = now_ns();
    if let Fault::Tamper(_) = f {
        let mut genuine = *c;
        genuine.sent_ns = forged.sent_ns;
        forged.mac = link.key.mac(&genuine);
        link.send_sealed(forged)?;
    } else {
        link.send(forged)?;
    }
    Ok(())
}

/// Runs agent `id` of run `run` until the world stops it, the world dies, or
/// a termination signal arrives. Every command is sealed with `key`, the one
/// the world handed this process ([`safeswarm_interfaces::auth`]).
///
/// # Errors
/// The run does not exist, its scenario cannot be rebuilt, or iceoryx2 fails.
pub fn run(
    run: &RunName,
    id: usize,
    key: &Key,
    fault: Option<Fault>,
    sensing_log: Option<&std::path::Path>,
) -> Result<Exit, AgentError> {
    let mut log = sensing_log
        .map(|p| std::fs::File::create(p).map(std::io::BufWriter::new))
        .transpose()
        .map_err(|e| AgentError::Ipc { agent: id, what: "creating the sensing log", detail: e.to_string() })?;
    let config = run.config()?;
    let node_name = agent_node(id);
    let name = node_name.as_str().try_into().map_err(|e| ipc(id, "naming the node")(&e))?;
    let node = create_node(run, &config, &name)?;

    let (info, scenario) = static_data(&node, run, id)?;
    let n = scenario.system.n_agents();
    if id >= n {
        return Err(AgentError::NoSuchAgent { agent: id, n });
    }
    let safety = safeswarm_interfaces::run_info::safety_on(&info);
    let mut delay = Delay::new(injection(&info).map_err(|source| AgentError::Scenario { agent: id, source })?, id);
    let link = Link::open(&node, run, id, key, info.hash)?;
    let waitset = signals::waitset().create::<ipc::Service>().map_err(|e| ipc(id, "creating the WaitSet")(&e))?;
    let _guard = waitset.attach_notification(&link.listener).map_err(|e| ipc(id, "attaching the listener")(&e))?;
    let mut greeted = link.answer(u64::MAX, CommandStatus::Hello)? > 0;

    let system = &scenario.system;
    let mut neighbors: Vec<Neighbor> = Vec::with_capacity(safeswarm_interfaces::capacity::MAX_NEIGHBORS);
    let mut last_alive_check = Instant::now();
    let mut forged_seen = false;
    loop {
        waitset
            .wait_and_process_once_with_timeout(|_| CallbackProgression::Continue, POLL)
            .map_err(|e| ipc(id, "waiting for sensing")(&e))?;
        // A wait cut short by a stop/continue is not a request to stop.
        if signals::requested().is_some() {
            return Ok(Exit::Interrupted);
        }
        let Some(sample) = link.latest()? else {
            if !greeted {
                greeted = link.answer(u64::MAX, CommandStatus::Hello)? > 0;
            }
            if last_alive_check.elapsed() >= POLL {
                last_alive_check = Instant::now();
                if !presence(&config, WORLD_NODE).alive.contains(&info.world_pid) {
                    return Ok(Exit::WorldGone);
                }
            }
            continue;
        };
        let received_ns = match screen(&link, &sample, fault, &mut forged_seen)? {
            Screen::Stop => return Ok(Exit::Stopped),
            Screen::Forged => continue,
            Screen::Answered => {
                greeted = true;
                continue;
            }
            Screen::Act { received_ns } => {
                greeted = true;
                received_ns
            }
        };
        if let Some(f) = fault
            && f.before_compute(sample.tick)
        {
            return Ok(hang(&waitset, &config, info.world_pid));
        }
        neighbors.clear();
        neighbors.extend(sample.neighbors());
        if let Some(w) = log.as_mut() {
            log_sensing(w, &sample, &neighbors).map_err(|e| AgentError::Ipc {
                agent: id,
                what: "writing the sensing log",
                detail: e.to_string(),
            })?;
        }
        let perception = Perception { own: sample.own.into(), neighbors: &neighbors, leader: sample.leader() };
        let start = now_ns();
        let outcome = system.control(id, &perception, safety);
        delay.apply();
        let compute_ns = now_ns() - start;
        let mut c = command_of(outcome, sample.tick, info.hash);
        c.received_ns = received_ns;
        c.compute_ns = compute_ns;
        if let Some(f) = fault {
            f.corrupt(&mut c);
            send_forgery(&link, f, &c)?;
        }
        c.sent_ns = now_ns();
        link.send(c)?;
    }
}

/// One line per received entity: `tick,what,index,distance` (what is
/// `entity` or `leader`), distance from the agent's own sensed position.
fn log_sensing(w: &mut impl std::io::Write, s: &Sensing, neighbors: &[Neighbor]) -> std::io::Result<()> {
    let own: safeswarm_control::AgentState = s.own.into();
    for nb in neighbors {
        writeln!(w, "{},entity,{},{:.17e}", s.tick, nb.index, (nb.state.p - own.p).norm())?;
    }
    if let Some(l) = s.leader() {
        writeln!(w, "{},leader,0,{:.17e}", s.tick, (l.p - own.p).norm())?;
    }
    writeln!(w, "{},tick,0,0", s.tick)?;
    w.flush()
}

/// Reads the run's static data (history 1) and rebuilds its scenario.
/// Gives up after [`STARTUP_TIMEOUT`], or as soon as (after [`POLL`]) no
/// world process is alive in the run, or on a termination signal.
fn static_data(
    node: &iceoryx2::node::Node<ipc::Service>,
    run: &RunName,
    id: usize,
) -> Result<(RunInfo, Scenario), AgentError> {
    let start = Instant::now();
    let no_world = |why| AgentError::NoWorld { agent: id, run: run.to_string(), why, waited: start.elapsed() };
    let gone = || {
        if signals::requested().is_some() {
            Some("interrupted while waiting for it")
        } else if start.elapsed() >= STARTUP_TIMEOUT {
            Some("no static data")
        } else if start.elapsed() > POLL && presence(node.config(), WORLD_NODE).alive.is_empty() {
            Some("no world process in the run")
        } else {
            None
        }
    };
    let info_service = loop {
        match services::info(node, run, Access::Open) {
            Ok(s) => break s,
            // Not created yet (the world is starting) or left by a dead world.
            Err(_) => {
                if let Some(why) = gone() {
                    return Err(no_world(why));
                }
                std::thread::sleep(Duration::from_millis(10));
            }
        }
    };
    let subscriber = info_service.subscriber_builder().create().map_err(|e| ipc(id, "subscribing to info")(&e))?;
    let info = loop {
        if let Some(s) = subscriber.receive().map_err(|e| ipc(id, "receiving info")(&e))? {
            break *s.payload();
        }
        // The history arrives when the world next updates its connections;
        // a world that died meanwhile never will.
        if let Some(why) = gone() {
            return Err(no_world(why));
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    let scenario = scenario_of(&info).map_err(|source| AgentError::Scenario { agent: id, source })?;
    Ok((info, scenario))
}
