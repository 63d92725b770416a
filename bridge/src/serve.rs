//! Host A's bridge (`safeswarm-bridge serve`, started by `world run
//! --listen --remote`): it stands in for the remote agents on the world's
//! services. Up: the world's sensing samples go out over Zenoh as one
//! batch per joined host and tick ([`crate::serve_batches`]), the truth
//! samples as they are published; down: each host's command batch comes
//! back, is checked, and its commands are published on their agents'
//! command services, stamped for the link's figures ([`crate::clock`]).

use std::io::Write as _;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use iceoryx2::prelude::{CallbackProgression, ipc};
use safeswarm_os::clock::now_ns;
use safeswarm_os::signals;
use safeswarm_wire::RunName;
use safeswarm_wire::auth::Key;
use safeswarm_wire::messages::{Mode, RunInfo, SensingKind, TruthKind};
use safeswarm_wire::services::{self, Access};
use safeswarm_wire::world_watch::WorldWatch;
use zenoh::Wait as _;
use zenoh::handlers::FifoChannel;
use zenoh::qos::CongestionControl;

use crate::claims::Claims;
use crate::clock::LinkStats;
use crate::link::{self, Keys, Role};
use crate::ports;
use crate::serve_batches::{CommandsIn, SensingOut};
use crate::wire::{self, Floor, Hello};
use crate::{BridgeError, POLL};

/// How long the bridge waits for the world's static data.
const INFO_TIMEOUT: Duration = Duration::from_secs(10);
/// Longest the bridge waits, once every remote agent's stop went, for its
/// peers to leave [ms] (default 2000: within the 3 s the world gives its
/// bridge to end, `BRIDGE_GRACE` of world/src/runtime/hosts.rs). A joined
/// host leaves once its agents have exited, so its stops have arrived; a
/// watcher once its monitor is done.
const DEPART: Duration = Duration::from_millis(2000);
/// How often the bridge looks whether its peers have left [ms] (default 10).
const DEPART_POLL: Duration = Duration::from_millis(10);

/// What `serve` is told.
#[derive(Debug, Clone)]
pub struct Serve {
    /// The run.
    pub run: RunName,
    /// `tcp/HOST:PORT` to listen on.
    pub listen: String,
    /// The agents that run elsewhere.
    pub ids: Vec<usize>,
    /// Write the link's figures here (JSON) at the end.
    pub stats: Option<PathBuf>,
    /// How the link is secured.
    pub security: link::Security,
}

/// Runs host A's bridge until every remote agent was sent its stop, the
/// world is gone, or a signal arrives.
///
/// # Errors
/// The keys, the run's services or the link fail.
pub fn serve(o: &Serve) -> Result<(), BridgeError> {
    let keys = read_keys(&o.ids)?;
    let node = ports::node(&o.run, "bridge")?;
    let info = static_data(&node, &o.run)?;
    let path = info.path().ok_or_else(|| BridgeError::Ipc("the run's scenario path is not UTF-8".into()))?;
    let scenario = std::fs::read_to_string(path).map_err(|e| BridgeError::Ipc(format!("reading {path}: {e}")))?;
    let hello = Hello {
        info: safeswarm_wire::plain::bytes_of(&info).to_vec(),
        scenario,
        remote: o.ids.clone(),
        keys: Vec::new(),
        host: None,
    };
    let link = link::open(Role::Listen, &o.listen, &o.security, &o.run)?;
    let session = link.session.clone();
    let watchers = link.watch.clone().unwrap_or_else(|| session.clone());
    let k = Keys::new(&o.run);
    let floor = Arc::new(Mutex::new(None));
    let claims = Arc::new(Mutex::new(Claims::new(&o.ids, &keys)));
    let _side = answer(&session, &k, &hello, &claims, &floor)?;
    let _watch_side = answer_watch(&watchers, &k, &hello)?;
    // The world waits for this line (`READY_LINE` of world/src/runtime/hosts.rs).
    println!("link up");
    let stop = Arc::new(AtomicBool::new(false));
    let down = {
        let (session, k, run, ids, stop) = (session.clone(), k.clone(), o.run.clone(), o.ids.clone(), stop.clone());
        let commands = CommandsIn::new(&claims);
        std::thread::spawn(move || commands_down(&session, &k, &run, &ids, commands, &stop))
    };
    let lockstep = Mode::from_wire(info.mode) == Some(Mode::Lockstep);
    let sensing = SensingOut::new(&o.ids, &claims, lockstep);
    let up = forward_up(&node, (&session, link.watch.as_ref()), &k, o, &info, sensing);
    stop.store(true, Ordering::SeqCst);
    let stats = down.join().map_err(|_| BridgeError::Ipc("the command thread panicked".into()))??;
    let floor = floor.lock().ok().and_then(|f| f.clone());
    write_stats(o.stats.as_ref(), &stats.report(floor, crate::refused::counts()))?;
    link.close();
    up
}

