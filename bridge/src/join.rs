//! Host B's bridge (`world join`, `safeswarm-bridge join`): it stands in
//! for the world on a namespace of host B's own. It asks host A's bridge for
//! the run (static data, scenario, the remote agents' keys), measures the
//! raw link floor, creates the run's services for its agents, starts them
//! (each with its key on stdin, as the world does), and then mirrors:
//! sensing batches and truth down from Zenoh, its agents' commands up as
//! one batch per tick ([`crate::batch`], [`crate::gather`]).

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use iceoryx2::prelude::ipc;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory;
use safeswarm_host::{Children, Latency, Namespace};
use safeswarm_os::clock::now_ns;
use safeswarm_os::signals;
use safeswarm_wire::RunName;
use safeswarm_wire::auth::{KEY_LEN, Key};
use safeswarm_wire::messages::{Mode, PATH_CAPACITY, RunInfo, SensingKind};
use safeswarm_wire::services::{self, Access};
use zenoh::Wait as _;
use zenoh::handlers::{FifoChannel, RingChannel};

use crate::batch::{self, HOST_KEY_LEN, HostKey};
use crate::link::{self, Keys, Role};
use crate::ports;
pub(crate) use crate::scenario_copy::ScenarioCopy;
use crate::wire::{self, Floor, Hello, Stamps};
use crate::{BridgeError, POLL};
use inbox::Inbox;
use up::Up;

mod inbox;
mod up;

/// What `join` is told.
#[derive(Debug, Clone)]
pub struct Join {
    /// The run, as host A names it.
    pub run: RunName,
    /// Host B's namespace for it (default: the run's name; another one lets
    /// two sides share a host's `/dev/shm`, as the loopback test does).
    pub local: RunName,
    /// `tcp/HOST:PORT` of host A's bridge.
    pub connect: String,
    /// The agents to run here.
    pub ids: Vec<usize>,
    /// The agent program (started under the name `agent`).
    pub agent_exe: PathBuf,
    /// A program of the user's own started for every agent here instead
    /// (`--agent-bin`: the same arguments and key, under its own name).
    pub agent_bin: Option<PathBuf>,
    /// Waiting for host A's bridge to answer.
    pub connect_timeout: Duration,
    /// How long host A's bridge may be gone before this side stops.
    pub link_timeout: Duration,
    /// Round trips of the raw floor.
    pub floor_pings: u64,
    /// How the link is secured.
    pub security: link::Security,
    /// Real time (`--rt`, granted to the bridge): the agents started here
    /// ask for it too (at their own priority, on the CPUs the bridge has).
    pub rt: bool,
}

/// The last forwarded sample of each agent: its tick and stamps.
type Stamped = Arc<Mutex<Vec<Option<(u64, Stamps)>>>>;

/// Runs host B's side until its agents have stopped; returns whether every
/// agent ended cleanly.
///
/// # Errors
/// Host A does not answer, an id is not remote there, or the services fail.
pub fn join(o: &Join) -> Result<bool, BridgeError> {
    ScenarioCopy::remove_stale(&o.local);
    // This host's name first: a name in use must fail before host A hands
    // over (and holds for the run) the agents' keys.
    let namespace = Namespace::acquire(&o.local).map_err(BridgeError::local_namespace)?;
    let link = link::open(Role::Connect, &o.connect, &o.security, &o.local)?;
    let session = link.session.clone();
    let k = Keys::new(&o.run);
    let (hello, info, keys, host) = greet(&session, &k, o)?;
    let scenario = ScenarioCopy::write(&o.local, &hello.scenario)?;
    let info = local_info(info, &scenario.0)?;
    let entries = (info.n_agents + info.n_obstacles) as usize;
    let services = Services::create(namespace.node(), &o.local, &o.ids)?;
    // Kept to the end: a late agent or monitor reads the history from it.
    let info_out = services.info.publisher_builder().create().map_err(|e| BridgeError::Ipc(format!("info: {e:?}")))?;
    info_out.send_copy(info).map_err(|e| BridgeError::Ipc(format!("info: {e:?}")))?;
    let stamped: Stamped = Arc::new(Mutex::new(vec![None; o.ids.len()]));
    let stop = Arc::new(AtomicBool::new(false));
    let st = stamped.clone();
    let down_host = host.clone();
    let lockstep = Mode::from_wire(info.mode) == Some(Mode::Lockstep);
    let threads = [
        spawn(&session, &k, o, &stop, move |s, k, o, stop| sensing_down(s, k, o, (&down_host, lockstep), stop, &st)),
        spawn(&session, &k, o, &stop, move |s, k, o, stop| truth_down(s, k, &o.local, entries, stop)),
    ];
    let result = Up::new(namespace.node(), &session, &k, o, (&stamped, host)).and_then(|mut up| {
        let mut children = start_agents(o, info.n_agents as usize, &keys)?;
        eprintln!(
            "safeswarm-bridge: joined run {} as {} over {}: agents {} started here",
            o.run,
            o.local,
            o.connect,
            ids_text(&o.ids)
        );
        let clean = up.run(&session, &k, o, &mut children, &info_out);
        children.stop_agents(Duration::from_millis(500));
        clean
    });
    stop.store(true, Ordering::SeqCst);
    for t in threads {
        let _ = t.join();
    }
    drop((info_out, services));
    let left = namespace.release(Duration::from_millis(500));
    if !left.is_empty() {
        eprintln!("safeswarm-bridge: processes {left:?} of run {} still attached", o.local);
    }
    link.close();
    if let Ok(clean) = &result {
        let how = if *clean { "every one exited cleanly" } else { "not every one exited cleanly (exit 4)" };
        eprintln!("safeswarm-bridge: run {} ended; agents {}: {how}", o.run, ids_text(&o.ids));
    }
    result
}

