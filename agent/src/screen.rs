//! What the agent does with a received sample before any control: only the
//! world's sealed ticks of this run with a finite own state are acted on;
//! an echo is answered at once, anything else as rejected.

use safeswarm_os::clock::now_ns;
use safeswarm_wire::messages::{CommandStatus, Sensing, SensingKind};

use crate::error::ReplyError;
use crate::fault::Fault;
use crate::world_link::Link;

/// The verdict on one sample.
pub(crate) enum Screen {
    /// A tick to answer with a control; the sample counted as received
    /// (after its seal was checked) at `received_ns` [ns]; `sealed`: the
    /// world's seal held (false only for a fault that ignores seals).
    Act { received_ns: u64, sealed: bool },
    /// Answered already (echo, rejected): wait for the next.
    Answered,
    /// Not sealed by the world: answered as rejected, and it does not count
    /// as the world having heard the agent.
    Forged,
    /// The world ended the run.
    Stop,
}

/// Screens `sample` received by agent `id`.
pub(crate) fn screen(
    link: &Link,
    id: usize,
    sample: &Sensing,
    fault: Option<Fault>,
    forged_seen: &mut bool,
) -> Result<Screen, ReplyError> {
    let sealed = link.key.sealed_sensing(sample);
    if !sealed && !fault.is_some_and(Fault::ignores_seals) {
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
            let mut c = link.blank(sample.tick, CommandStatus::Echo);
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
    Ok(Screen::Act { received_ns, sealed })
}
