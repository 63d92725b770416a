//! Reading an MCAP recording (`--record FILE.mcap`): its `safeswarm`
//! metadata record (the sidecar's JSON) and the `/agents` and `/certificate`
//! messages, into the same frames as a CSV.
//!
//! A file whose writer was killed (no summary, the last chunk incomplete) is
//! read up to its last complete record, with a warning on stderr; its
//! metadata then comes from the `/agents` channel's start copy
//! ([`safeswarm_verify::record_mcap::START_META_KEY`]).

use std::path::Path;

use mcap::records::Record;
use safeswarm_verify::record_run::{FORMAT_VERSION, RUN_RECORD, SAFESWARM_VERSION};
use serde::Deserialize;

use super::PlotError;
use super::bounds;
use super::meta::Meta;
use super::recording::{AgentRow, Frames, Recording};

/// An `/agents` message (null numbers read as NaN).
#[derive(Deserialize)]
struct AgentMsg {
    tick: i64,
    t: f64,
    agent: i64,
    p: Vec<f64>,
    q: Vec<f64>,
    u: Vec<f64>,
    c: Option<f64>,
    h0: Option<f64>,
    #[serde(rename = "B")]
    barrier: Option<f64>,
    delta_norm: Option<f64>,
    min_d: Option<f64>,
}

/// A `/certificate` message.
#[derive(Deserialize)]
struct TickMsg {
    tick: i64,
    t: f64,
    #[serde(rename = "ln_H")]
    ln_h: Option<f64>,
    certificate_margin: Option<f64>,
}

fn vector(v: &[f64]) -> [f64; 3] {
    std::array::from_fn(|d| v.get(d).copied().unwrap_or(f64::NAN))
}

fn nan(v: Option<f64>) -> f64 {
    v.unwrap_or(f64::NAN)
}

/// Reads the MCAP at `path`: its metadata and its frames.
///
/// mcap 0.26 panics on some corrupt length fields (a record length near
/// `u64::MAX` overflows its arithmetic: the inputs in
/// `monitor/tests/fixtures/fuzz/crashes/`); such a panic is caught and
/// reported as an unreadable file, naming it.
pub(crate) fn load(path: &Path) -> Result<(Meta, Recording), PlotError> {
    let bytes = std::fs::read(path).map_err(|source| PlotError::Io { path: path.to_path_buf(), source })?;
    quietly(|| parse(path, &bytes)).unwrap_or_else(|panic| {
        let why = panic.downcast_ref::<&str>().copied().or(panic.downcast_ref::<String>().map(String::as_str));
        let message = format!("not a readable MCAP file: the MCAP reader failed ({})", why.unwrap_or("a panic"));
        Err(PlotError::Meta { path: path.to_path_buf(), message })
    })
}

/// Runs `f`, catching a panic without the default hook's message on stderr
/// (the caller reports it as the file's error). The hook is the process's:
/// another thread's panic meanwhile would go unprinted (it still panics);
/// `monitor plot` and `monitor view` read their recording before they start
/// any thread.
fn quietly<T>(f: impl FnOnce() -> T + std::panic::UnwindSafe) -> std::thread::Result<T> {
    let hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    let r = std::panic::catch_unwind(f);
    std::panic::set_hook(hook);
    r
}

/// Reads the MCAP `bytes` of `path`.
fn parse(path: &Path, bytes: &[u8]) -> Result<(Meta, Recording), PlotError> {
    let fail = |message: String| PlotError::Meta { path: path.to_path_buf(), message };
    format_version(bytes).map_err(fail)?;
    let meta = match meta_record(bytes).map_err(|e| fail(format!("not a readable MCAP file: {e}")))? {
        Some(m) => Some(m),
        None => start_meta(bytes),
    };
    let meta = meta.ok_or_else(|| fail("no `safeswarm` metadata record (written by `--record FILE.mcap`)".into()))?;
    let meta = Meta::parse(&meta, path)?;
    let mut frames = Frames::new(meta.n_agents);
    let stream = mcap::MessageStream::new(bytes).map_err(|e| fail(format!("not a readable MCAP file: {e}")))?;
    for (read, message) in stream.enumerate() {
        let message = match message {
            Ok(m) => m,
            Err(e) => {
                warn_cut(path, read, &e);
                break;
            }
        };
        let read = match message.channel.topic.as_str() {
            "/agents" => agent_message(&mut frames, &meta, &message.data),
            "/certificate" => tick_message(&mut frames, &message.data),
            _ => Ok(()),
        };
        read.map_err(|e| fail(format!("message {} on {}: {e}", message.sequence, message.channel.topic)))?;
    }
    let rec = frames.done(meta.dim, path, path)?;
    Ok((meta, rec))
}

