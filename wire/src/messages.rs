//! The wire messages of docs/runtime.md §4: `#[repr(C)]`, fixed size (or a slice of a
//! fixed-size entry with a documented most length), `ZeroCopySend`, each with
//! an explicit, versioned type name and carrying the tick and the scenario
//! hash so that a receiver rejects a sample from another run, another
//! scenario, the past or the future.
//!
//! Enumerations travel as `u32` and are decoded with `from_wire`, so a
//! corrupt or lying sender cannot produce an invalid enum value.
//!
//! Vectors are `[f64; 3]` (2-D scenarios have z = 0). Times stamped `*_ns`
//! are CLOCK_MONOTONIC nanoseconds ([`safeswarm_os::clock::now_ns`]), which every
//! process on the host shares.

use iceoryx2::prelude::ZeroCopySend;
use safeswarm_control::{AgentState, Neighbor, Vec3};

use safeswarm_scenario::capacity::MAX_NEIGHBORS;

/// Capacity of the scenario path in [`RunInfo`] [bytes].
pub use safeswarm_scenario::capacity::PATH_CAPACITY;

/// A position and velocity.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("safeswarm.Body.v1")]
pub struct Body {
    /// Position p [m].
    pub p: [f64; 3],
    /// Velocity q [m/s].
    pub q: [f64; 3],
}

impl From<AgentState> for Body {
    fn from(x: AgentState) -> Self {
        Self { p: x.p.into(), q: x.q.into() }
    }
}

impl From<Body> for AgentState {
    fn from(b: Body) -> Self {
        AgentState { p: b.p.into(), q: b.q.into() }
    }
}

impl Body {
    /// Every component is finite.
    #[must_use]
    pub fn is_finite(&self) -> bool {
        self.p.iter().chain(&self.q).all(|v| v.is_finite())
    }
}

/// Clock mode of a run (docs/runtime.md §6 and §7).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// The world waits for every command.
    Lockstep = 0,
    /// A fixed tick rate; late commands are replaced by the last one.
    Realtime = 1,
}

/// Distribution of the injected compute jitter (`world stress --jitter-us`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JitterKind {
    /// Uniform on [0, J].
    Uniform = 0,
    /// Pareto with shape 2 and scale J/2 (mean J; heavy tail), capped at 100 J.
    Pareto = 1,
}

/// The static data of a run, published once by the world with history 1, so
/// an agent or monitor that attaches at any time reads it (docs/runtime.md §4). The
/// scenario itself is read from the file at `path`; its hash must equal
/// `hash` after the overrides recorded here are applied.
#[repr(C)]
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[type_name("safeswarm.RunInfo.v1")]
pub struct RunInfo {
    /// Hash of the resolved scenario ([`safeswarm_scenario::Scenario::hash`]).
    pub hash: u64,
    /// The world's process id.
    pub world_pid: u32,
    /// Agents N.
    pub n_agents: u32,
    /// Obstacles.
    pub n_obstacles: u32,
    /// Clock mode.
    pub mode: u32,
    /// Bit 0: δ_i is applied (0: `--no-safety`); bits 1–2: the `--safety`
    /// override (0 none, 1 paper, 2 sampled); bit 3: the futex wake path
    /// (`--wake futex`), see `run_info::safety_on` and `run_info::overrides`.
    pub safety: u32,
    /// `--agents N` of a stress run (0: the file's agents).
    pub agents_override: u32,
    /// Duration override [s] (NaN: the file's).
    pub duration: f64,
    /// Tick override [s] (NaN: the file's).
    pub dt: f64,
    /// Tick rate of the real-time mode [Hz] (0 in lockstep).
    pub rate_hz: f64,
    /// Injected fixed compute delay per agent and tick [µs].
    pub delay_us: f64,
    /// Injected jitter scale [µs].
    pub jitter_us: f64,
    /// Jitter distribution.
    pub jitter: u32,
    /// Bytes of `path` in use.
    pub path_len: u32,
    /// Seed of the injected jitter (agent i uses seed + i).
    pub seed: u64,
    /// The scenario file, absolute, UTF-8.
    pub path: [u8; PATH_CAPACITY],
}

impl RunInfo {
    /// The scenario path.
    #[must_use]
    pub fn path(&self) -> Option<&str> {
        self.path.get(..self.path_len as usize).and_then(|b| std::str::from_utf8(b).ok())
    }
}

/// What a sensing sample asks of the agent.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SensingKind {
    /// Compute the command of this tick.
    Tick = 0,
    /// The run is over: exit.
    Stop = 1,
    /// Answer at once with an empty command, no control work: the raw
    /// iceoryx2 floor the runtime's figures are compared with.
    Echo = 2,
}