/// Starts this host's agents (of a run of `n`) with their `keys`: the
/// agent program or `--agent-bin`, under real time when the bridge has it.
fn start_agents(o: &Join, n: usize, keys: &[Key]) -> Result<Children, BridgeError> {
    let mut children = Children::new(&o.agent_exe, &o.local, n, vec![None; n]);
    children.agent_bins = vec![o.agent_bin.clone(); n];
    if o.rt {
        children.agent_rt = Some(vec![Vec::new(); n]);
    }
    for (&i, key) in o.ids.iter().zip(keys) {
        children.spawn_agent_with(i, *key).map_err(|e| BridgeError::Ipc(format!("starting agent {i}: {e}")))?;
    }
    Ok(children)
}

/// Asks host A for this side's agents (their keys, under a fresh nonce),
/// checks its answer and measures the link's floor (sent back to host A).
fn greet(session: &zenoh::Session, k: &Keys, o: &Join) -> Result<(Hello, RunInfo, Vec<Key>, ThisHost), BridgeError> {
    let ask = wire::Ask { ids: o.ids.clone(), nonce: nonce() };
    let ask = serde_json::to_vec(&ask).map_err(|e| BridgeError::Ipc(e.to_string()))?;
    let hello = fetch_hello(session, k, "hello", Some(&ask), o.connect_timeout)?;
    let (info, keys) = check_hello(&hello, &o.ids)?;
    let host = this_host(&hello)?;
    let floor = measure_floor(session, k, o.floor_pings)?;
    let floor = serde_json::to_vec(&floor).map_err(|e| BridgeError::Ipc(e.to_string()))?;
    let _ = session.put(k.key("floor"), floor).wait();
    Ok((hello, info, keys, host))
}

/// This join as host A numbered it, with its batch key.
#[derive(Debug, Clone)]
struct ThisHost {
    number: u32,
    key: HostKey,
}

/// The host number and batch key host A gave this join.
fn this_host(h: &Hello) -> Result<ThisHost, BridgeError> {
    let (number, hex) = h.host.as_ref().ok_or_else(|| BridgeError::Ipc("host A sent no batch key".into()))?;
    let bytes =
        wire::unhex::<HOST_KEY_LEN>(hex).ok_or_else(|| BridgeError::Ipc("host A sent a bad batch key".into()))?;
    Ok(ThisHost { number: *number, key: HostKey::new(&bytes) })
}

/// `4,5,6,7`.
fn ids_text(ids: &[usize]) -> String {
    ids.iter().map(ToString::to_string).collect::<Vec<_>>().join(",")
}

fn spawn<F>(session: &zenoh::Session, k: &Keys, o: &Join, stop: &Arc<AtomicBool>, f: F) -> std::thread::JoinHandle<()>
where
    F: FnOnce(&zenoh::Session, &Keys, &Join, &AtomicBool) -> Result<(), BridgeError> + Send + 'static,
{
    let (s, k, o, stop) = (session.clone(), k.clone(), o.clone(), stop.clone());
    std::thread::spawn(move || {
        if let Err(e) = f(&s, &k, &o, &stop) {
            eprintln!("safeswarm-bridge: {e}");
        }
    })
}

/// 128 random bits, hex: names this join to host A ([`wire::Ask`]).
pub(crate) fn nonce() -> String {
    let mut b = [0u8; 16];
    let _ = ring::rand::SecureRandom::fill(&ring::rand::SystemRandom::new(), &mut b);
    b.iter().map(|x| format!("{x:02x}")).collect()
}

