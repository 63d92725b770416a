//! `monitor [--run-name NAME]`: attach to a running world — before it
//! starts, mid-run, or beside other monitors — and check every truth sample
//! with the same verifier as the in-process run. A monitor only reads: it
//! never slows or alters the run, and it can be killed at any time.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use iceoryx2::prelude::{CallbackProgression, ipc};
use safeswarm_control::{AgentState, Vec3};
use safeswarm_interfaces::messages::{RUNAWAY_CONTROL_ERROR, RUNAWAY_STATE, RunInfo, TruthKind, flags};
use safeswarm_interfaces::naming::{MONITOR_NODE, WORLD_NODE, create_node, presence};
use safeswarm_interfaces::run_info::scenario_of;
use safeswarm_interfaces::services::{self, Access};
use safeswarm_interfaces::{RunName, Scenario, signals};

use safeswarm_verify::record::Recorder;
use safeswarm_verify::{Event, EventKind, Frame, Ledger, Summary, TickRecord, Verifier};

/// Longest single wait; the world's liveness is checked this often.
pub const POLL: Duration = Duration::from_millis(100);

/// Options of an attached monitor.
#[derive(Debug, Clone)]
pub struct AttachOptions {
    /// The run.
    pub run: RunName,
    /// How long to wait for the run to appear.
    pub wait: Duration,
    /// `--record FILE.csv`.
    pub record: Option<PathBuf>,
}

/// How the attachment ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum End {
    /// The world ended the run.
    RunEnded,
    /// The world's process is gone without ending the run.
    WorldGone,
    /// SIGINT, SIGTERM or SIGHUP (or the user detached).
    Interrupted,
}

/// What a display is shown each tick.
#[derive(Debug)]
pub struct Snapshot<'a> {
    /// The scenario.
    pub scenario: &'a Scenario,
    /// Tick and time [s].
    pub tick: u64,
    /// Time [s].
    pub t: f64,
    /// This tick's figures.
    pub record: &'a TickRecord,
    /// The agents' states x_i (the truth).
    pub agents: &'a [AgentState],
    /// The obstacles' states.
    pub obstacles: &'a [AgentState],
    /// The virtual leader's state, if any.
    pub leader: Option<AgentState>,
    /// Per agent: flags and deadline misses of the truth entry.
    pub flags: &'a [u32],
    /// Per agent: deadline misses so far.
    pub misses: &'a [u32],
    /// Per agent: active factors the agent reported.
    pub active: &'a [u32],
    /// The world's round trip of this tick [µs].
    pub round_trip_us: f64,
    /// Truth samples per second received.
    pub rate_hz: f64,
    /// Samples lost to a full buffer (tick gaps) so far.
    pub lost: u64,
    /// The summary so far.
    pub summary: &'a Summary,
}

