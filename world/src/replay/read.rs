//! Reading a recording for `world replay`: the file's bytes, its
//! [`RunMeta`], and its messages topic by topic, in the order written. The
//! mcap crate (0.26) panics on some corrupt length fields
//! (docs/runtime.md §12): each read here catches that panic and reports
//! the file as unreadable.

use std::collections::BTreeMap;
use std::path::Path;

use mcap::records::Record;
use safeswarm_verify::record_run::{RUN_RECORD, RunMeta};
use serde_json::{Map, Value};

use super::ReplayError;

/// The 8 bytes an MCAP file begins with (the MCAP specification's magic).
const MAGIC: &[u8] = b"\x89MCAP0\r\n";

/// One JSON message of a topic: its object, and its tick.
pub(super) struct Message {
    /// The tick it belongs to.
    pub tick: u64,
    /// Its fields.
    pub fields: Map<String, Value>,
}

/// A recording read whole.
pub(super) struct Recording<'a> {
    /// The file (named in every error).
    pub path: &'a Path,
    /// Its bytes.
    pub bytes: Vec<u8>,
}

impl<'a> Recording<'a> {
    /// Reads `path`; a file that does not begin as an MCAP is bad input.
    pub fn open(path: &'a Path) -> Result<Self, ReplayError> {
        let bytes = std::fs::read(path).map_err(|source| ReplayError::Read { path: path.to_path_buf(), source })?;
        if !bytes.starts_with(MAGIC) {
            return Err(bad(
                path,
                "not an MCAP file (it does not begin with the MCAP magic bytes; a CSV recording carries no scenario)"
                    .into(),
            ));
        }
        Ok(Self { path, bytes })
    }

    /// The recording's [`RUN_RECORD`], checked for its format version.
    pub fn run_meta(&self) -> Result<RunMeta, ReplayError> {
        let found = quietly(|| run_record(&self.bytes)).map_err(|why| bad(self.path, why))?;
        let metadata = found.map_err(|e| bad(self.path, format!("not a readable MCAP file: {e}")))?;
        let metadata = metadata.ok_or(safeswarm_verify::record_run::RunMetaError::Missing);
        metadata
            .and_then(|m| RunMeta::from_metadata(&m))
            .map_err(|source| ReplayError::Meta { path: self.path.to_path_buf(), source })
    }

    /// Runs `f` on the file's bytes, a panic of the MCAP reader caught and
    /// reported as the file being unreadable, naming it.
    pub fn read<T>(&self, f: impl FnOnce(&[u8]) -> Result<T, String>) -> Result<T, ReplayError> {
        // A caught panic leaves nothing half-changed: `f` only reads.
        let run = std::panic::AssertUnwindSafe(|| f(&self.bytes));
        let read = quietly(run).map_err(|why| bad(self.path, why))?;
        read.map_err(|why| bad(self.path, why))
    }
}

fn bad(path: &Path, message: String) -> ReplayError {
    ReplayError::Bad { path: path.to_path_buf(), message }
}

/// The keys of the first [`RUN_RECORD`] metadata record.
fn run_record(bytes: &[u8]) -> mcap::McapResult<Option<BTreeMap<String, String>>> {
    for record in mcap::read::LinearReader::new(bytes)? {
        if let Record::Metadata(m) = record?
            && m.name == RUN_RECORD
        {
            return Ok(Some(m.metadata));
        }
    }
    Ok(None)
}

/// The messages of `topic` with tick ≤ `until`, in the order written, up
/// to the first record that cannot be read (a killed writer's last chunk:
/// [`cut`] says where); a message that is not a JSON object with a tick is
/// an error (an `Err` item).
pub(super) fn topic<'b>(
    bytes: &'b [u8],
    topic: &'b str,
    until: u64,
) -> Result<impl Iterator<Item = Result<Message, String>> + 'b, String> {
    let stream = mcap::MessageStream::new(bytes).map_err(|e| format!("not a readable MCAP file: {e}"))?;
    let read = stream
        .map_while(Result::ok)
        .filter_map(move |m| (m.channel.topic == topic).then(|| message(topic, m.sequence, &m.data)));
    Ok(read.filter(move |m| !matches!(m, Ok(m) if m.tick > until)))
}

/// Where the recording ends in a record that cannot be read, if it does:
/// the messages read before it and the reader's reason (a writer killed
/// before its end, docs/runtime.md §12).
pub(super) fn cut(bytes: &[u8]) -> Result<Option<(usize, String)>, String> {
    let stream = mcap::MessageStream::new(bytes).map_err(|e| format!("not a readable MCAP file: {e}"))?;
    for (n, m) in stream.enumerate() {
        if let Err(e) = m {
            return Ok(Some((n, e.to_string())));
        }
    }
    Ok(None)
}

/// One message's JSON object and its tick.
fn message(topic: &str, sequence: u32, data: &[u8]) -> Result<Message, String> {
    let fields: Map<String, Value> =
        serde_json::from_slice(data).map_err(|e| format!("{topic} message {sequence}: not a JSON object ({e})"))?;
    let tick = fields.get("tick").and_then(Value::as_u64);
    let tick = tick.ok_or_else(|| format!("{topic} message {sequence}: no whole `tick`"))?;
    Ok(Message { tick, fields })
}

/// Runs `f`, a panic caught (and kept off stderr) as the reason it failed.
/// The panic hook is the process's: `world replay` reads before it starts
/// any thread.
fn quietly<T>(f: impl FnOnce() -> T + std::panic::UnwindSafe) -> Result<T, String> {
    let hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    let r = std::panic::catch_unwind(f);
    std::panic::set_hook(hook);
    r.map_err(|panic| {
        let why = panic.downcast_ref::<&str>().copied().or(panic.downcast_ref::<String>().map(String::as_str));
        format!("not a readable MCAP file: the MCAP reader failed ({})", why.unwrap_or("a panic"))
    })
}

/// The recording's last tick: the largest of its `/certificate` messages
/// (one per tick); an error when it has none, or when ticks are missing (a
/// monitor that attached mid-run or lost samples: the replay compares tick
/// by tick from tick 0).
pub(super) fn last_tick(bytes: &[u8]) -> Result<u64, String> {
    let (mut first, mut last, mut count) = (u64::MAX, 0, 0_u64);
    for m in topic(bytes, "/certificate", u64::MAX)? {
        let tick = m?.tick;
        (first, last, count) = (first.min(tick), last.max(tick), count + 1);
    }
    if count == 0 {
        return Err("no /certificate message: the recording holds no tick".to_owned());
    }
    if first != 0 || count != last + 1 {
        return Err(format!(
            "/certificate holds {count} ticks of {first}..={last}: ticks are missing (a monitor that attached \
             mid-run or lost samples); a replay needs every tick from 0"
        ));
    }
    Ok(last)
}

/// Whether the run had a fault (an `/events` message of class "fault": a
/// hung, dead or lying agent whose fallback the scenario alone does not
/// give), so that only its recorded commands can be replayed.
pub(super) fn had_fault(bytes: &[u8]) -> Result<bool, String> {
    for m in topic(bytes, "/events", u64::MAX)? {
        if m?.fields.get("class").and_then(Value::as_str) == Some("fault") {
            return Ok(true);
        }
    }
    Ok(false)
}