/// One sensed agent or obstacle.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("safeswarm.Sensed.v1")]
pub struct Sensed {
    /// Index in V_o (agents 0..N, then obstacles).
    pub index: u32,
    /// Padding (0).
    pub reserved: u32,
    /// Its state.
    pub body: Body,
}

/// World → agent i, every tick (the sensing service, docs/runtime.md §6): its own state,
/// and only the agents and obstacles with d_ij < R (at most
/// [`MAX_NEIGHBORS`], the nearest), and the leader if informed. Sealed by
/// the world with agent i's key ([`crate::auth::Key::seal_sensing`]), so the
/// agent acts only on what the world sent.
#[repr(C)]
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[type_name("safeswarm.Sensing.v2")]
pub struct Sensing {
    /// Tick k.
    pub tick: u64,
    /// Scenario hash.
    pub hash: u64,
    /// When the world published it [ns].
    pub sent_ns: u64,
    /// Tick or stop.
    pub kind: u32,
    /// Entries of `neighbors` in use.
    pub n_neighbors: u32,
    /// 1 if `leader` is sensed.
    pub has_leader: u32,
    /// Padding (0).
    pub reserved: u32,
    /// x_i.
    pub own: Body,
    /// The leader's state (when `has_leader`).
    pub leader: Body,
    /// Sensed entities, in increasing index.
    pub neighbors: [Sensed; MAX_NEIGHBORS],
    /// SipHash-2-4-128 of every field above except the unused entries of
    /// `neighbors`, keyed by agent i's key: `[h1, h2]`.
    pub mac: [u64; 2],
}

impl Sensing {
    /// A sample of tick k (its unused neighbour slots zero).
    #[must_use]
    pub fn new(tick: u64, hash: u64, own: AgentState, neighbors: &[Neighbor], leader: Option<AgentState>) -> Self {
        let mut s = Self {
            tick: 0,
            hash: 0,
            sent_ns: 0,
            kind: 0,
            n_neighbors: 0,
            has_leader: 0,
            reserved: 0,
            own: Body::default(),
            leader: Body::default(),
            neighbors: [Sensed::default(); MAX_NEIGHBORS],
            mac: [0; 2],
        };
        s.set_in_use(tick, hash, own, neighbors, leader);
        s
    }

    /// Makes `self` a sample of tick k, as [`Sensing::new`] would, writing
    /// every field (`sent_ns` and `mac` 0) but only the first
    /// `neighbors.len()` slots (at most [`MAX_NEIGHBORS`]): the other slots
    /// keep what they held, and nothing reads them (the count bounds every
    /// reader and the seal). For a buffer reused from tick to tick, so a
    /// tick touches a few cache lines of it instead of all 3.7 KB.
    pub fn set_in_use(
        &mut self,
        tick: u64,
        hash: u64,
        own: AgentState,
        neighbors: &[Neighbor],
        leader: Option<AgentState>,
    ) {
        let used = neighbors.len().min(MAX_NEIGHBORS);
        (self.tick, self.hash, self.sent_ns, self.kind) = (tick, hash, 0, SensingKind::Tick as u32);
        (self.n_neighbors, self.has_leader, self.reserved) = (used as u32, u32::from(leader.is_some()), 0);
        self.own = own.into();
        self.leader = leader.map(Body::from).unwrap_or_default();
        for (slot, n) in self.neighbors.iter_mut().zip(&neighbors[..used]) {
            *slot = Sensed { index: n.index, reserved: 0, body: n.state.into() };
        }
        self.mac = [0; 2];
    }

    /// The stop sample.
    #[must_use]
    pub fn stop(hash: u64) -> Self {
        let mut s = Self::new(u64::MAX, hash, AgentState::default(), &[], None);
        s.kind = SensingKind::Stop as u32;
        s
    }