/// The reading stopped at a record that cannot be read (a file whose
/// writer died: the chunk it was writing): says so, and how much was read.
fn warn_cut(path: &Path, read: usize, e: &mcap::McapError) {
    eprintln!(
        "monitor: warning: {}: the recording ends in an incomplete record after {read} messages ({e}); \
         reading those (a writer killed before its end)",
        path.display()
    );
}

/// Adds an `/agents` message to the frames: its agent one of the
/// recording's, its position and time within the plot bounds.
pub(super) fn agent_message(frames: &mut Frames, meta: &Meta, data: &[u8]) -> Result<(), String> {
    let m: AgentMsg = serde_json::from_slice(data).map_err(|e| e.to_string())?;
    let n = meta.n_agents;
    let a = frames.agent(m.agent).ok_or_else(|| format!("agent id {} outside 0..{n}", m.agent))?;
    let u = vector(&m.u);
    let row = AgentRow {
        p: vector(&m.p),
        q: vector(&m.q),
        u_norm: u[..meta.dim].iter().map(|x| x * x).sum::<f64>().sqrt(),
        figures: [nan(m.c), nan(m.h0), nan(m.barrier), nan(m.delta_norm), m.min_d.unwrap_or(f64::INFINITY)],
    };
    if !row.p.iter().all(|x| bounds::coordinate(*x)) {
        return Err(format!("p {:?} is beyond ±{:e} m", m.p, bounds::MAX_EXTENT));
    }
    if !row.figures.iter().chain(&u).all(|x| bounds::figure(*x)) {
        return Err(format!("a figure (u, c, h0, B, delta_norm, min_d) is beyond ±{:e}", bounds::MAX_FIGURE));
    }
    row.store(frames.at(m.tick, time(m.t)?)?, a);
    frames.agent_rows += 1;
    Ok(())
}

/// Adds a `/certificate` message to the frames.
pub(super) fn tick_message(frames: &mut Frames, data: &[u8]) -> Result<(), String> {
    let m: TickMsg = serde_json::from_slice(data).map_err(|e| e.to_string())?;
    let (ln_h, margin) = (nan(m.ln_h), nan(m.certificate_margin));
    if !bounds::figure(ln_h) || !bounds::figure(margin) {
        return Err(format!("ln_H or certificate_margin is beyond ±{:e}", bounds::MAX_FIGURE));
    }
    let frame = frames.at(m.tick, time(m.t)?)?;
    (frame.ln_h, frame.margin) = (ln_h, margin);
    Ok(())
}

/// A message's time `t`, within the plot bound.
fn time(t: f64) -> Result<f64, String> {
    if bounds::time(t) { Ok(t) } else { Err(format!("t {t:e} is beyond ±{:e} s", bounds::MAX_TIME)) }
}

/// The JSON of the `safeswarm` metadata record, if the file has one before
/// its first unreadable record (a killed writer's file has none).
fn meta_record(bytes: &[u8]) -> mcap::McapResult<Option<String>> {
    for record in mcap::read::LinearReader::new(bytes)? {
        match record {
            Ok(Record::Metadata(m)) if m.name == "safeswarm" => return Ok(m.metadata.get("meta").cloned()),
            Ok(_) => {}
            Err(_) => return Ok(None),
        }
    }
    Ok(None)
}

/// Refuses a recording of a format this build does not know: its
/// `safeswarm.run` record names a version other than 1 to
/// [`FORMAT_VERSION`] (a newer build's). A file without the record is of
/// format 1, whose channels this reader reads alike.
fn format_version(bytes: &[u8]) -> Result<(), String> {
    let Ok(reader) = mcap::read::LinearReader::new(bytes) else {
        return Ok(());
    };
    let run = reader.map_while(Result::ok).find_map(|r| match r {
        Record::Metadata(m) if m.name == RUN_RECORD => Some(m.metadata),
        _ => None,
    });
    let Some(run) = run else { return Ok(()) };
    let version = run.get("format_version").map_or("", String::as_str);
    match version.parse::<u32>() {
        Ok(v) if (1..=FORMAT_VERSION).contains(&v) => Ok(()),
        _ => Err(format!(
            "the recording is of recording format {version:?} (written by safeswarm {}); this build (safeswarm \
             {SAFESWARM_VERSION}) reads formats 1 to {FORMAT_VERSION}",
            run.get("safeswarm_version").map_or("?", String::as_str)
        )),
    }
}

/// The metadata as at the start, from the channel of the first message that
/// carries it (the writer puts it on `/agents`, the first message of a tick).
fn start_meta(bytes: &[u8]) -> Option<String> {
    let key = safeswarm_verify::record_mcap::START_META_KEY;
    mcap::MessageStream::new(bytes).ok()?.map_while(Result::ok).find_map(|m| m.channel.metadata.get(key).cloned())
}