/// The remote agents' keys, one after the other on stdin (unbuffered: the
/// world writes them all at once, then closes its end).
fn read_keys(ids: &[usize]) -> Result<Vec<Key>, BridgeError> {
    use std::os::fd::FromRawFd as _;
    // SAFETY: isatty only inspects the descriptor.
    if unsafe { libc::isatty(libc::STDIN_FILENO) } == 1 {
        return Err(BridgeError::Keys("stdin is a terminal: `serve` is started by `world run --remote`".into()));
    }
    // SAFETY: fd 0 stays open for the process's life; ManuallyDrop never closes it.
    let stdin = std::mem::ManuallyDrop::new(unsafe { std::fs::File::from_raw_fd(libc::STDIN_FILENO) });
    ids.iter().map(|&i| Key::read_from(&*stdin).map_err(|e| BridgeError::Keys(format!("agent {i}: {e}")))).collect()
}

/// The run's static data (history 1), waiting for it a bounded time.
fn static_data(node: &iceoryx2::node::Node<ipc::Service>, run: &RunName) -> Result<RunInfo, BridgeError> {
    let s = services::info(node, run, Access::Open).map_err(|e| BridgeError::Ipc(e.to_string()))?;
    let sub = s.subscriber_builder().create().map_err(|e| BridgeError::Ipc(format!("info: {e:?}")))?;
    let start = Instant::now();
    loop {
        if let Ok(Some(sample)) = sub.receive() {
            return Ok(*sample.payload());
        }
        if start.elapsed() > INFO_TIMEOUT || signals::requested().is_some() {
            return Err(BridgeError::Ipc(format!("no static data from the world of run {run}")));
        }
        std::thread::sleep(Duration::from_millis(2));
    }
}

/// What host A answers on its own, in Zenoh's threads: a join's hello
/// (static data, scenario and the keys of the agents it takes,
/// [`Claims`]), a watcher's (no keys), the ping of the raw floor, the
/// floor's result; and the liveliness token host B watches.
fn answer(
    session: &zenoh::Session,
    k: &Keys,
    hello: &Hello,
    claims: &Arc<Mutex<Claims>>,
    floor: &Arc<Mutex<Option<Floor>>>,
) -> Result<Vec<Box<dyn std::any::Any>>, BridgeError> {
    let z = |e: zenoh::Error| BridgeError::Link(link::LinkError::Zenoh(e.to_string()));
    let q = {
        let (hello, claims) = (hello.clone(), claims.clone());
        session
            .declare_queryable(k.key("hello"))
            .callback(move |q| answer_join(&q, &hello, &claims))
            .wait()
            .map_err(z)?
    };
    let pong = session.declare_publisher(k.key("pong")).express(true).wait().map_err(z)?;
    let ping = session
        .declare_subscriber(k.key("ping"))
        .callback(move |s| {
            let _ = pong.put(s.payload().to_bytes().into_owned()).wait();
        })
        .wait()
        .map_err(z)?;
    let f = floor.clone();
    let got = session
        .declare_subscriber(k.key("floor"))
        .callback(move |s| {
            if let (Ok(v), Ok(mut slot)) = (serde_json::from_slice::<Floor>(&s.payload().to_bytes()), f.lock()) {
                *slot = Some(v);
            }
        })
        .wait()
        .map_err(z)?;
    let token = session.liveliness().declare_token(k.key("serve")).wait().map_err(z)?;
    Ok(vec![Box::new(q), Box::new(ping), Box::new(got), Box::new(token)])
}

/// What host A answers watchers (on a TLS link, on their own session,
/// which holds nothing else): the run without the agents' keys, and the
/// liveliness token they watch.
fn answer_watch(session: &zenoh::Session, k: &Keys, hello: &Hello) -> Result<Vec<Box<dyn std::any::Any>>, BridgeError> {
    let z = |e: zenoh::Error| BridgeError::Link(link::LinkError::Zenoh(e.to_string()));
    let body = serde_json::to_vec(hello).map_err(|e| BridgeError::Ipc(e.to_string()))?;
    let w = session
        .declare_queryable(k.key("watch"))
        .callback(move |q| {
            let _ = q.reply(q.key_expr().clone(), body.clone()).wait();
        })
        .wait()
        .map_err(z)?;
    let token = session.liveliness().declare_token(k.key("serve")).wait().map_err(z)?;
    Ok(vec![Box::new(w), Box::new(token)])
}