    /// The sensed entities (`n_neighbors` clamped to the capacity).
    pub fn neighbors(&self) -> impl Iterator<Item = Neighbor> + '_ {
        self.neighbors[..(self.n_neighbors as usize).min(MAX_NEIGHBORS)]
            .iter()
            .map(|s| Neighbor { index: s.index, state: s.body.into() })
    }

    /// The leader, when sensed.
    #[must_use]
    pub fn leader(&self) -> Option<AgentState> {
        (self.has_leader != 0).then(|| self.leader.into())
    }

    /// Copies what is in use into `dst`: every field and the first
    /// `n_neighbors` slots (clamped to the capacity); `dst`'s other slots
    /// keep what they held. For a sample in shared memory: copied once,
    /// before its seal is checked, so no other process can change it
    /// between the check and its use; the unused slots (most of the 3.7
    /// KB) are neither read nor written, and `dst` is reused, so a tick
    /// touches a few cache lines where a whole copy touched 58, cold after
    /// a context switch.
    pub fn copy_in_use(&self, dst: &mut Self) {
        // Read once: the count bounds the copy and is what the copy carries.
        // SAFETY: `self` is a valid reference; a volatile read keeps the
        // compiler from reading the count again after another process
        // changed it.
        let n_neighbors = unsafe { std::ptr::read_volatile(&raw const self.n_neighbors) };
        let used = (n_neighbors as usize).min(MAX_NEIGHBORS);
        (dst.tick, dst.hash, dst.sent_ns) = (self.tick, self.hash, self.sent_ns);
        (dst.kind, dst.n_neighbors, dst.has_leader, dst.reserved) =
            (self.kind, n_neighbors, self.has_leader, self.reserved);
        (dst.own, dst.leader, dst.mac) = (self.own, self.leader, self.mac);
        dst.neighbors[..used].copy_from_slice(&self.neighbors[..used]);
    }
}

/// How the agent fared.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CommandStatus {
    /// `u` is the command of `tick`.
    Ok = 0,
    /// The agent has connected and read the run's static data (tick unused).
    Hello = 1,
    /// The control could not be computed (non-finite input or output, see
    /// `ControlError`); `u` is not meaningful.
    ControlError = 2,
    /// The agent rejected the sensing sample (hash or NaN); `u` unused.
    Rejected = 3,
    /// The answer to an `Echo` sensing sample (the raw floor); `u` unused.
    Echo = 4,
}

/// Agent i → world, every tick: u_i = û_i + δ_i (5) and its diagnostics,
/// sealed by the agent's key ([`crate::auth`]): `mac` covers every field
/// before it, so the world integrates only what the process it spawned sent.
///
/// 200 bytes, no padding: 5 `u64`, 4 `u32`, 16 `f64`, then the MAC.
#[repr(C)]
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[type_name("safeswarm.Command.v2")]
pub struct Command {
    /// The sensing tick this answers.
    pub tick: u64,
    /// Scenario hash.
    pub hash: u64,
    /// When the agent received the sensing sample [ns].
    pub received_ns: u64,
    /// When the agent sent this [ns].
    pub sent_ns: u64,
    /// Time spent in `System::control` [ns].
    pub compute_ns: u64,
    /// Status.
    pub status: u32,
    /// Factors of B_i with non-zero gradient.
    pub active: u32,
    /// The agent's process id.
    pub pid: u32,
    /// Preserved links whose partner was not sensed.
    pub lost_links: u32,
    /// u_i [m/s²].
    pub u: [f64; 3],
    /// û_i.
    pub u_nominal: [f64; 3],
    /// δ_i (21).
    pub delta: [f64; 3],
    /// B_i (20).
    pub barrier: f64,
    /// a_i (22b).
    pub a: f64,
    /// b_i (22a).
    pub b: [f64; 3],
    /// c_i(x_i).
    pub c: f64,
    /// h_i⁰ (17).
    pub h0: f64,
    /// SipHash-2-4-128 of every field above (their little-endian bytes in
    /// order), keyed by the agent's key: `[h1, h2]` ([`crate::auth::Key::mac`]).
    pub mac: [u64; 2],
}

impl Command {
    /// A command with every figure zero, from this process.
    #[must_use]
    pub fn empty(tick: u64, hash: u64, status: CommandStatus) -> Self {
        Self::from_pid(tick, hash, status, std::process::id())
    }

    /// [`Command::empty`] from process `pid` (an agent knows its own: one
    /// `getpid` at start instead of one per command).
    #[must_use]
    pub fn from_pid(tick: u64, hash: u64, status: CommandStatus, pid: u32) -> Self {
        Self {
            tick,
            hash,
            received_ns: 0,
            sent_ns: 0,
            compute_ns: 0,
            status: status as u32,
            active: 0,
            pid,
            lost_links: 0,
            u: [0.0; 3],
            u_nominal: [0.0; 3],
            delta: [0.0; 3],
            barrier: 0.0,
            a: 0.0,
            b: [0.0; 3],
            c: 0.0,
            h0: 0.0,
            mac: [0; 2],
        }
    }

    /// u_i.
    #[must_use]
    pub fn u(&self) -> Vec3 {
        self.u.into()
    }

    /// Every figure the world integrates or reports is finite.
    #[must_use]
    pub fn is_finite(&self) -> bool {
        self.u.iter().chain(&self.u_nominal).chain(&self.delta).all(|v| v.is_finite())
    }
}