/// Asks host A's bridge for the run (its queryable `what`: `hello` with
/// `ask`, answered with the keys of the agents asked for, `watch` without)
/// until it answers or `timeout` passes.
pub(crate) fn fetch_hello(
    session: &zenoh::Session,
    k: &Keys,
    what: &str,
    ask: Option<&[u8]>,
    timeout: Duration,
) -> Result<Hello, BridgeError> {
    let start = Instant::now();
    while start.elapsed() < timeout {
        if signals::requested().is_some() {
            return Err(BridgeError::Interrupted);
        }
        let mut get = session.get(k.key(what)).timeout(Duration::from_millis(500));
        if let Some(a) = ask {
            get = get.payload(a.to_vec());
        }
        if let Ok(replies) = get.wait()
            && let Ok(reply) = replies.recv()
        {
            return match reply.result() {
                Ok(s) => serde_json::from_slice(&s.payload().to_bytes())
                    .map_err(|e| BridgeError::Ipc(format!("host A's hello is not valid: {e}"))),
                Err(e) => Err(BridgeError::Refused(String::from_utf8_lossy(&e.payload().to_bytes()).into_owned())),
            };
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    Err(BridgeError::NoPeer(k.key(what), timeout))
}

/// The static data and the keys of `ids`, each of which must be remote on host A.
fn check_hello(h: &Hello, ids: &[usize]) -> Result<(RunInfo, Vec<Key>), BridgeError> {
    let info: RunInfo = safeswarm_wire::plain::from_bytes(&h.info)
        .ok_or_else(|| BridgeError::Ipc("host A's static data has the wrong size".into()))?;
    let mut keys = Vec::with_capacity(ids.len());
    for &i in ids {
        if !h.remote.contains(&i) {
            return Err(BridgeError::NotRemote(i, h.remote.clone()));
        }
        let hex = h.keys.iter().find(|(j, _)| *j == i).map(|(_, hex)| hex);
        let hex = hex.ok_or_else(|| BridgeError::Ipc(format!("host A sent no key for agent {i}")))?;
        let bytes = wire::unhex::<KEY_LEN>(hex).ok_or_else(|| BridgeError::Ipc(format!("a bad key for agent {i}")))?;
        keys.push(Key::from_bytes(bytes));
    }
    Ok((info, keys))
}

/// `pings` round trips of a stamp over the link, one at a time.
fn measure_floor(session: &zenoh::Session, k: &Keys, pings: u64) -> Result<Floor, BridgeError> {
    let z = |e: zenoh::Error| BridgeError::Link(link::LinkError::Zenoh(e.to_string()));
    let back = session.declare_subscriber(k.key("pong")).with(FifoChannel::new(16)).wait().map_err(z)?;
    let out = session.declare_publisher(k.key("ping")).express(true).wait().map_err(z)?;
    let mut l = Latency::new();
    // A few unmeasured round trips first: the route is set up on the first.
    let start = Instant::now();
    for n in 0..pings + 5 {
        let t = now_ns();
        out.put(t.to_le_bytes().to_vec()).wait().map_err(z)?;
        let deadline = Instant::now() + Duration::from_millis(500);
        while let Ok(Some(s)) = back.recv_deadline(deadline) {
            if s.payload().to_bytes().as_ref() == t.to_le_bytes() {
                if n >= 5 {
                    l.record(safeswarm_os::clock::Nanos(now_ns() - t));
                }
                break;
            }
        }
        if start.elapsed() > Duration::from_secs(30) || signals::requested().is_some() {
            break;
        }
        std::thread::sleep(Duration::from_micros(500));
    }
    Ok(Floor { pings: l.len(), round_trip: l.percentiles().into() })
}

/// Host A's static data as host B's agents read it: this bridge is their
/// world (its pid), the scenario is the local copy, and they wake on the
/// events this bridge relays (host A's wake segment is not on this host).
pub(crate) fn local_info(info: RunInfo, path: &std::path::Path) -> Result<RunInfo, BridgeError> {
    let mut info = safeswarm_wire::run_info::on_events(info);
    let p = path.to_str().ok_or_else(|| BridgeError::Ipc("the run directory is not UTF-8".into()))?.as_bytes();
    if p.len() > PATH_CAPACITY {
        return Err(BridgeError::Ipc(format!("{} is longer than {PATH_CAPACITY} bytes", path.display())));
    }
    info.world_pid = std::process::id();
    info.path = [0; PATH_CAPACITY];
    info.path[..p.len()].copy_from_slice(p);
    info.path_len = p.len() as u32;
    Ok(info)
}

/// The services host B's bridge creates (the world's part).
pub(crate) struct Services {
    pub(crate) info: PortFactory<ipc::Service, RunInfo, ()>,
    _keep: Vec<Box<dyn std::any::Any>>,
}

impl Services {
    /// The static data, the truth and, for each of `ids`, sensing and commands.
    pub(crate) fn create(
        node: &iceoryx2::node::Node<ipc::Service>,
        run: &RunName,
        ids: &[usize],
    ) -> Result<Self, BridgeError> {
        let e = |e: services::ServiceError| BridgeError::Ipc(e.to_string());
        let info = services::info(node, run, Access::Create).map_err(e)?;
        let mut keep: Vec<Box<dyn std::any::Any>> = Vec::new();
        for &i in ids {
            keep.push(Box::new(services::sensing(node, run, i, Access::Create).map_err(e)?));
            keep.push(Box::new(services::command(node, run, i, Access::Create).map_err(e)?));
            let (s, c) = (services::sensing_event(i), services::command_event(i));
            keep.push(Box::new(
                services::event(node, run, &s, services::SENSING_LISTENERS, Access::Create).map_err(e)?,
            ));
            keep.push(Box::new(
                services::event(node, run, &c, services::COMMAND_LISTENERS, Access::Create).map_err(e)?,
            ));
        }
        keep.push(Box::new(services::truth(node, run, Access::Create).map_err(e)?));
        let t = services::event(node, run, services::TRUTH_EVENT, services::TRUTH_LISTENERS, Access::Create);
        keep.push(Box::new(t.map_err(e)?));
        Ok(Self { info, _keep: keep })
    }
}

/// Down: this host's sensing batches from Zenoh to its agents (every one
/// in lockstep, the newest in real time: [`Inbox`]); a batch that is not
/// this host's (framing, tag, agents) is dropped whole, the first one said.
fn sensing_down(
    session: &zenoh::Session,
    k: &Keys,
    o: &Join,
    (host, lockstep): (&ThisHost, bool),
    stop: &AtomicBool,
    stamped: &Stamped,
) -> Result<(), BridgeError> {
    let node = ports::node(&o.local, "bridge-down")?;
    let outs = o.ids.iter().map(|&i| ports::sensing_out(&node, &o.local, i)).collect::<Result<Vec<_>, _>>()?;
    let sub = Inbox::declare(session, k.sensing_batch(host.number), o.ids.len(), lockstep)?;
    let from = batch::Origin { host: host.number, key: &host.key, agents: &o.ids };
    let mut refused = 0u64;
    while !stop.load(Ordering::SeqCst) {
        let Some(sample) = sub.recv_timeout(POLL) else { continue };
        let t2 = now_ns();
        let (t1, samples) = match batch::decode_sensing(&sample.payload().to_bytes(), &from) {
            Ok(v) => v,
            Err(e) => {
                refused += 1;
                if refused == 1 {
                    eprintln!("safeswarm-bridge: dropped a sensing batch: {e}");
                }
                continue;
            }
        };
        for (i, s) in samples {
            let Some(j) = o.ids.iter().position(|&x| x == i) else { continue };
            if s.kind == SensingKind::Tick as u32
                && let Ok(mut v) = stamped.lock()
            {
                v[j] = Some((s.tick, Stamps { sent: s.sent_ns, t1, t2, t3: 0 }));
            }
            let _ = outs[j].publisher.send_copy(s);
            let _ = outs[j].wake.notify();
        }
    }
    Ok(())
}

/// Down: truth samples from Zenoh to host B's monitors.
pub(crate) fn truth_down(
    session: &zenoh::Session,
    k: &Keys,
    run: &RunName,
    entries: usize,
    stop: &AtomicBool,
) -> Result<(), BridgeError> {
    let z = |e: zenoh::Error| BridgeError::Link(link::LinkError::Zenoh(e.to_string()));
    let node = ports::node(run, "bridge-truth")?;
    let out = ports::truth_out(&node, run, entries)?;
    let sub = session.declare_subscriber(k.key("t")).with(RingChannel::new(link::TRUTH_RING)).wait().map_err(z)?;
    while !stop.load(Ordering::SeqCst) {
        let Ok(Some(sample)) = sub.recv_timeout(POLL) else { continue };
        let Some((h, e)) = wire::decode_truth(&sample.payload().to_bytes(), entries) else { continue };
        let Ok(loan) = out.publisher.loan_slice_uninit(e.len()) else { continue };
        let mut loan = loan.write_from_fn(|j| e[j]);
        *loan.user_header_mut() = h;
        let _ = loan.send();
        let _ = out.wake.notify();
    }
    Ok(())
}
