//! The test hooks of an agent, kept out of the public API: an injected
//! fault (`--inject`, issue 6's fault tests) and the sensing log
//! (`--sensing-log`, the test that nothing at d ≥ R is received). Set with
//! [`crate::AgentNode::with_test_hooks`].

use std::io::Write as _;

use safeswarm_os::clock::now_ns;
use safeswarm_wire::messages::Command;

use crate::error::ReplyError;
use crate::fault::Fault;
use crate::node::Sample;
use crate::world_link::Link;

/// The fault to commit and where to log what is received.
#[derive(Default)]
pub(crate) struct Hooks {
    pub(crate) fault: Option<Fault>,
    log: Option<std::io::BufWriter<std::fs::File>>,
}

impl Hooks {
    /// `fault` and a sensing log created at `log`.
    pub(crate) fn new(fault: Option<Fault>, log: Option<&std::path::Path>) -> std::io::Result<Self> {
        let log = log.map(|p| std::fs::File::create(p).map(std::io::BufWriter::new)).transpose()?;
        Ok(Self { fault, log })
    }

    /// True if the agent must hang at `tick` (exits the process if it must
    /// crash now).
    pub(crate) fn hangs_at(&self, tick: u64) -> bool {
        self.fault.is_some_and(|f| f.before_compute(tick))
    }

    /// True if the sample of `tick` is to be left unanswered (`mute`).
    pub(crate) fn mutes(&self, tick: u64) -> bool {
        self.fault.is_some_and(|f| f.leaves_unanswered(tick))
    }

    /// One line per received entity: `tick,what,index,distance` (what is
    /// `entity` or `leader`), distance from the agent's own sensed position.
    pub(crate) fn log(&mut self, s: &Sample) -> std::io::Result<()> {
        let Some(w) = self.log.as_mut() else { return Ok(()) };
        for nb in &s.neighbors {
            writeln!(w, "{},entity,{},{:.17e}", s.tick, nb.index, (nb.state.p - s.own.p).norm())?;
        }
        if let Some(l) = s.leader {
            writeln!(w, "{},leader,0,{:.17e}", s.tick, (l.p - s.own.p).norm())?;
        }
        writeln!(w, "{},tick,0,0", s.tick)?;
        w.flush()
    }

    /// Corrupts `c` and sends the fault's forged command first, if any
    /// (`tamper` reuses the true command's MAC on altered contents).
    pub(crate) fn before_send(&self, link: &Link, c: &mut Command) -> Result<(), ReplyError> {
        let Some(f) = self.fault else { return Ok(()) };
        f.corrupt(c);
        let Some(mut forged) = f.forgery(c) else { return Ok(()) };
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
}
