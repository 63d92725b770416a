//! Where the tick loop hands each tick to its judges: the verifier
//! observes it and the recorder writes it, either in the loop itself
//! ([`Observe::InLoop`], in-process runs) or on a thread beside it
//! ([`Observe::Beside`], agent processes; docs/runtime.md §18, "The
//! verifier beside the loop").
//!
//! Beside the loop, each tick's frame is copied into a buffer made before
//! the first tick and queued, in order, to a thread that owns the verifier
//! and the recorder for the run's length. The thread leaves real time
//! ([`safeswarm_os::rt::leave_real_time`]), so under `--rt` it
//! takes only time no real-time process wants, and the loop never waits
//! for the verification or the file I/O of a tick. The two sides share no
//! lock: the queues are lock-free ([`ArrayQueue`]) and each side sleeps on
//! a futex word the other moves, woken only when it sleeps, so the
//! real-time loop can never wait for a lock held by a thread an agent has
//! preempted. The queue holds at most [`QUEUE`] ticks: a verifier that
//! falls that far behind makes the loop wait (no tick is ever left
//! unjudged). The verifier sees the same frames in the same order either
//! way, so its summary and the recording are the same bit for bit.

use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicU32, Ordering};
use std::thread::{Scope, ScopedJoinHandle};

use crossbeam_queue::ArrayQueue;
use safeswarm_control::system::ControlOutput;
use safeswarm_control::{AgentState, Vec3};
use safeswarm_os::clock::now_ns;
use safeswarm_verify::Verifier;
use safeswarm_verify::record::{RecordError, Recorder};
use safeswarm_verify::verify::Frame;
use safeswarm_wire::futex::{wait_while, wake_one};

/// Ticks queued to a verifier beside the loop before the loop waits.
pub const QUEUE: usize = 64;

/// The stack of the thread beside the loop [bytes] (locked with the rest
/// of the world's memory under `--rt`; the verifier does not recurse).
const STACK: usize = 1 << 20;

/// Longest single sleep of either side [ns]; each then looks again (a
/// bound, not a poll: every wake-up that matters is a futex wake).
const NAP_NS: u64 = 100_000_000;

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
    /// A buffer with room for `agents` agents and `obstacles` obstacles.
    fn with_room(agents: usize, obstacles: usize) -> Self {
        Self {
            agents: Vec::with_capacity(agents),
            obstacles: Vec::with_capacity(obstacles),
            controls: Vec::with_capacity(agents),
            nominal: Vec::with_capacity(agents),
            ..Self::default()
        }
    }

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
            // The truth's grid moves on with the loop: the verifier beside
            // it builds its own.
            grid: None,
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

/// What the loop and the thread beside it share.
pub(crate) struct Channel {
    /// Loop → thread, in tick order.
    notes: ArrayQueue<Note>,
    /// Thread → loop: buffers to fill again.
    spare: ArrayQueue<Box<OwnedFrame>>,
    /// Moved by the loop after each note (and when it hangs up); the thread
    /// sleeps on it.
    posted: AtomicU32,
    /// Moved by the thread after each note it took (and when it ends); the
    /// loop sleeps on it when the queue is full.
    taken: AtomicU32,
    /// The thread is (about to be) asleep on `posted`.
    thread_sleeps: AtomicBool,
    /// The loop is (about to be) asleep on `taken`.
    loop_sleeps: AtomicBool,
    /// The loop has ended: the thread drains the queue and ends.
    hung_up: AtomicBool,
    /// The thread has ended (also when it panicked).
    gone: AtomicBool,
    /// A recording failure the loop has not been told of; `has_failed`
    /// says when to look, so neither side locks `failed` in a healthy run.
    has_failed: AtomicBool,
    failed: Mutex<Option<RecordError>>,
}

impl Channel {
    fn new(agents: usize, obstacles: usize) -> Self {
        let spare = ArrayQueue::new(QUEUE + 2);
        while spare.push(Box::new(OwnedFrame::with_room(agents, obstacles))).is_ok() {}
        Self {
            notes: ArrayQueue::new(QUEUE + 1),
            spare,
            posted: AtomicU32::new(0),
            taken: AtomicU32::new(0),
            thread_sleeps: AtomicBool::new(false),
            loop_sleeps: AtomicBool::new(false),
            hung_up: AtomicBool::new(false),
            gone: AtomicBool::new(false),
            has_failed: AtomicBool::new(false),
            failed: Mutex::new(None),
        }
    }