/// A join's hello: the keys of the agents it takes, or its refusal
/// (counted and logged).
fn answer_join(q: &zenoh::query::Query, hello: &Hello, claims: &Mutex<Claims>) {
    let payload = q.payload().map(|p| p.to_bytes().into_owned()).unwrap_or_default();
    let Ok(mut c) = claims.lock() else { return };
    match c.claim(&payload) {
        Ok(got) => {
            let keys = got.keys.iter().map(|(i, key)| (*i, wire::hex(key.bytes()))).collect();
            let host = Some((got.host, wire::hex(&got.host_key)));
            if let Ok(body) = serde_json::to_vec(&Hello { keys, host, ..hello.clone() }) {
                let _ = q.reply(q.key_expr().clone(), body).wait();
            }
        }
        Err(r) => {
            crate::refused::join();
            eprintln!("safeswarm-bridge: refused a join: {r}");
            let _ = q.reply_err(r.to_string()).wait();
        }
    }
}

/// Up: sensing and truth samples to Zenoh as the world publishes them
/// (the truth to the watchers' session too, when it is another), until
/// every remote agent's stop is forwarded and its peers have left
/// ([`await_departure`]), a termination signal, or the world is gone.
fn forward_up(
    node: &iceoryx2::node::Node<ipc::Service>,
    (session, watchers): (&zenoh::Session, Option<&zenoh::Session>),
    k: &Keys,
    o: &Serve,
    info: &RunInfo,
    mut outs: SensingOut,
) -> Result<(), BridgeError> {
    let ins = o.ids.iter().map(|&i| ports::sensing_in(node, &o.run, i)).collect::<Result<Vec<_>, _>>()?;
    let truth = ports::truth_in(node, &o.run)?;
    let truth_sessions: Vec<&zenoh::Session> = std::iter::once(session).chain(watchers).collect();
    let truth_outs = truth_publishers(&truth_sessions, k)?;
    let ipc_error = |e: &dyn std::fmt::Debug| BridgeError::Ipc(format!("{e:?}"));
    let waitset = signals::waitset().create::<ipc::Service>().map_err(|e| ipc_error(&e))?;
    let mut guards = Vec::with_capacity(ins.len() + 1);
    for s in &ins {
        guards.push(waitset.attach_notification(&s.wake).map_err(|e| ipc_error(&e))?);
    }
    guards.push(waitset.attach_notification(&truth.wake).map_err(|e| ipc_error(&e))?);
    let config = o.run.config().map_err(|e| BridgeError::Ipc(e.to_string()))?;
    // A pidfd on the world, one poll(2) a look: this thread carries every
    // remote agent's sample, and a scan of the node registry (what it did
    // every 50 ms) delayed a tick's batch by 100-400 µs each time.
    let mut world = WorldWatch::find(&config);
    world.pin(&config, info.world_pid);
    let mut stopped = vec![false; ins.len()];
    let mut last_alive = Instant::now();
    let mut wait = POLL;
    loop {
        let _ = waitset.wait_and_process_once_with_timeout(|_| CallbackProgression::Continue, wait);
        if signals::requested().is_some() {
            return Ok(());
        }
        take_sensing(&ins, &mut outs, &mut stopped);
        wait = outs.flush(session, k)?;
        forward_truth(&truth, &truth_sessions, &truth_outs, k);
        if stopped.iter().all(|s| *s) {
            await_departure(&truth_sessions);
            return Ok(());
        }
        if last_alive.elapsed() >= POLL {
            last_alive = Instant::now();
            if !world.alive(&config, Some(info.world_pid)) {
                return Err(BridgeError::WorldGone(o.run.to_string()));
            }
        }
    }
}

/// Until no peer is left on `sessions` (so nothing sent to them is still
/// on its way when the link closes), [`DEPART`] at most, or a signal.
fn await_departure(sessions: &[&zenoh::Session]) {
    let start = Instant::now();
    while start.elapsed() < DEPART && signals::requested().is_none() {
        if sessions.iter().all(|s| s.info().peers_zid().wait().next().is_none()) {
            return;
        }
        std::thread::sleep(DEPART_POLL);
    }
}

/// One truth publisher per session (the run's, and the watchers' when it
/// is another); a congested link drops a sample.
fn truth_publishers(
    sessions: &[&zenoh::Session],
    k: &Keys,
) -> Result<Vec<zenoh::pubsub::Publisher<'static>>, BridgeError> {
    let z = |e: zenoh::Error| BridgeError::Link(link::LinkError::Zenoh(e.to_string()));
    let mut outs = Vec::with_capacity(2);
    for s in sessions {
        let p = s.declare_publisher(k.key("t")).congestion_control(CongestionControl::Drop).express(true);
        outs.push(p.wait().map_err(z)?);
    }
    Ok(outs)
}

