//! Where the tick loop hands each tick to its judges: the verifier
//! observes it and the recorder writes it, either in the loop itself
//! ([`Observe::InLoop`], in-process runs) or on a thread beside it
//! ([`Observe::Beside`], agent processes; docs/runtime.md §18, "The
//! verifier beside the loop").
//!
//! Beside the loop, each tick's frame is copied into a buffer of its own
//! and queued, in order, to a thread that owns the verifier and the
//! recorder for the run's length; it runs at normal priority on every CPU
//! the process had, so with `--rt` it takes only time no real-time process
//! wants, and the loop never waits for the verification or the file I/O of
//! a tick. The queue holds at most [`QUEUE`] ticks: a verifier that falls
//! that far behind makes the loop wait (no tick is ever left unjudged).
//! The verifier sees the same frames in the same order either way, so its
//! summary and the recording are the same bit for bit.

use std::sync::mpsc::{Receiver, SyncSender, sync_channel};
use std::sync::{Arc, Mutex};
use std::thread::{Scope, ScopedJoinHandle};

use safeswarm_control::system::ControlOutput;
use safeswarm_control::{AgentState, Vec3};
use safeswarm_verify::Verifier;
use safeswarm_verify::record::{RecordError, Recorder};
use safeswarm_verify::verify::Frame;

/// Ticks queued to a verifier beside the loop before the loop waits.
pub const QUEUE: usize = 64;

/// The stack of the thread beside the loop [bytes] (locked with the rest
/// of the world's memory under `--rt`; the verifier does not recurse).
const STACK: usize = 1 << 20;

/// Where the judges of a run look at its ticks.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum Observe {
    /// In the tick loop (the default; in-process runs).
    #[default]
    InLoop,
    /// On a thread beside the loop (runs of agent processes).
    Beside,
}

/// One tick's frame, owned (the loop's copy for the thread beside it).
#[derive(Debug, Default)]
pub(crate) struct OwnedFrame {
    tick: u64,
    t: f64,
    agents: Vec<AgentState>,
    obstacles: Vec<AgentState>,
    leader: Option<AgentState>,
    controls: Vec<Vec3>,
    nominal: Vec<Vec3>,
    outputs: Option<Vec<ControlOutput>>,
}

impl OwnedFrame {
    /// Overwrites this buffer with `f` (no allocation once it has held a
    /// frame of the same size).
    fn fill(&mut self, f: &Frame<'_>) {
        (self.tick, self.t, self.leader) = (f.tick, f.t, f.leader);
        copy_into(&mut self.agents, f.agents);
        copy_into(&mut self.obstacles, f.obstacles);
        copy_into(&mut self.controls, f.controls);
        copy_into(&mut self.nominal, f.nominal);
        match (f.outputs, &mut self.outputs) {
            (None, o) => *o = None,
            (Some(src), Some(dst)) => copy_into(dst, src),
            (Some(src), o) => *o = Some(src.to_vec()),
        }
    }

    fn view(&self) -> Frame<'_> {
        Frame {
            tick: self.tick,
            t: self.t,
            agents: &self.agents,
            obstacles: &self.obstacles,
            leader: self.leader,
            controls: &self.controls,
            nominal: &self.nominal,
            outputs: self.outputs.as_deref(),
        }
    }
}

fn copy_into<T: Copy>(dst: &mut Vec<T>, src: &[T]) {
    dst.clear();
    dst.extend_from_slice(src);
}

/// What the loop tells the thread beside it, in tick order.
pub(crate) enum Note {
    Tick(Box<OwnedFrame>),
    Runaway { tick: u64, agent: usize, detail: String },
}

/// The loop's side of the judges.
pub(crate) enum Judging<'j> {
    /// The verifier and the recorder, called in the loop.
    InLoop { verifier: &'j mut Verifier, recorder: Option<&'j mut Recorder> },
    /// The queue to the thread beside the loop.
    Beside { notes: SyncSender<Note>, spare: Receiver<Box<OwnedFrame>>, failed: Arc<Mutex<Option<RecordError>>> },
}

