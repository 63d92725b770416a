//! The one-wake-up tick path (docs/runtime.md, "One wake-up each way"): a
//! small shared-memory segment per run holding three futex words, so that a
//! tick costs the world one system call to wake every agent and one wake-up
//! when the last reply is in, instead of one event notification per agent
//! each way.
//!
//! After the words, the segment holds a slot per agent
//! (`wake_slots.rs`): the world writes each agent's sealed sample
//! there and the agent its sealed command, so a tick moves no message
//! through iceoryx2 (its services still carry the connection, the raw
//! floor, the answers, the stop and every tick once the segment is left).
//! A slot is written and read under a sequence word, never trusted: what
//! is read is copied and its seal checked, as for a message of iceoryx2.
//!
//! - `tick`: two words, one per wave, each the tick's generation
//!   ([`generation_of`] its tick number). Agents `0..split` sleep on wave
//!   0's, the rest on wave 1's (`split` is written once, at creation). The
//!   world opens the tick's reply count ([`WakeWorld::prepare`]), publishes
//!   a wave's sensing samples, then stores the generation in its word and
//!   wakes all its sleepers with one `FUTEX_WAKE` ([`WakeWorld::start`]): at
//!   most two system calls a tick, whatever the number of agents. An agent
//!   sleeps while its word still holds the generation it last handled
//!   ([`WakeAgent::wait_tick`]). With `--rt-place shared` wave 1 is the
//!   agents on the world's CPU, so the other CPU's agents start while the
//!   world still publishes the rest (docs/runtime.md §18).
//! - `replies`: the generation's low 16 bits in its high half and the count
//!   of replies in its low half. After publishing its command, an agent counts itself in
//!   ([`WakeAgent::replied`]); the reply that brings the count to the number
//!   the world expects (or past it) wakes the world, and only that one.
//! - `expected`: how many replies the world waits for this tick.
//!
//! Nothing in the segment is trusted (docs/runtime.md §18, "What is
//! checked in the segment"). A reply count only wakes the world early; the
//! world then reads and validates every command as before and, if one is
//! missing, sleeps again until its deadline. A dead, hung or paused agent
//! that never counts itself in leaves the count short, and the world's wait
//! ends at the tick's deadline. There is no stop word: an agent stops only
//! on the world's sealed `Stop` sample. Every use checks the segment
//! ([`Corrupt`]): a file shrunk under its mapping (the SIGBUS is caught,
//! [`safeswarm_os::sigbus`]), a magic or layout word changed, a word that wakes a process
//! again and again. A process that finds one stops using the segment and
//! goes on over the events path; the world marks the segment closed and
//! wakes every sleeper, so the agents follow at once.
//!
//! No wake-up is lost: every sleeper passes the value it last saw, and the
//! kernel sleeps only while the word still holds it ([`crate::futex`]).

#[path = "wake_segment.rs"]
mod segment;
#[path = "wake_slots.rs"]
mod slots;
#[path = "wake_window.rs"]
mod window;

#[path = "wake_agent.rs"]
mod agent;
#[path = "wake_world.rs"]
mod world;

use std::path::PathBuf;

use crate::naming::RunName;
pub use agent::WakeAgent;
pub use segment::{Corrupt, WAVES, populated, wave_of};
pub use world::WakeWorld;

/// How a tick wakes the agents and the world (`--wake`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum WakePath {
    /// One iceoryx2 event per agent each way (the default; the raw floor
    /// always measures this path).
    #[default]
    Events,
    /// One futex wake for every agent, and one for the world when the last
    /// reply is in (this module).
    Futex,
}

impl WakePath {
    /// The path's name on the command line (`events`, `futex`).
    #[must_use]
    pub const fn name(self) -> &'static str {
        match self {
            Self::Events => "events",
            Self::Futex => "futex",
        }
    }
}

impl std::str::FromStr for WakePath {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "events" => Ok(Self::Events),
            "futex" => Ok(Self::Futex),
            _ => Err(format!("{s:?} is not a wake path (events or futex)")),
        }
    }
}

/// Most agents a segment counts (the count has 16 bits).
pub const MAX_AGENTS: usize = u16::MAX as usize;

/// Wake-ups without a reply in between after which an agent calls its tick
/// word a storm (a legitimate tick wakes an agent once, and it answers;
/// a few stale, forged or stop samples in a row are not answered) [count].
pub const AGENT_STORM: u32 = 16;

