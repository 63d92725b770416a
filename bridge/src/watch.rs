//! A monitor's own bridge (`safeswarm-bridge watch`, started by `monitor
//! --connect`; docs/runtime.md §21): it asks host A's bridge for the run
//! without the agents' keys (static data and scenario only), creates the
//! static data and truth services in a namespace of this host's own, and
//! mirrors the truth samples down. It sends nothing up but its query and
//! its liveliness subscription: a monitor through it only reads, as a local
//! one does. It prints one line on stdout once the run's data is there, and
//! runs until a signal (its monitor is done), its monitor is gone, or host
//! A's bridge was gone longer than the link timeout.

use std::io::Write as _;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::update_connections::UpdateConnections as _;
use iceoryx2::prelude::ipc;
use safeswarm_host::Namespace;
use safeswarm_os::signals;
use safeswarm_wire::RunName;
use safeswarm_wire::messages::RunInfo;
use zenoh::sample::SampleKind;

use crate::join::{self, ScenarioCopy, Services};
use crate::link::{self, Keys, Role};
use crate::{BridgeError, POLL};

/// What `watch` is told.
#[derive(Debug, Clone)]
pub struct Watch {
    /// The run, as host A names it.
    pub run: RunName,
    /// This host's namespace for the mirrored truth (the monitor attaches to it).
    pub local: RunName,
    /// `tcp/HOST:PORT` of host A's bridge.
    pub connect: String,
    /// Waiting for host A's bridge to answer.
    pub connect_timeout: Duration,
    /// How long host A's bridge may be gone before this bridge stops.
    pub link_timeout: Duration,
    /// How the link is secured.
    pub security: link::Security,
}

/// Mirrors the run's truth until a signal, the parent's exit, or a lost link.
///
/// # Errors
/// Host A does not answer, its data is bad, the namespace is taken, or the
/// link was lost for longer than the link timeout.
pub fn watch(o: &Watch) -> Result<(), BridgeError> {
    // SAFETY: getppid has no preconditions.
    let parent = unsafe { libc::getppid() };
    ScenarioCopy::remove_stale(&o.local);
    let link = link::open(Role::Connect, &o.connect, &o.security, &o.local)?;
    let k = Keys::new(&o.run);
    let result = mirror(o, &link.session, &k, parent);
    link.close();
    result
}

fn mirror(o: &Watch, session: &zenoh::Session, k: &Keys, parent: libc::pid_t) -> Result<(), BridgeError> {
    let hello = join::fetch_hello(session, k, "watch", None, o.connect_timeout)?;
    let info: RunInfo = safeswarm_wire::plain::from_bytes(&hello.info)
        .ok_or_else(|| BridgeError::Ipc("host A's static data has the wrong size".into()))?;
    let namespace = Namespace::acquire(&o.local).map_err(BridgeError::local_namespace)?;
    let scenario = ScenarioCopy::write(&o.local, &hello.scenario)?;
    let info = join::local_info(info, &scenario.0)?;
    let entries = (info.n_agents + info.n_obstacles) as usize;
    let services = Services::create(namespace.node(), &o.local, &[])?;
    let info_out = services.info.publisher_builder().create().map_err(|e| BridgeError::Ipc(format!("info: {e:?}")))?;
    info_out.send_copy(info).map_err(|e| BridgeError::Ipc(format!("info: {e:?}")))?;
    let stop = Arc::new(AtomicBool::new(false));
    let down = {
        let (s, k, local, stop) = (session.clone(), k.clone(), o.local.clone(), stop.clone());
        std::thread::spawn(move || join::truth_down(&s, &k, &local, entries, &stop))
    };
    // The monitor waits for this line before it attaches.
    let said =
        writeln!(std::io::stdout(), "run {} mirrored as {}", o.run, o.local).and_then(|()| std::io::stdout().flush());
    let result = match said {
        Ok(()) => follow(session, k, o, &info_out, parent),
        Err(e) => Err(BridgeError::Ipc(format!("telling the monitor: {e}"))),
    };
    stop.store(true, Ordering::SeqCst);
    let down = down.join().map_err(|_| BridgeError::Ipc("the truth thread panicked".into()));
    drop((info_out, services, scenario));
    let left = namespace.release(Duration::from_millis(500));
    if !left.is_empty() {
        eprintln!("safeswarm-bridge: processes {left:?} of run {} still attached", o.local);
    }
    result.and(down?)
}

/// Until a signal, the parent's exit or a lost link: keeps the static data
/// offered to a monitor that subscribes late, and watches host A's bridge.
fn follow(
    session: &zenoh::Session,
    k: &Keys,
    o: &Watch,
    info: &Publisher<ipc::Service, RunInfo, ()>,
    parent: libc::pid_t,
) -> Result<(), BridgeError> {
    let peer = link::serve_presence(session, k)?;
    let mut lost_since: Option<Instant> = None;
    loop {
        if let Ok(Some(s)) = peer.recv_timeout(POLL) {
            lost_since = match s.kind() {
                SampleKind::Delete => Some(Instant::now()),
                SampleKind::Put => None,
            };
        }
        // SAFETY: getppid has no preconditions.
        if signals::requested().is_some() || unsafe { libc::getppid() } != parent {
            return Ok(());
        }
        let _ = info.update_connections();
        if lost_since.is_some_and(|t| t.elapsed() > o.link_timeout) {
            return Err(BridgeError::LinkLost(o.link_timeout));
        }
    }
}