/// Kind of a truth sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TruthKind {
    /// The state at `tick`.
    Tick = 0,
    /// The run is over (the entries repeat the last tick).
    End = 1,
}

/// Header of a truth sample.
#[repr(C)]
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[type_name("safeswarm.TruthHeader.v1")]
pub struct TruthHeader {
    /// Tick k.
    pub tick: u64,
    /// t = k dt [s].
    pub t: f64,
    /// Scenario hash.
    pub hash: u64,
    /// When the world published it [ns].
    pub sent_ns: u64,
    /// Round trip of this tick: sensing published → last command in [ns].
    pub round_trip_ns: u64,
    /// Tick or end.
    pub kind: u32,
    /// Agents N (the first N entries).
    pub n_agents: u32,
    /// Obstacles (the entries after the agents).
    pub n_obstacles: u32,
    /// 1 if `leader` holds the leader's state.
    pub has_leader: u32,
    /// The leader.
    pub leader: Body,
}

impl Default for TruthHeader {
    fn default() -> Self {
        Self {
            tick: 0,
            t: 0.0,
            hash: 0,
            sent_ns: 0,
            round_trip_ns: 0,
            kind: TruthKind::Tick as u32,
            n_agents: 0,
            n_obstacles: 0,
            has_leader: 0,
            leader: Body::default(),
        }
    }
}

/// Per-agent flags in a truth entry.
pub mod flags {
    /// This tick's command missed its deadline; the last one is applied.
    pub const MISSED: u32 = 1;
    /// The agent is under its fault fallback (dead, hung or invalid data).
    pub const FAULT: u32 = 1 << 1;
    /// The agent's process is dead.
    pub const DEAD: u32 = 1 << 2;
    /// This tick's command was rejected (hash, tick or NaN).
    pub const REJECTED: u32 = 1 << 3;
    /// The agent is on the nominal controller alone (`--no-safety`).
    pub const NO_SAFETY: u32 = 1 << 4;
    /// The run stops at this sample: this agent's control ran away (its
    /// norm above the scenario's `runaway_control_norm`, or not computable:
    /// NaN) or its state became non-finite. The control is not applied.
    pub const RUNAWAY: u32 = 1 << 5;
    /// The world replaced the agent's control this tick with its rule's own
    /// choice from the truth: guarded mode's actuator stage (docs/design.md
    /// §21) or sampled mode's held-command check ((S16), §20). The entry's
    /// `u` is the replacement; its `barrier` and `active` are still the
    /// agent's report.
    pub const REPLACED: u32 = 1 << 6;
}

/// The runaway detail of an agent whose control could not be computed (the
/// world and every monitor report it in these words).
pub const RUNAWAY_CONTROL_ERROR: &str = "the agent's control could not be computed (non-finite)";
/// The runaway detail of a state that became non-finite.
pub const RUNAWAY_STATE: &str = "the state became non-finite";

/// One body of a truth sample: an agent (with the control applied over the
/// next tick) or an obstacle (controls zero).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("safeswarm.TruthEntry.v1")]
pub struct TruthEntry {
    /// Its state.
    pub body: Body,
    /// Applied u_i.
    pub u: [f64; 3],
    /// The nominal part û_i of the applied control.
    pub u_nominal: [f64; 3],
    /// B_i the agent reported.
    pub barrier: f64,
    /// [`flags`].
    pub flags: u32,
    /// Deadline misses of this agent so far.
    pub misses: u32,
    /// Active factors the agent reported.
    pub active: u32,
    /// Padding (0).
    pub reserved: u32,
}

