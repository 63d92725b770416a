//! `monitor [--run-name NAME]`: attach to a running world — before it
//! starts, mid-run, or beside other monitors — and check every truth sample
//! with the same verifier as the in-process run. A monitor only reads: it
//! never slows or alters the run, and it can be killed at any time.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use iceoryx2::prelude::{CallbackProgression, Node, ipc};
use safeswarm_control::{AgentState, Vec3};
use safeswarm_os::signals;
use safeswarm_scenario::Scenario;
use safeswarm_wire::RunName;
use safeswarm_wire::exit::{self, HasExitCode};
use safeswarm_wire::messages::{
    RUNAWAY_CONTROL_ERROR, RUNAWAY_STATE, RunInfo, TruthEntry, TruthHeader, TruthKind, flags,
};
use safeswarm_wire::naming::{MONITOR_NODE, WORLD_NODE, create_node, presence};
use safeswarm_wire::run_info::scenario_of;
use safeswarm_wire::services::{self, Access};

use safeswarm_verify::record::Recorder;
use safeswarm_verify::record_run::RunMeta;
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
    Name(#[from] safeswarm_wire::naming::RunNameError),
    /// The run's directory or names cannot be used.
    #[error(transparent)]
    Root(#[from] safeswarm_os::user_root::RootError),
    /// The monitor's node could not be created.
    #[error("creating the monitor's node: {0}")]
    Node(#[from] safeswarm_wire::naming::NodeError),
    /// The monitor's node name is not one iceoryx2 accepts.
    #[error("naming the monitor's node: {0}")]
    NodeName(#[from] iceoryx2::prelude::SemanticStringError),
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
    Scenario(#[from] safeswarm_wire::run_info::RunInfoError),
    /// A service.
    #[error(transparent)]
    Service(#[from] services::ServiceError),
    /// The recording.
    #[error(transparent)]
    Record(#[from] safeswarm_verify::record::RecordError),
    /// Subscribing to the run's info or truth.
    #[error("subscribing to the run's samples: {0}")]
    Subscribe(#[from] iceoryx2::port::subscriber::SubscriberCreateError),
    /// Receiving a sample.
    #[error("receiving a sample: {0}")]
    Receive(#[from] iceoryx2::port::ReceiveError),
    /// Creating the truth listener.
    #[error("creating the truth listener: {0}")]
    Listener(#[from] iceoryx2::port::listener::ListenerCreateError),
    /// Creating the WaitSet.
    #[error("creating the WaitSet: {0}")]
    WaitSet(#[from] iceoryx2::waitset::WaitSetCreateError),
    /// Attaching the listener to the WaitSet.
    #[error("attaching the truth listener to the WaitSet: {0}")]
    Attach(#[from] iceoryx2::waitset::WaitSetAttachmentError),
    /// Waiting on the WaitSet.
    #[error("waiting for truth: {0}")]
    Wait(#[from] iceoryx2::waitset::WaitSetRunError),
}

impl HasExitCode for AttachError {
    /// The exit code (README, "Exit codes"): 2 for a bad run name, an
    /// unusable run directory or another user's files (bad input), else 1.
    fn exit_code(&self) -> u8 {
        use safeswarm_wire::naming::NodeError;
        match self {
            Self::Name(_) | Self::Root(_) | Self::Node(NodeError::Root(_) | NodeError::Foreign { .. }) => exit::USAGE,
            _ => exit::RUNTIME,
        }
    }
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
        safeswarm_wire::naming::remove_namespace(&o.run);
    }
    result
}

/// The run's info, received within 2 s of its service's appearing.
fn receive_info(node: &Node<ipc::Service>, run: &RunName) -> Result<Option<RunInfo>, AttachError> {
    let Ok(service) = services::info(node, run, Access::Open) else {
        return Ok(None);
    };
    let sub = service.subscriber_builder().create()?;
    let t = Instant::now();
    while t.elapsed() < Duration::from_secs(2) {
        if let Some(x) = sub.receive()? {
            return Ok(Some(*x.payload()));
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    Ok(None)
}

/// Waits for the run's info; `None` when the user or a signal stopped the wait.
fn wait_for_info(
    o: &AttachOptions,
    node: &Node<ipc::Service>,
    display: &mut dyn Display,
    start: Instant,
) -> Result<Option<RunInfo>, AttachError> {
    let mut said_waiting = false;
    loop {
        if let Some(info) = receive_info(node, &o.run)? {
            return Ok(Some(info));
        }
        if !said_waiting {
            display.waiting(o.run.as_str(), o.wait);
            said_waiting = true;
        }
        // A live view in raw mode gets Ctrl-C as a key, not as a signal.
        if display.wants_stop() {
            return Ok(None);
        }
        if start.elapsed() > o.wait {
            return Err(AttachError::NoWorld { run: o.run.to_string(), waited: start.elapsed().as_secs_f64() });
        }
        std::thread::sleep(Duration::from_millis(20));
        if signals::requested().is_some() {
            return Ok(None);
        }
    }
}

/// [`attach`] without the final clean-up of the run's files.
fn attach_and_verify(o: &AttachOptions, display: &mut dyn Display) -> Result<(End, Summary), AttachError> {
    let start = Instant::now();
    let config = o.run.config()?;
    let node = create_node(&o.run, &config, &MONITOR_NODE.try_into()?)?;
    let Some(info) = wait_for_info(o, &node, display, start)? else {
        let s = Summary::empty("");
        display.finish(End::Interrupted, &s);
        return Ok((End::Interrupted, s));
    };
    let scenario = scenario_of(&info)?;
    let run = o.record.as_ref().and_then(|_| safeswarm_verify::record_run::of_attached(&info));
    let mut tracker = Tracker::new(&scenario, info.hash, o, run.as_ref())?;
    let end = follow(&node, o, &config, &info, &mut tracker, display)?;
    tracker.finish(end, start, display)
}

/// Follows the truth samples until the run ends, the world dies or a stop.
fn follow(
    node: &Node<ipc::Service>,
    o: &AttachOptions,
    config: &iceoryx2::config::Config,
    info: &RunInfo,
    tracker: &mut Tracker,
    display: &mut dyn Display,
) -> Result<End, AttachError> {
    // Listener first: a world waiting for this monitor starts on its
    // subscription, and its first wake-up must not be missed.
    let event = services::event(node, &o.run, services::TRUTH_EVENT, services::TRUTH_LISTENERS, Access::Open)?;
    let listener = event.listener_builder().create()?;
    let waitset = signals::waitset().create::<ipc::Service>()?;
    let _guard = waitset.attach_notification(&listener)?;
    let truth = services::truth(node, &o.run, Access::Open)?;
    let subscriber = truth.subscriber_builder().create()?;
    loop {
        waitset.wait_and_process_once_with_timeout(|_| CallbackProgression::Continue, POLL)?;
        // A wait cut short by a stop/continue (`Interrupt` without a
        // received signal) is not a request to stop.
        if signals::requested().is_some() || display.wants_stop() {
            return Ok(End::Interrupted);
        }
        let _ = listener.try_wait(|_| {});
        let mut any = false;
        while let Some(sample) = subscriber.receive()? {
            any = true;
            if let Some(end) = tracker.on_sample(sample.user_header(), sample.payload(), display)? {
                return Ok(end);
            }
        }
        if !any && !presence(config, WORLD_NODE).alive.contains(&info.world_pid) {
            return Ok(End::WorldGone);
        }
    }
}

/// What the monitor keeps from tick to tick: the verifier, the ledger, the
/// recording and the last sample unpacked (buffers reused, so a tick costs
/// no allocation once they have grown).
struct Tracker {
    scenario: Scenario,
    hash: u64,
    verifier: Verifier,
    ledger: Ledger,
    /// The running summary shown: the verifier's, the ledger merged in.
    live: Summary,
    recorder: Option<Recorder>,
    agents: Vec<AgentState>,
    obstacles: Vec<AgentState>,
    controls: Vec<Vec3>,
    nominal: Vec<Vec3>,
    flags: Vec<u32>,
    misses: Vec<u32>,
    active: Vec<u32>,
    faulted: Vec<bool>,
    last_tick: Option<u64>,
    lost: u64,
    rate: RateMeter,
}

impl Tracker {
    fn new(scenario: &Scenario, hash: u64, o: &AttachOptions, run: Option<&RunMeta>) -> Result<Self, AttachError> {
        let n = scenario.system.n_agents();
        Ok(Self {
            scenario: scenario.clone(),
            hash,
            verifier: Verifier::new(scenario),
            ledger: Ledger::new(n),
            live: Summary::empty(&scenario.name),
            recorder: o.record.as_ref().map(|p| Recorder::create_with(p, scenario, run)).transpose()?,
            agents: Vec::with_capacity(n),
            obstacles: Vec::new(),
            controls: Vec::with_capacity(n),
            nominal: Vec::with_capacity(n),
            flags: vec![0; n],
            misses: vec![0; n],
            active: vec![0; n],
            faulted: vec![false; n],
            last_tick: None,
            lost: 0,
            rate: RateMeter::default(),
        })
    }

    /// Checks one sample; `Some` when it ends the run.
    fn on_sample(
        &mut self,
        h: &TruthHeader,
        entries: &[TruthEntry],
        display: &mut dyn Display,
    ) -> Result<Option<End>, AttachError> {
        let n = self.flags.len();
        if h.hash != self.hash || h.n_agents as usize != n || entries.len() != n + h.n_obstacles as usize {
            self.ledger.rejected();
            return Ok(None);
        }
        if TruthKind::from_wire(h.kind) == Some(TruthKind::End) {
            return Ok(Some(End::RunEnded));
        }
        if self.last_tick.is_some_and(|l| h.tick <= l) {
            self.ledger.rejected();
            return Ok(None);
        }
        if let Some(l) = self.last_tick {
            self.lost += h.tick - l - 1;
        }
        self.last_tick = Some(h.tick);
        self.unpack(h, entries);
        if let Some((i, detail)) = self.runaway() {
            if self.verifier.current().runaway.is_none() {
                self.verifier.runaway(h.tick, i, detail);
            }
            return Ok(None);
        }
        if self.agents.iter().chain(&self.obstacles).any(|x| !x.is_finite()) {
            self.ledger.rejected();
            return Ok(None);
        }
        self.verify(h, display)?;
        Ok(None)
    }

    /// Unpacks a sample's entries; a newly faulted agent goes in the ledger,
    /// and a control the world replaced in its count.
    fn unpack(&mut self, h: &TruthHeader, entries: &[TruthEntry]) {
        let n = self.flags.len();
        self.agents.clear();
        self.controls.clear();
        self.nominal.clear();
        self.obstacles.clear();
        for (i, e) in entries.iter().enumerate() {
            if i >= n {
                self.obstacles.push(e.body.into());
                continue;
            }
            self.agents.push(e.body.into());
            self.controls.push(e.u.into());
            self.nominal.push(e.u_nominal.into());
            (self.flags[i], self.misses[i], self.active[i]) = (e.flags, e.misses, e.active);
            // The world's stage replaced this control: counted as the world
            // counts it, on the ticks this monitor sees.
            if e.flags & flags::REPLACED != 0 {
                self.ledger.guard_overrides(1);
            }
            let f = e.flags & flags::FAULT != 0;
            if f && !self.faulted[i] {
                self.ledger.fault(Event {
                    tick: h.tick,
                    t: h.t,
                    kind: if e.flags & flags::DEAD != 0 { EventKind::AgentDead } else { EventKind::AgentFault },
                    agents: vec![i],
                    detail: format!("the world applies agent {i}'s fault fallback"),
                });
            }
            self.faulted[i] = f;
        }
    }

    /// A runaway: the world flags it and stops; a control beyond the bound
    /// is one whatever the flags say (the same rule as the world's).
    fn runaway(&self) -> Option<(usize, String)> {
        (0..self.flags.len()).find_map(|i| {
            let bound = self.scenario.runaway(&self.controls[i]);
            (self.flags[i] & flags::RUNAWAY != 0 || bound.is_some()).then(|| {
                let detail = if !self.agents[i].is_finite() {
                    RUNAWAY_STATE.to_owned()
                } else if !self.controls[i].iter().all(|x| x.is_finite()) {
                    RUNAWAY_CONTROL_ERROR.to_owned()
                } else {
                    bound.unwrap_or_default()
                };
                (i, detail)
            })
        })
    }

    /// Verifies, records and shows the unpacked sample.
    fn verify(&mut self, h: &TruthHeader, display: &mut dyn Display) -> Result<(), AttachError> {
        let frame = Frame {
            tick: h.tick,
            t: h.t,
            agents: &self.agents,
            obstacles: &self.obstacles,
            leader: (h.has_leader != 0).then(|| h.leader.into()),
            controls: &self.controls,
            nominal: &self.nominal,
            outputs: None,
            grid: None,
        };
        let record = self.verifier.observe(&frame).clone();
        self.ledger.set_deadline_misses(&self.misses);
        self.live.clone_from(self.verifier.current());
        self.ledger.merge_into(&mut self.live);
        if let Some(r) = self.recorder.as_mut() {
            r.write_tick(&frame, &record)?;
            r.write_events(&self.live)?;
        }
        self.rate.tick();
        display.tick(&Snapshot {
            scenario: &self.scenario,
            tick: h.tick,
            t: h.t,
            record: &record,
            agents: &self.agents,
            obstacles: &self.obstacles,
            leader: frame.leader,
            flags: &self.flags,
            misses: &self.misses,
            active: &self.active,
            round_trip_us: safeswarm_os::clock::Nanos(h.round_trip_ns).as_micros_f64(),
            rate_hz: self.rate.hz(),
            lost: self.lost,
            summary: &self.live,
        });
        Ok(())
    }

    /// The summary of the ticks seen; the recording finished with its events.
    fn finish(mut self, end: End, start: Instant, display: &mut dyn Display) -> Result<(End, Summary), AttachError> {
        let mut summary = self.ledger.merged(self.verifier.summary(start.elapsed().as_secs_f64()));
        summary.lost_samples = self.lost;
        if let Some(r) = self.recorder.as_mut() {
            r.write_events(&summary)?;
            r.finish()?;
        }
        display.finish(end, &summary);
        Ok((end, summary))
    }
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
