//! Independent verification of a run: safety margins and the global
//! certificate from ground truth, with the same `control` functions the
//! agents use ([`Verifier`]); the runtime's own fault counters, kept apart
//! ([`Ledger`]); the summary both merge into ([`Summary`]); and the CSV
//! recording, CSV or MCAP ([`record::Recorder`]). No I/O but the recording's files, no
//! transport: the world and the monitor both build on it.
#![forbid(unsafe_code)]

pub mod beyond;
pub mod event;
pub mod ledger;
pub mod record;
pub mod record_csv;
pub mod record_mcap;
mod record_meta;
pub mod record_run;
pub mod record_scene;
mod record_scene_arrow;
mod record_scene_types;
pub mod stall;
pub mod summary;
pub mod verify;

pub use event::EventKind;
pub use ledger::Ledger;
pub use summary::{Event, Percentiles, Summary};
pub use verify::{AgentRecord, Frame, TickRecord, Verifier};