/// Decodes a wire `u32` into one of the enumerations above.
macro_rules! from_wire {
    ($t:ident { $($v:ident),* }) => {
        impl $t {
            /// The value a wire `u32` stands for, if any.
            #[must_use]
            pub fn from_wire(v: u32) -> Option<Self> {
                $(if v == Self::$v as u32 { return Some(Self::$v); })*
                None
            }
        }
    };
}
from_wire!(Mode { Lockstep, Realtime });
from_wire!(JitterKind { Uniform, Pareto });
from_wire!(SensingKind { Tick, Stop, Echo });
from_wire!(CommandStatus { Ok, Hello, ControlError, Rejected, Echo });
from_wire!(TruthKind { Tick, End });

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_reused_sample_is_rewritten_only_where_it_is_in_use() {
        let own = AgentState { p: Vec3::new(1.0, 2.0, 0.0), q: Vec3::new(0.0, 0.5, 0.0) };
        let nb: Vec<Neighbor> = (0..2).map(|j| Neighbor { index: j + 4, state: own }).collect();
        // A buffer that held an earlier sample with more entries and a seal.
        let mut before = Sensing::new(3, 9, AgentState::default(), &[nb[0]; 5], Some(own));
        (before.sent_ns, before.mac, before.reserved) = (77, [1, 2], 7);
        let mut s = before;
        s.set_in_use(8, 11, own, &nb, None);
        assert_eq!((s.tick, s.hash, s.sent_ns, s.kind, s.n_neighbors), (8, 11, 0, SensingKind::Tick as u32, 2));
        assert_eq!((s.has_leader, s.reserved, s.mac), (0, 0, [0, 0]));
        assert_eq!((s.own, s.leader), (Body::from(own), Body::default()));
        let want = |index| Sensed { index, reserved: 0, body: own.into() };
        assert_eq!(s.neighbors[..2], [want(4), want(5)]);
        assert_eq!(s.neighbors[2..5], before.neighbors[2..5], "slots past the count are left as they were");
        let fresh = Sensing::new(8, 11, own, &nb, Some(own));
        assert_eq!(
            (fresh.has_leader, fresh.leader, fresh.neighbors[..2].to_vec()),
            (1, Body::from(own), vec![want(4), want(5)])
        );
        assert!(fresh.neighbors[2..].iter().all(|n| *n == Sensed::default()), "a new sample's unused slots are zero");
    }

    #[test]
    fn sensing_has_no_padding() {
        // Every byte is a field, so any bytes in shared memory are a valid
        // sample (the world's loaned slots rely on it).
        let fields =
            3 * 8 + 4 * 4 + 2 * std::mem::size_of::<Body>() + MAX_NEIGHBORS * std::mem::size_of::<Sensed>() + 16;
        assert_eq!(std::mem::size_of::<Sensing>(), fields);
        assert_eq!(std::mem::size_of::<Sensed>(), 4 + 4 + std::mem::size_of::<Body>());
        assert_eq!(std::mem::size_of::<Body>(), 6 * 8);
    }

    #[test]
    fn enums_round_trip_and_reject_unknown_values() {
        for m in [Mode::Lockstep, Mode::Realtime] {
            assert_eq!(Mode::from_wire(m as u32), Some(m));
        }
        for s in [
            CommandStatus::Ok,
            CommandStatus::Hello,
            CommandStatus::ControlError,
            CommandStatus::Rejected,
            CommandStatus::Echo,
        ] {
            assert_eq!(CommandStatus::from_wire(s as u32), Some(s));
        }
        assert_eq!(CommandStatus::from_wire(7), None);
        assert_eq!(TruthKind::from_wire(u32::MAX), None);
    }

    #[test]
    fn sensing_round_trips_neighbors_and_leader() {
        let own = AgentState { p: Vec3::new(1.0, 2.0, 0.0), q: Vec3::new(0.5, 0.0, 0.0) };
        let nb = [Neighbor { index: 3, state: own }, Neighbor { index: 9, state: AgentState::default() }];
        let s = Sensing::new(7, 42, own, &nb, Some(own));
        assert_eq!(s.neighbors().collect::<Vec<_>>(), nb);
        assert_eq!(s.leader(), Some(own));
        assert_eq!(AgentState::from(s.own), own);
        let mut lying = s;
        lying.n_neighbors = u32::MAX;
        assert_eq!(lying.neighbors().count(), MAX_NEIGHBORS);
    }

    #[test]
    fn type_names_are_explicit() {
        // SAFETY: type_name has no preconditions; it is unsafe only by trait design.
        let names =
            unsafe { [RunInfo::type_name(), Sensing::type_name(), Command::type_name(), TruthEntry::type_name()] };
        assert_eq!(
            names,
            ["safeswarm.RunInfo.v1", "safeswarm.Sensing.v2", "safeswarm.Command.v2", "safeswarm.TruthEntry.v1"]
        );
    }

    #[test]
    fn command_layout_is_plain_and_the_mac_comes_last() {
        // A mirror in another language (Python ctypes, C) relies on this.
        assert_eq!(std::mem::size_of::<Command>(), 200);
        assert_eq!(std::mem::align_of::<Command>(), 8);
        assert_eq!(std::mem::offset_of!(Command, status), 40);
        assert_eq!(std::mem::offset_of!(Command, pid), 48);
        assert_eq!(std::mem::offset_of!(Command, u), 56);
        assert_eq!(std::mem::offset_of!(Command, h0), 176);
        assert_eq!(std::mem::offset_of!(Command, mac), crate::auth::MAC_INPUT_LEN);
    }
}