/// The sensing samples waiting, each offered to its host's batch; an
/// agent's stop marked in `stopped`.
fn take_sensing(ins: &[ports::SensingIn], outs: &mut SensingOut, stopped: &mut [bool]) {
    for (j, s) in ins.iter().enumerate() {
        let _ = s.wake.try_wait(|_| {});
        while let Ok(Some(sample)) = s.sub.receive() {
            let msg = *sample.payload();
            stopped[j] |= msg.kind == SensingKind::Stop as u32;
            outs.offer(j, msg, Instant::now());
        }
    }
}

/// The truth samples waiting, to every session's watchers (the run's
/// `End` with `Block`: it must reach the monitors).
fn forward_truth(
    truth: &ports::TruthIn,
    sessions: &[&zenoh::Session],
    outs: &[zenoh::pubsub::Publisher<'_>],
    k: &Keys,
) {
    let _ = truth.wake.try_wait(|_| {});
    while let Ok(Some(sample)) = truth.sub.receive() {
        let bytes = wire::encode_truth(sample.user_header(), sample.payload());
        if TruthKind::from_wire(sample.user_header().kind) == Some(TruthKind::End) {
            for s in sessions {
                let _ = s.put(k.key("t"), bytes.clone()).congestion_control(CongestionControl::Block).wait();
            }
        } else {
            for p in outs {
                let _ = p.put(bytes.clone()).wait();
            }
        }
    }
}

/// Down: the remote agents' commands from Zenoh onto their services, in
/// the order they arrive: each host's batches, checked ([`CommandsIn`]);
/// anything else on `c/**` is refused and counted.
fn commands_down(
    session: &zenoh::Session,
    k: &Keys,
    run: &RunName,
    ids: &[usize],
    mut batches: CommandsIn,
    stop: &AtomicBool,
) -> Result<LinkStats, BridgeError> {
    let z = |e: zenoh::Error| BridgeError::Link(link::LinkError::Zenoh(e.to_string()));
    let node = ports::node(run, "bridge-down")?;
    let outs = ids.iter().map(|&i| ports::command_out(&node, run, i)).collect::<Result<Vec<_>, _>>()?;
    let sub = session
        .declare_subscriber(k.key("c/**"))
        .with(FifoChannel::new(link::COMMAND_FIFO * ids.len().max(1)))
        .wait()
        .map_err(z)?;
    let mut stats = LinkStats::default();
    while !stop.load(Ordering::SeqCst) {
        let Ok(Some(sample)) = sub.recv_timeout(POLL) else { continue };
        let key = sample.key_expr().as_str();
        let got = k.host_of(key).map(|h| batches.open(h, &sample.payload().to_bytes()));
        let commands = match got {
            Some(Ok(c)) => c,
            Some(Err(e)) => {
                refuse(key, &e.to_string());
                continue;
            }
            None => {
                refuse(key, "not a command batch");
                continue;
            }
        };
        stats.batches += 1;
        for (i, st, c) in commands {
            let Some(j) = ids.iter().position(|&x| x == i) else { continue };
            let _ = outs[j].publisher.send_copy(c);
            let t4 = now_ns();
            let _ = outs[j].done.notify();
            stats.record(st, t4);
        }
    }
    Ok(stats)
}

/// Counts a refused message on `key`; says the first one.
fn refuse(key: &str, why: &str) {
    if crate::refused::message() {
        eprintln!("safeswarm-bridge: refused a message on {key} ({why})");
    }
}

fn write_stats(path: Option<&PathBuf>, r: &crate::clock::Report) -> Result<(), BridgeError> {
    let json = serde_json::to_string_pretty(r).map_err(|e| BridgeError::Ipc(e.to_string()))?;
    let p = |x: &wire::Figures| format!("p50 {:.0} / p99 {:.0} / max {:.0} µs", x.p50, x.p99, x.max);
    eprintln!("safeswarm-bridge: added round trip {} ({} commands)", p(&r.added_round_trip), r.commands);
    eprintln!("safeswarm-bridge: link round trip {}", p(&r.link_round_trip));
    if let Some(f) = &r.floor {
        eprintln!("safeswarm-bridge: raw Zenoh floor {} ({} pings)", p(&f.round_trip), f.pings);
    }
    if let Some(path) = path {
        let mut f = std::fs::File::create(path).map_err(|e| BridgeError::Stats { path: path.clone(), source: e })?;
        f.write_all(json.as_bytes()).map_err(|e| BridgeError::Stats { path: path.clone(), source: e })?;
    }
    Ok(())
}