/// Ticks in a row an agent answers after a timed-out wait while its tick
/// word does not show them, after which it leaves the segment
/// ([`Corrupt::Undriven`]) [ticks]. One: a world that drives the segment
/// moves the word microseconds after the wave's samples are out, and an
/// agent that waited its whole poll for nothing and then finds a sample in
/// that window is a rare race, whose cost is only the events path.
pub const UNDRIVEN_TICKS: u32 = 1;

/// Ticks in a row whose every command came while the reply count stayed
/// short, after which the world leaves the segment ([`Corrupt::Uncounted`])
/// [ticks].
pub const UNCOUNTED_TICKS: u32 = 3;

/// Wake-ups of the world's reply word in one tick beyond twice the number
/// of agents after which the world calls it a storm (each agent moves the
/// word once a tick and wakes the world at most once) [count].
pub const WORLD_STORM_SLACK: u32 = 8;

/// The segment cannot be made or used.
#[derive(Debug, thiserror::Error)]
pub enum WakeError {
    /// Creating, opening or sizing the file failed.
    #[error("wake segment {path}: {what}: {source}")]
    File {
        /// The file.
        path: PathBuf,
        /// The step that failed.
        what: &'static str,
        /// The OS error.
        source: std::io::Error,
    },
    /// The file is not a wake segment this process can trust.
    #[error("wake segment {path}: {rule}")]
    Invalid {
        /// The file.
        path: PathBuf,
        /// The rule it broke.
        rule: String,
    },
    /// The SIGBUS guard of the mapping could not be set up.
    #[error("wake segment {path}: {source}")]
    Guard {
        /// The file.
        path: PathBuf,
        /// Why.
        source: safeswarm_os::sigbus::GuardError,
    },
    /// The world made the segment with this agent on its events (it does
    /// not take its program for its own, or the agent is behind a bridge):
    /// not an error of the segment, the agent just stays on the events path.
    #[error("wake segment {path}: agent {id} wakes on its events, not on this segment")]
    Outside {
        /// The file.
        path: PathBuf,
        /// The agent.
        id: usize,
    },
    /// More agents than a segment counts.
    #[error("{agents} agents: a wake segment counts at most {MAX_AGENTS}")]
    TooMany {
        /// The run's agents.
        agents: usize,
    },
}

/// The segment's file: `/dev/shm/<run's shared-memory prefix>wake`, so the
/// run's cleanup removes it with the rest of its namespace.
#[must_use]
pub fn path(run: &RunName) -> PathBuf {
    PathBuf::from(format!("/dev/shm/{}wake", run.shm_prefix()))
}

/// Why an agent's [`WakeAgent::wait_tick`] returned.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TickWake {
    /// A new tick: its generation.
    Tick(u32),
    /// The deadline passed with no new tick.
    TimedOut,
    /// A signal arrived.
    Interrupted,
    /// The segment can no longer be used: go on over the events path.
    Corrupt(Corrupt),
}

/// Why the world's [`WakeWorld::wait_replies`] returned.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ReplyWake {
    /// The reply count may have changed: read the commands.
    Replies,
    /// The deadline passed.
    TimedOut,
    /// A signal arrived.
    Interrupted,
    /// The segment can no longer be used: go on over the events path.
    Corrupt(Corrupt),
}

/// The generation of tick `tick`: never 0 (0 says no tick has started)
/// and never [`PRIME`], so an agent knows from a sample's tick which count
/// to join.
#[must_use]
pub const fn generation_of(tick: u64) -> u32 {
    (tick % (u32::MAX as u64 - 1)) as u32 + 1
}

/// The generation the world stores in every tick word before its first
/// tick ([`WakeWorld::prime`]; no tick has it): an agent that finds it
/// adopts the segment, counts itself in and sleeps on its tick word, so
/// the first tick wakes it there and not over its events (docs/runtime.md
/// §18, "Onto the segment before the first tick").
pub const PRIME: u32 = u32::MAX;

/// The reply word of `generation` with `count` replies.
const fn stamp(generation: u32, count: u32) -> u32 {
    (generation & 0xFFFF) << 16 | count
}

#[cfg(test)]
#[path = "wake_tests.rs"]
mod tests;

#[cfg(test)]
#[path = "wake_corrupt_tests.rs"]
mod corrupt_tests;