/// The thread beside the loop; its join gives the recording's failure
/// that the loop has not been told of yet.
pub(crate) type JudgeThread<'scope> = ScopedJoinHandle<'scope, Option<RecordError>>;

impl<'j> Judging<'j> {
    /// Judging in the loop.
    pub(crate) fn in_loop(verifier: &'j mut Verifier, recorder: Option<&'j mut Recorder>) -> Self {
        Self::InLoop { verifier, recorder }
    }

    /// Judging on a thread of `scope` beside the loop (named `verifier`);
    /// the thread ends once the returned `Judging` is dropped and it has
    /// judged every tick queued.
    ///
    /// # Errors
    /// The OS would not start a thread.
    pub(crate) fn beside<'scope, 'env>(
        scope: &'scope Scope<'scope, 'env>,
        verifier: &'scope mut Verifier,
        recorder: Option<&'scope mut Recorder>,
    ) -> std::io::Result<(Self, JudgeThread<'scope>)> {
        let (notes, inbox) = sync_channel(QUEUE);
        let (give_back, spare) = sync_channel(QUEUE + 2);
        let failed = Arc::new(Mutex::new(None));
        let shared = Arc::clone(&failed);
        let thread = std::thread::Builder::new()
            .name("verifier".into())
            .stack_size(STACK)
            .spawn_scoped(scope, move || judge(verifier, recorder, &inbox, &give_back, &shared))?;
        Ok((Self::Beside { notes, spare, failed }, thread))
    }

    /// The verifier observes tick `frame` and the recorder writes it.
    ///
    /// # Errors
    /// The recording failed (beside the loop: at this or an earlier tick).
    pub(crate) fn observe(&mut self, frame: &Frame<'_>) -> Result<(), RecordError> {
        match self {
            Self::InLoop { verifier, recorder } => judge_one(verifier, recorder.as_deref_mut(), frame),
            Self::Beside { notes, spare, failed } => {
                if let Some(e) = failed.lock().ok().and_then(|mut f| f.take()) {
                    return Err(e);
                }
                let mut buf = spare.try_recv().unwrap_or_default();
                buf.fill(frame);
                // Fails only if the thread panicked; its join re-raises it.
                let _ = notes.send(Note::Tick(buf));
                Ok(())
            }
        }
    }

    /// Agent `agent`'s control or state ran away at `tick` (after every
    /// tick already observed).
    pub(crate) fn runaway(&mut self, tick: u64, agent: usize, detail: String) {
        match self {
            Self::InLoop { verifier, .. } => verifier.runaway(tick, agent, detail),
            Self::Beside { notes, .. } => {
                let _ = notes.send(Note::Runaway { tick, agent, detail });
            }
        }
    }
}

/// One tick: observed, then written with the events so far.
fn judge_one(verifier: &mut Verifier, recorder: Option<&mut Recorder>, frame: &Frame<'_>) -> Result<(), RecordError> {
    let record = verifier.observe(frame);
    if let Some(r) = recorder {
        r.write_tick(frame, record)?;
        r.write_events(verifier.current())?;
    }
    Ok(())
}

/// The thread beside the loop: judges every note in order until the loop
/// hangs up. A recording that fails is reported once (to the loop's next
/// tick, else as the result) and not written further; the verifier goes on.
fn judge(
    verifier: &mut Verifier,
    mut recorder: Option<&mut Recorder>,
    inbox: &Receiver<Note>,
    give_back: &SyncSender<Box<OwnedFrame>>,
    failed: &Mutex<Option<RecordError>>,
) -> Option<RecordError> {
    for refused in safeswarm_interfaces::rt::leave_real_time() {
        eprintln!("world: warning: the verifier's thread: {refused}");
    }
    for note in inbox {
        match note {
            Note::Tick(buf) => {
                if let Err(e) = judge_one(verifier, recorder.as_deref_mut(), &buf.view()) {
                    recorder = None;
                    if let Ok(mut f) = failed.lock() {
                        *f = Some(e);
                    }
                }
                let _ = give_back.try_send(buf);
            }
            Note::Runaway { tick, agent, detail } => verifier.runaway(tick, agent, detail),
        }
    }
    failed.lock().ok().and_then(|mut f| f.take())
}