    /// The failure not yet reported, if any (locks only after one).
    fn take_failure(&self) -> Option<RecordError> {
        if !self.has_failed.load(Ordering::Acquire) || !self.has_failed.swap(false, Ordering::AcqRel) {
            return None;
        }
        self.failed.lock().ok().and_then(|mut f| f.take())
    }

    fn fail(&self, e: RecordError) {
        if let Ok(mut f) = self.failed.lock() {
            *f = Some(e);
        }
        self.has_failed.store(true, Ordering::Release);
    }

    /// Loop: queues `note`, waiting while the queue is full.
    ///
    /// # Panics
    /// The thread ended before the loop (it panicked): the run must not go
    /// on unjudged, so the loop panics too (the thread's own panic message
    /// is on stderr).
    fn post(&self, mut note: Note) {
        loop {
            assert!(!self.gone.load(Ordering::Acquire), "world: the verifier's thread ended before the run did");
            // The queue has one slot more than it is let hold: a push never
            // meets the slot the thread may be half-way through taking (an
            // `ArrayQueue` push would spin on it until the thread, perhaps
            // preempted, finished).
            if self.notes.len() < QUEUE {
                match self.notes.push(note) {
                    Ok(()) => break,
                    Err(back) => note = back,
                }
            }
            let seen = self.taken.load(Ordering::SeqCst);
            self.loop_sleeps.store(true, Ordering::SeqCst);
            if self.notes.len() >= QUEUE && !self.gone.load(Ordering::SeqCst) {
                let _ = wait_while(&self.taken, seen, now_ns() + NAP_NS);
            }
            self.loop_sleeps.store(false, Ordering::SeqCst);
        }
        self.posted.fetch_add(1, Ordering::SeqCst);
        if self.thread_sleeps.load(Ordering::SeqCst) {
            wake_one(&self.posted);
        }
    }

    /// Loop: no more notes.
    fn hang_up(&self) {
        self.hung_up.store(true, Ordering::SeqCst);
        self.posted.fetch_add(1, Ordering::SeqCst);
        wake_one(&self.posted);
    }

    /// Thread: the next note, sleeping while there is none; None once the
    /// loop has hung up and every note is taken.
    fn next(&self) -> Option<Note> {
        loop {
            if let Some(note) = self.notes.pop() {
                self.taken.fetch_add(1, Ordering::SeqCst);
                if self.loop_sleeps.load(Ordering::SeqCst) {
                    wake_one(&self.taken);
                }
                return Some(note);
            }
            if self.hung_up.load(Ordering::SeqCst) {
                return self.notes.pop();
            }
            let seen = self.posted.load(Ordering::SeqCst);
            self.thread_sleeps.store(true, Ordering::SeqCst);
            if self.notes.is_empty() && !self.hung_up.load(Ordering::SeqCst) {
                let _ = wait_while(&self.posted, seen, now_ns() + NAP_NS);
            }
            self.thread_sleeps.store(false, Ordering::SeqCst);
        }
    }
}

/// Marks the thread gone when it ends, however it ends (a panic too), and
/// wakes a loop waiting for room.
struct Gone<'c>(&'c Channel);

impl Drop for Gone<'_> {
    fn drop(&mut self) {
        self.0.gone.store(true, Ordering::SeqCst);
        self.0.taken.fetch_add(1, Ordering::SeqCst);
        wake_one(&self.0.taken);
    }
}

/// The loop's side of the judges.
pub(crate) enum Judging<'j> {
    /// The verifier and the recorder, called in the loop.
    InLoop { verifier: &'j mut Verifier, recorder: Option<&'j mut Recorder> },
    /// The queue to the thread beside the loop (hung up on drop).
    Beside(Hangs<'j>),
}

/// The loop's end of a [`Channel`]: hangs up when dropped.
pub(crate) struct Hangs<'c>(&'c Channel);

impl Drop for Hangs<'_> {
    fn drop(&mut self) {
        self.0.hang_up();
    }
}

