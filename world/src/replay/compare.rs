//! Two recordings compared message by message, topic by topic: the first
//! tick where an agent's state or control, the certificate, the obstacles
//! or an event differ, and which field, with both values.

use serde_json::{Map, Value};

use super::read::{self, Message};

/// The topics compared, in the order a tie (one tick) is reported.
const TOPICS: [&str; 4] = ["/agents", "/certificate", "/obstacles", "/events"];

/// Where the replay first differs from the recording.
#[derive(Debug, Clone, PartialEq)]
pub struct Difference {
    /// The tick.
    pub tick: u64,
    /// The topic of the message (`/agents`, `/certificate`, `/obstacles`, `/events`).
    pub topic: &'static str,
    /// Whose message: `agent 3`, `the certificate`, `the obstacles`, an event's kind.
    pub subject: String,
    /// The field (`p`, `u`, `certificate_margin`, …; `message` when one side has none).
    pub field: String,
    /// The recording's value (JSON).
    pub recorded: String,
    /// The replay's value (JSON).
    pub replayed: String,
}

/// What the comparison saw.
#[derive(Debug, Clone, PartialEq)]
pub struct Compared {
    /// Ticks compared (the recording's `/certificate` messages up to the end).
    pub ticks: u64,
    /// The first difference, if any.
    pub first: Option<Difference>,
}

/// Compares `recorded` with `replayed` up to tick `until`; `faults`: whether
/// the world's fault events count (not when the commands were replayed:
/// a replay has no late or dead agent).
///
/// # Errors
/// A message of either file cannot be read (the reason; the replay's own
/// file is named as such).
pub(super) fn compare(recorded: &[u8], replayed: &[u8], until: u64, faults: bool) -> Result<Compared, String> {
    let mut first: Option<Difference> = None;
    let mut ticks = 0;
    for topic in TOPICS {
        let mut theirs = read::topic(recorded, topic, until)?.filter(|m| faults || !is_fault(m));
        let mut ours = read::topic(replayed, topic, until)
            .map_err(|e| format!("the replay's own recording: {e}"))?
            .filter(|m| faults || !is_fault(m));
        let mut n = 0;
        let found = loop {
            let (a, b) = (
                theirs.next().transpose()?,
                ours.next().transpose().map_err(|e| format!("the replay's own recording: {e}"))?,
            );
            let d = match (a, b) {
                (None, None) => break None,
                (a, b) => differ(topic, a.as_ref(), b.as_ref()),
            };
            n += 1;
            if let Some(d) = d {
                break Some(d);
            }
        };
        if topic == "/certificate" {
            ticks = n;
        }
        if let Some(d) = found
            && first.as_ref().is_none_or(|f| d.tick < f.tick)
        {
            first = Some(d);
        }
    }
    Ok(Compared { ticks, first })
}

fn is_fault(m: &Result<Message, String>) -> bool {
    matches!(m, Ok(m) if m.fields.get("class").and_then(Value::as_str) == Some("fault"))
}

/// The first field where two messages of `topic` differ (one missing: the
/// whole message).
fn differ(topic: &'static str, a: Option<&Message>, b: Option<&Message>) -> Option<Difference> {
    let (subject, tick) = match (a, b) {
        (Some(m), _) | (None, Some(m)) => (subject(topic, &m.fields), m.tick),
        (None, None) => return None,
    };
    let diff = |field: &str, recorded: String, replayed: String| Difference {
        tick,
        topic,
        subject: subject.clone(),
        field: field.to_owned(),
        recorded,
        replayed,
    };
    let (a, b) = match (a, b) {
        (Some(a), Some(b)) => (a, b),
        (a, _) => {
            let (has, none) = ("a message".to_owned(), "none".to_owned());
            return Some(if a.is_some() { diff("message", has, none) } else { diff("message", none, has) });
        }
    };
    first_field(&a.fields, &b.fields).map(|(field, x, y)| diff(&field, show(x), show(y)))
}

/// The fields looked at first: the state, then the control.
const FIRST: [&str; 4] = ["p", "q", "u", "u_nominal"];

/// The first key whose values differ, with both values: the state and the
/// control first ([`FIRST`]), then the rest in key order.
fn first_field<'m>(
    a: &'m Map<String, Value>,
    b: &'m Map<String, Value>,
) -> Option<(String, Option<&'m Value>, Option<&'m Value>)> {
    let rest = a.keys().chain(b.keys().filter(|k| !a.contains_key(*k))).map(String::as_str);
    FIRST.into_iter().chain(rest.filter(|k| !FIRST.contains(k))).find_map(|k| {
        let (x, y) = (a.get(k), b.get(k));
        (x != y).then(|| (k.to_owned(), x, y))
    })
}

fn show(v: Option<&Value>) -> String {
    v.map_or_else(|| "absent".to_owned(), Value::to_string)
}

fn subject(topic: &str, m: &Map<String, Value>) -> String {
    match topic {
        "/agents" => format!("agent {}", m.get("agent").map_or_else(|| "?".to_owned(), Value::to_string)),
        "/certificate" => "the certificate".into(),
        "/obstacles" => "the obstacles".into(),
        _ => format!("event {}", m.get("kind").and_then(Value::as_str).unwrap_or("?")),
    }
}