#[cfg(test)]
mod tests {
    use std::path::{Path, PathBuf};

    use safeswarm_interfaces::Scenario;
    use safeswarm_verify::Summary;

    use super::*;
    use crate::truth::Truth;

    fn swap() -> Scenario {
        Scenario::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/swap.toml")).expect("swap")
    }

    /// Judges `ticks` ticks of the swap under its own control (and a
    /// runaway note at the end); returns every error `observe` gave.
    fn feed(s: &Scenario, judging: &mut Judging<'_>, ticks: u64) -> Vec<RecordError> {
        let (mut truth, mut errors) = (Truth::new(s), Vec::new());
        for k in 0..ticks {
            let u = truth.own_controls(s);
            let nominal = vec![Vec3::zeros(); u.len()];
            errors.extend(judging.observe(&truth.frame((k, truth.time(s)), &u, &nominal, None)).err());
            truth.step(s, &u);
        }
        judging.runaway(ticks, 3, "a note after the last tick".into());
        errors
    }

    /// The verifier's summary and the recording's bytes, judged in the
    /// loop or beside it.
    fn judged(s: &Scenario, observe: Observe, file: &Path) -> (Summary, Vec<u8>) {
        let mut verifier = Verifier::new(s);
        let mut recorder = Recorder::create(file, s).expect("recording");
        let errors = match observe {
            Observe::InLoop => feed(s, &mut Judging::in_loop(&mut verifier, Some(&mut recorder)), 300),
            Observe::Beside => std::thread::scope(|scope| {
                let (mut judging, thread) = Judging::beside(scope, &mut verifier, Some(&mut recorder)).expect("thread");
                let errors = feed(s, &mut judging, 300);
                drop(judging);
                assert!(thread.join().expect("no panic").is_none());
                errors
            }),
        };
        assert!(errors.is_empty(), "{errors:?}");
        recorder.finish().expect("finished");
        (verifier.current().clone(), std::fs::read(file).expect("recorded"))
    }

    fn scratch(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("safeswarm-judging-{}-{name}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("scratch dir");
        dir
    }

    #[test]
    fn beside_the_loop_the_verdict_and_the_recording_are_the_same_bit_for_bit() {
        let s = swap();
        let dir = scratch("same");
        let (in_loop, in_loop_bytes) = judged(&s, Observe::InLoop, &dir.join("in-loop.csv"));
        let (beside, beside_bytes) = judged(&s, Observe::Beside, &dir.join("beside.csv"));
        let _ = std::fs::remove_dir_all(&dir);
        assert_eq!(in_loop.last_tick, Some(299), "every tick was judged: {in_loop:?}");
        assert!(in_loop.runaway.as_ref().is_some_and(|e| e.tick == 300 && e.agents == [3]), "{in_loop:?}");
        assert_eq!(beside, in_loop);
        assert!(in_loop_bytes == beside_bytes, "the two CSV recordings differ");
    }

    /// A recording that fails beside the loop is reported exactly once:
    /// to a later tick's `observe`, or by the thread's join when the loop
    /// ended first; the verifier still judged every tick.
    #[test]
    fn a_recording_that_fails_beside_the_loop_is_reported_once() {
        let s = swap();
        let mut verifier = Verifier::new(&s);
        let mut recorder = Recorder::create(Path::new("/dev/full"), &s).expect("opens");
        let errors = std::thread::scope(|scope| {
            let (mut judging, thread) = Judging::beside(scope, &mut verifier, Some(&mut recorder)).expect("thread");
            // About 2 KB a tick: the CSV's 1 MiB buffer overflows by tick 600.
            let mut errors = feed(&s, &mut judging, 1500);
            drop(judging);
            errors.extend(thread.join().expect("no panic"));
            errors
        });
        assert_eq!(errors.len(), 1, "{errors:?}");
        assert!(errors[0].to_string().contains("/dev/full"), "{}", errors[0]);
        assert_eq!(verifier.current().last_tick, Some(1499));
    }
}