/// The thread beside the loop; its join gives the recording's failure
/// that the loop has not been told of yet.
pub(crate) type JudgeThread<'scope> = ScopedJoinHandle<'scope, Option<RecordError>>;

impl<'j> Judging<'j> {
    /// Judging in the loop.
    pub(crate) fn in_loop(verifier: &'j mut Verifier, recorder: Option<&'j mut Recorder>) -> Self {
        Self::InLoop { verifier, recorder }
    }

    /// Judging over `channel` (see [`channel`]) on a thread of `scope`
    /// beside the loop (named `verifier`); the thread ends once the
    /// returned `Judging` is dropped and it has judged every tick queued.
    ///
    /// # Errors
    /// The OS would not start a thread.
    pub(crate) fn beside<'scope, 'env>(
        scope: &'scope Scope<'scope, 'env>,
        channel: &'scope Channel,
        verifier: &'scope mut Verifier,
        recorder: Option<&'scope mut Recorder>,
    ) -> std::io::Result<(Judging<'scope>, JudgeThread<'scope>)> {
        let thread = std::thread::Builder::new()
            .name("verifier".into())
            .stack_size(STACK)
            .spawn_scoped(scope, move || judge(verifier, recorder, channel))?;
        Ok((Judging::Beside(Hangs(channel)), thread))
    }

    /// The verifier observes tick `frame` and the recorder writes it.
    ///
    /// # Errors
    /// The recording failed (beside the loop: at this or an earlier tick).
    ///
    /// # Panics
    /// Beside the loop: the verifier's thread panicked (see
    /// [`Channel::post`]).
    pub(crate) fn observe(&mut self, frame: &Frame<'_>) -> Result<(), RecordError> {
        match self {
            Self::InLoop { verifier, recorder } => judge_one(verifier, recorder.as_deref_mut(), frame),
            Self::Beside(Hangs(c)) => {
                let mut buf = c.spare.pop().unwrap_or_default();
                buf.fill(frame);
                c.post(Note::Tick(buf));
                c.take_failure().map_or(Ok(()), Err)
            }
        }
    }

    /// Agent `agent`'s control or state ran away at `tick` (after every
    /// tick already observed).
    pub(crate) fn runaway(&mut self, tick: u64, agent: usize, detail: String) {
        match self {
            Self::InLoop { verifier, .. } => verifier.runaway(tick, agent, detail),
            Self::Beside(Hangs(c)) => c.post(Note::Runaway { tick, agent, detail }),
        }
    }
}