/// A live display.
pub trait Display {
    /// Shows one tick (called for every tick; throttle inside).
    fn tick(&mut self, s: &Snapshot<'_>);
    /// No world runs `run` yet: the monitor waits up to `wait` for one (said
    /// once, at once).
    fn waiting(&mut self, run: &str, wait: Duration);
    /// The user asked to detach (checked at least every [`POLL`]).
    fn wants_stop(&mut self) -> bool {
        false
    }
    /// The run is over or the monitor detaches.
    fn finish(&mut self, end: End, summary: &Summary);
}

/// A monitor failure.
#[derive(Debug, thiserror::Error)]
pub enum AttachError {
    /// Bad run name.
    #[error(transparent)]
    Name(#[from] safeswarm_interfaces::naming::RunNameError),
    /// The run's directory or names cannot be used.
    #[error(transparent)]
    Root(#[from] safeswarm_interfaces::user_root::RootError),
    /// The monitor's node could not be created.
    #[error("creating the monitor's node: {0}")]
    Node(#[from] safeswarm_interfaces::naming::NodeError),
    /// No world appeared.
    #[error(
        "no world is running run {run:?} (waited {waited:.1} s); start one with `world run SCENARIO --run-name {run}`"
    )]
    NoWorld {
        /// The run.
        run: String,
        /// Seconds waited.
        waited: f64,
    },
    /// The scenario could not be rebuilt.
    #[error(transparent)]
    Scenario(#[from] safeswarm_interfaces::run_info::RunInfoError),
    /// A service.
    #[error(transparent)]
    Service(#[from] services::ServiceError),
    /// The recording.
    #[error(transparent)]
    Record(#[from] safeswarm_verify::record::RecordError),
    /// Another iceoryx2 failure.
    #[error("monitor: {0}")]
    Ipc(String),
}

fn ipc<E: std::fmt::Debug>(what: &'static str) -> impl FnOnce(E) -> AttachError {
    move |e| AttachError::Ipc(format!("{what}: {e:?}"))
}

/// Attaches to the run and verifies until it ends, the world dies, or a
/// termination signal arrives. Returns how it ended and the summary of the
/// ticks seen.
///
/// # Errors
/// No world appears in time, the scenario cannot be rebuilt, or iceoryx2 fails.
pub fn attach(o: &AttachOptions, display: &mut dyn Display) -> Result<(End, Summary), AttachError> {
    let result = attach_and_verify(o, display);
    // A world that ended while this monitor still held the run (a live view
    // kept open until a key) could not remove the run's files: the last
    // process out does, once no other process of the run is alive.
    if let Ok(config) = o.run.config()
        && presence(&config, "").others_alive.is_empty()
    {
        safeswarm_interfaces::naming::remove_namespace(&o.run);
    }
    result
}

/// [`attach`] without the final clean-up of the run's files.
#[allow(clippy::too_many_lines)]
fn attach_and_verify(o: &AttachOptions, display: &mut dyn Display) -> Result<(End, Summary), AttachError> {
    let mut said_waiting = false;
    let start = Instant::now();
    let config = o.run.config()?;
    let name = MONITOR_NODE.try_into().map_err(ipc("naming the node"))?;
    let node = create_node(&o.run, &config, &name)?;
    let (info, info_sub) = loop {
        if let Ok(s) = services::info(&node, &o.run, Access::Open) {
            let sub = s.subscriber_builder().create().map_err(ipc("subscribing to info"))?;
            let t = Instant::now();
            let mut got: Option<RunInfo> = None;
            while got.is_none() && t.elapsed() < Duration::from_secs(2) {
                if let Some(x) = sub.receive().map_err(ipc("receiving info"))? {
                    got = Some(*x.payload());
                } else {
                    std::thread::sleep(Duration::from_millis(5));
                }
            }
            if let Some(i) = got {
                break (i, sub);
            }
        }
        if !said_waiting {
            display.waiting(o.run.as_str(), o.wait);
            said_waiting = true;
        }
        // A live view in raw mode gets Ctrl-C as a key, not as a signal.
        if display.wants_stop() {
            let s = Summary::empty("");
            display.finish(End::Interrupted, &s);
            return Ok((End::Interrupted, s));
        }
        if start.elapsed() > o.wait {
            return Err(AttachError::NoWorld { run: o.run.to_string(), waited: start.elapsed().as_secs_f64() });
        }
        std::thread::sleep(Duration::from_millis(20));
        if signals::requested().is_some() {
            let s = Summary::empty("");
            display.finish(End::Interrupted, &s);
            return Ok((End::Interrupted, s));
        }
    };
    drop(info_sub);
    let scenario = scenario_of(&info)?;
    let n = scenario.system.n_agents();
    // Listener first: a world waiting for this monitor starts on its
    // subscription, and its first wake-up must not be missed.
    let event = services::event(&node, &o.run, services::TRUTH_EVENT, services::TRUTH_LISTENERS, Access::Open)?;
    let listener = event.listener_builder().create().map_err(ipc("creating the truth listener"))?;
    let waitset = signals::waitset().create::<ipc::Service>().map_err(ipc("creating the WaitSet"))?;
    let _guard = waitset.attach_notification(&listener).map_err(ipc("attaching the listener"))?;
    let truth = services::truth(&node, &o.run, Access::Open)?;
    let subscriber = truth.subscriber_builder().create().map_err(ipc("subscribing to truth"))?;

    let mut verifier = Verifier::new(&scenario);
    let mut ledger = Ledger::new(n);
    // The running summary shown: the verifier's, the ledger merged in
    // (reused, so a tick costs no allocation once it has grown).
    let mut live = Summary::empty(&scenario.name);
    let mut recorder = o.record.as_ref().map(|p| Recorder::create(p, &scenario)).transpose()?;
    let mut agents: Vec<AgentState> = Vec::with_capacity(n);
    let mut obstacles: Vec<AgentState> = Vec::new();
    let mut controls: Vec<Vec3> = Vec::with_capacity(n);
    let mut nominal: Vec<Vec3> = Vec::with_capacity(n);
    let mut fl: Vec<u32> = vec![0; n];
    let mut misses: Vec<u32> = vec![0; n];
    let mut active: Vec<u32> = vec![0; n];
    let mut faulted = vec![false; n];
    let mut last_tick: Option<u64> = None;
    let mut lost = 0u64;
    let mut rate = RateMeter::default();
    let end = 'outer: loop {
        waitset
            .wait_and_process_once_with_timeout(|_| CallbackProgression::Continue, POLL)
            .map_err(ipc("waiting for truth"))?;
        // A wait cut short by a stop/continue (`Interrupt` without a
        // received signal) is not a request to stop.
        if signals::requested().is_some() {
            break End::Interrupted;
        }
        let _ = listener.try_wait(|_| {});
        if display.wants_stop() {
            break End::Interrupted;
        }
        let mut any = false;
        while let Some(sample) = subscriber.receive().map_err(ipc("receiving truth"))? {
            any = true;
            let h = *sample.user_header();
            let entries = sample.payload();
            if h.hash != info.hash || h.n_agents as usize != n || entries.len() != n + h.n_obstacles as usize {
                ledger.rejected();
                continue;
            }
            if TruthKind::from_wire(h.kind) == Some(TruthKind::End) {
                break 'outer End::RunEnded;
            }
            if last_tick.is_some_and(|l| h.tick <= l) {
                ledger.rejected();
                continue;
            }
            if let Some(l) = last_tick {
                lost += h.tick - l - 1;
            }
            last_tick = Some(h.tick);
            agents.clear();
            controls.clear();
            nominal.clear();
            obstacles.clear();
            for (i, e) in entries.iter().enumerate() {
                if i < n {
                    agents.push(e.body.into());
                    controls.push(e.u.into());
                    nominal.push(e.u_nominal.into());
                    fl[i] = e.flags;
                    misses[i] = e.misses;
                    active[i] = e.active;
                    let f = e.flags & flags::FAULT != 0;
                    if f && !faulted[i] {
                        ledger.fault(Event {
                            tick: h.tick,
                            t: h.t,
                            kind: if e.flags & flags::DEAD != 0 { EventKind::AgentDead } else { EventKind::AgentFault },
                            agents: vec![i],
                            detail: format!("the world applies agent {i}'s fault fallback"),
                        });
                    }
                    faulted[i] = f;
                } else {
                    obstacles.push(e.body.into());
                }
            }
            let leader = (h.has_leader != 0).then(|| h.leader.into());
            // A runaway: the world flags it and stops; a control beyond the
            // bound is one whatever the flags say (the same rule as the world's).
            let runaway = (0..n).find_map(|i| {
                let bound = scenario.runaway(&controls[i]);
                (fl[i] & flags::RUNAWAY != 0 || bound.is_some()).then(|| {
                    let detail = if !agents[i].is_finite() {
                        RUNAWAY_STATE.to_owned()
                    } else if !controls[i].iter().all(|x| x.is_finite()) {
                        RUNAWAY_CONTROL_ERROR.to_owned()
                    } else {
                        bound.unwrap_or_default()
                    };
                    (i, detail)
                })
            });
            if let Some((i, detail)) = runaway {
                if verifier.current().runaway.is_none() {
                    verifier.runaway(h.tick, i, detail);
                }
                continue;
            }
            if agents.iter().chain(&obstacles).any(|x| !x.is_finite()) {
                ledger.rejected();
                continue;
            }
            let frame = Frame {
                tick: h.tick,
                t: h.t,
                agents: &agents,
                obstacles: &obstacles,
                leader,
                controls: &controls,
                nominal: &nominal,
                outputs: None,
            };
            let record = verifier.observe(&frame).clone();
            if let Some(r) = recorder.as_mut() {
                r.write_tick(&frame, &record)?;
            }
            ledger.set_deadline_misses(&misses);
            live.clone_from(verifier.current());
            ledger.merge_into(&mut live);
            if let Some(r) = recorder.as_mut() {
                r.write_events(&live)?;
            }
            rate.tick();
            display.tick(&Snapshot {
                scenario: &scenario,
                tick: h.tick,
                t: h.t,
                record: &record,
                agents: &agents,
                obstacles: &obstacles,
                leader,
                flags: &fl,
                misses: &misses,
                active: &active,
                round_trip_us: safeswarm_interfaces::clock::Nanos(h.round_trip_ns).as_micros_f64(),
                rate_hz: rate.hz(),
                lost,
                summary: &live,
            });
        }
        if !any && !presence(&config, WORLD_NODE).alive.contains(&info.world_pid) {
            break End::WorldGone;
        }
    };
    if let Some(r) = recorder.as_mut() {
        r.finish()?;
    }
    let mut summary = ledger.merged(verifier.summary(start.elapsed().as_secs_f64()));
    summary.lost_samples = lost;
    display.finish(end, &summary);
    Ok((end, summary))
}

/// Samples per second over the last second.
#[derive(Debug, Default)]
struct RateMeter {
    window_start: Option<Instant>,
    count: u64,
    hz: f64,
}

impl RateMeter {
    fn tick(&mut self) {
        let now = Instant::now();
        let start = *self.window_start.get_or_insert(now);
        self.count += 1;
        let dt = now.duration_since(start).as_secs_f64();
        if dt >= 1.0 {
            self.hz = self.count as f64 / dt;
            self.count = 0;
            self.window_start = Some(now);
        }
    }

    fn hz(&self) -> f64 {
        self.hz
    }
}
