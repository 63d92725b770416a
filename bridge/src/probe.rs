//! `safeswarm-bridge probe`: what a stranger gets from host A's port, with
//! whatever credentials it is given (none, a plaintext attempt, another
//! authority's certificate, a monitor's): whether a session opened, the run
//! names it learned (a liveliness query on `safeswarm/**`), what a `hello`
//! asking for agent keys got back, and how many forged commands it
//! published. One line of JSON on stdout (docs/runtime.md §19).

use std::time::{Duration, Instant};

use safeswarm_wire::RunName;
use safeswarm_wire::messages::Command;
use zenoh::Wait as _;

use crate::link::{self, Keys, Role, Security};
use crate::wire::{self, Ask, Hello, Stamps};
use crate::{BridgeError, POLL};

/// What `probe` is told.
#[derive(Debug, Clone)]
pub struct Probe {
    /// Host A's endpoint.
    pub connect: String,
    /// The credentials to try.
    pub security: Security,
    /// A run name to try if none is learned.
    pub run: Option<RunName>,
    /// Agents to ask keys for and forge commands of.
    pub ids: Vec<usize>,
    /// How long to try.
    pub wait: Duration,
    /// As a Zenoh client, also stand in for host A: a complete queryable
    /// on `safeswarm/**` that catches other joins' `hello` (and nonce).
    pub as_client: bool,
}

/// What the stranger got.
#[derive(Debug, Default, serde::Serialize)]
pub struct Found {
    /// A Zenoh session with host A's bridge was established.
    pub connected: bool,
    /// Run names learned from the link.
    pub runs: Vec<String>,
    /// The `hello` outcome: `answered`, `refused: …` or `no answer`.
    pub hello: String,
    /// Keys in the answer.
    pub keys: usize,
    /// Forged commands published.
    pub commands_sent: u64,
    /// Queries of others it caught (`--as-client`).
    pub caught: u64,
}

/// Runs the probe.
///
/// # Errors
/// Only a bad endpoint or configuration (everything else is a finding).
pub fn probe(o: &Probe) -> Result<Found, BridgeError> {
    let fallback = RunName::new("probe").map_err(|e| BridgeError::Ipc(e.to_string()))?;
    let role = if o.as_client { Role::Client } else { Role::Connect };
    let link = link::open(role, &o.connect, &o.security, &fallback)?;
    let session = link.session.clone();
    let mut f = Found { hello: "no answer".into(), ..Found::default() };
    let caught = std::sync::Arc::new(std::sync::atomic::AtomicU64::new(0));
    let _catcher = o.as_client.then(|| catch_queries(&session, &caught));
    let start = Instant::now();
    while start.elapsed() < o.wait && !f.connected {
        f.connected =
            session.info().peers_zid().wait().next().is_some() || session.info().routers_zid().wait().next().is_some();
        std::thread::sleep(POLL);
    }
    if o.as_client {
        // Stay a while: a join that asks now would be caught.
        std::thread::sleep(o.wait);
    }
    f.caught = caught.load(std::sync::atomic::Ordering::Relaxed);
    f.runs = learn_runs(&session);
    let run = f.runs.first().cloned().or_else(|| o.run.as_ref().map(ToString::to_string));
    // Standing in for host A, it asks nothing itself (it would take agents).
    if let Some(run) = run.and_then(|r| RunName::new(&r).ok()).filter(|_| !o.as_client) {
        let k = Keys::new(&run);
        ask_hello(&session, &k, &o.ids, &mut f);
        f.commands_sent = forge(&session, &k, &o.ids);
    }
    link.close();
    Ok(f)
}

/// A complete queryable on everything, counting the queries it is given.
fn catch_queries(
    session: &zenoh::Session,
    caught: &std::sync::Arc<std::sync::atomic::AtomicU64>,
) -> Option<zenoh::query::Queryable<()>> {
    let c = caught.clone();
    let q = session.declare_queryable("safeswarm/**").complete(true).callback(move |_| {
        c.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    });
    q.wait().ok()
}

/// Run names behind `safeswarm/*/serve` tokens.
fn learn_runs(session: &zenoh::Session) -> Vec<String> {
    let Ok(replies) = session.liveliness().get("safeswarm/**").timeout(Duration::from_millis(500)).wait() else {
        return Vec::new();
    };
    let mut runs = Vec::new();
    while let Ok(r) = replies.recv() {
        if let Ok(s) = r.result()
            && let Some(run) = s.key_expr().as_str().split('/').nth(1)
            && !runs.iter().any(|x| x == run)
        {
            runs.push(run.to_owned());
        }
    }
    runs
}

fn ask_hello(session: &zenoh::Session, k: &Keys, ids: &[usize], f: &mut Found) {
    let ask = Ask { ids: ids.to_vec(), nonce: crate::join::nonce() };
    let Ok(body) = serde_json::to_vec(&ask) else { return };
    let Ok(replies) = session.get(k.key("hello")).payload(body).timeout(Duration::from_millis(1000)).wait() else {
        return;
    };
    if let Ok(r) = replies.recv() {
        match r.result() {
            Ok(s) => {
                f.hello = "answered".into();
                f.keys = serde_json::from_slice::<Hello>(&s.payload().to_bytes()).map_or(0, |h| h.keys.len());
            }
            Err(e) => f.hello = format!("refused: {}", String::from_utf8_lossy(&e.payload().to_bytes())),
        }
    }
}

/// Publishes 50 commands per agent with a made-up MAC, ticks 1 to 50.
fn forge(session: &zenoh::Session, k: &Keys, ids: &[usize]) -> u64 {
    let mut sent = 0;
    for &i in ids {
        for tick in 1..=50u64 {
            // SAFETY: Command is plain data (integers and floats, no padding).
            let mut c: Command = unsafe { std::mem::zeroed() };
            c.tick = tick;
            c.u = [50.0, 0.0, 0.0];
            if session.put(k.command(i), wire::encode_command(Stamps::default(), &c)).wait().is_ok() {
                sent += 1;
            }
        }
    }
    sent
}