/// The state a thread beside the loop shares with it, with a spare buffer
/// for every tick the queue can hold, made before the first tick.
pub(crate) fn channel(agents: usize, obstacles: usize) -> Channel {
    Channel::new(agents, obstacles)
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
fn judge(verifier: &mut Verifier, mut recorder: Option<&mut Recorder>, channel: &Channel) -> Option<RecordError> {
    let _gone = Gone(channel);
    for refused in safeswarm_os::rt::leave_real_time() {
        eprintln!("world: warning: the verifier's thread: {refused}");
    }
    while let Some(note) = channel.next() {
        match note {
            Note::Tick(buf) => {
                if let Err(e) = judge_one(verifier, recorder.as_deref_mut(), &buf.view()) {
                    recorder = None;
                    channel.fail(e);
                }
                let _ = channel.spare.push(buf);
            }
            Note::Runaway { tick, agent, detail } => verifier.runaway(tick, agent, detail),
        }
    }
    channel.take_failure()
}

#[cfg(test)]
mod tests {
    use std::path::{Path, PathBuf};
    use std::time::{Duration, Instant};

    use safeswarm_scenario::Scenario;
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

    fn channel_for(s: &Scenario) -> Channel {
        channel(s.system.n_agents(), s.obstacles.len())
    }

    /// The verifier's summary and the recording's bytes, judged in the
    /// loop or beside it.
    fn judged(s: &Scenario, observe: Observe, file: &Path) -> (Summary, Vec<u8>) {
        let mut verifier = Verifier::new(s);
        let mut recorder = Recorder::create(file, s).expect("recording");
        let c = channel_for(s);
        let errors = match observe {
            Observe::InLoop => feed(s, &mut Judging::in_loop(&mut verifier, Some(&mut recorder)), 300),
            Observe::Beside => std::thread::scope(|scope| {
                let (mut judging, thread) =
                    Judging::beside(scope, &c, &mut verifier, Some(&mut recorder)).expect("thread");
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

    /// Waits (bounded) until `done`.
    fn until(done: impl Fn() -> bool) {
        let start = Instant::now();
        while !done() {
            assert!(start.elapsed() < Duration::from_secs(20), "never happened");
            std::thread::sleep(Duration::from_millis(1));
        }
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

    /// The swap's judges, recording to `/dev/full` (every flush fails).
    fn onto_a_full_disk() -> (Scenario, Verifier, Recorder, Channel) {
        let s = swap();
        let (verifier, c) = (Verifier::new(&s), channel_for(&s));
        let recorder = Recorder::create(Path::new("/dev/full"), &s).expect("opens");
        (s, verifier, recorder, c)
    }

    /// A recording that fails beside the loop is reported once, to a later
    /// tick of the loop (which is never more than [`QUEUE`] ticks ahead),
    /// and not again at the thread's end; the verifier judged every tick.
    #[test]
    fn a_recording_that_fails_beside_the_loop_is_told_to_the_loop_once() {
        let (s, mut verifier, mut recorder, c) = onto_a_full_disk();
        let (told, at_end) = std::thread::scope(|scope| {
            let (mut judging, thread) = Judging::beside(scope, &c, &mut verifier, Some(&mut recorder)).expect("thread");
            // About 2 KB a tick: the CSV's 1 MiB buffer overflows before
            // tick 600, so the loop hears of it before tick 600 + QUEUE.
            let told = feed(&s, &mut judging, 1500);
            drop(judging);
            (told, thread.join().expect("no panic"))
        });
        assert_eq!(told.len(), 1, "{told:?}");
        assert!(told[0].to_string().contains("/dev/full"), "{}", told[0]);
        assert!(at_end.is_none(), "and not again: {at_end:?}");
        assert_eq!((verifier.current().ticks, verifier.current().last_tick), (1500, Some(1499)));
    }

    /// A failure the loop never looked for (its notes were posted, not
    /// observed) comes back from the thread when it ends.
    #[test]
    fn a_failure_after_the_loop_ended_is_the_threads_result() {
        let (s, mut verifier, mut recorder, c) = onto_a_full_disk();
        let failed = std::thread::scope(|scope| {
            let thread = scope.spawn(|| judge(&mut verifier, Some(&mut recorder), &c));
            let mut truth = Truth::new(&s);
            for k in 0..1500 {
                let u = truth.own_controls(&s);
                let mut buf = c.spare.pop().unwrap_or_default();
                buf.fill(&truth.frame((k, truth.time(&s)), &u, &u, None));
                c.post(Note::Tick(buf));
                truth.step(&s, &u);
            }
            c.hang_up();
            thread.join().expect("no panic")
        });
        assert!(failed.is_some_and(|e| e.to_string().contains("/dev/full")));
        assert!(c.gone.load(Ordering::Acquire), "the thread marked itself gone");
        assert_eq!(verifier.current().last_tick, Some(1499));
    }

    /// A verifier that panics ends the run at the loop's next tick instead
    /// of leaving it unjudged.
    #[test]
    fn a_panicked_verifier_stops_the_loop_at_its_next_tick() {
        let s = swap();
        let mut verifier = Verifier::new(&s);
        let c = channel_for(&s);
        std::thread::scope(|scope| {
            let (mut judging, thread) = Judging::beside(scope, &c, &mut verifier, None).expect("thread");
            let truth = Truth::new(&s);
            // A frame with no controls: the verifier indexes past its end.
            judging.observe(&truth.frame((0, 0.0), &[], &[], None)).expect("queued");
            until(|| c.gone.load(Ordering::Acquire));
            let u = truth.own_controls(&s);
            let next = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                judging.observe(&truth.frame((1, 0.0), &u, &u, None))
            }));
            assert!(next.is_err(), "the loop went on after its verifier died");
            drop(judging);
            assert!(thread.join().is_err(), "the thread's own panic is still there for the scope");
        });
    }
}
