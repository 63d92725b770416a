//! The MCAP recording: JSON messages (message encoding `json`, schemas in
//! JSON Schema, declared in the file) on seven channels:
//!
//! | topic | schema | one message |
//! |---|---|---|
//! | `/agents` | `safeswarm.Agent` | per agent per tick: p, q, u, û, c, h⁰, B, ‖δ‖, closest d |
//! | `/certificate` | `safeswarm.Tick` | per tick: ln H (23), its margin, the minimum distances, the leader |
//! | `/obstacles` | `safeswarm.Obstacles` | per tick, when the scenario has obstacles: every p and q |
//! | `/events` | `safeswarm.Event` | per violation or fault of the summary |
//! | `/scene` | `foxglove.SceneUpdate` | every 50 ms of simulated time: the scene the tools draw ([`crate::record_scene`]) |
//! | `/log` | `foxglove.Log` | per violation (ERROR) or fault (WARNING) |
//! | `/tf` | `foxglove.FrameTransforms` | with every scene: `world` → `agent_i` at each agent's p |
//!
//! Each message's log time is its simulated time t = k dt [ns]; its publish
//! time is the wall clock when it was written [ns since the Unix epoch]. The
//! metadata record `safeswarm` holds, under key `meta`, the same JSON as a
//! CSV's sidecar; it is written at the end. The metadata record
//! `safeswarm.run` ([`crate::record_run`]: the scenario's text, the options,
//! the versions) is written at the start, after the channels. No compression (the file stays
//! readable by every reader).
//!
//! A killed writer: the messages go in chunks of [`CHUNK_BYTES`], each on
//! disk once complete; the schemas and channels are the first chunk, written
//! at once, and the `/agents` channel carries, under its metadata key
//! [`START_META_KEY`], the metadata as at the start (the obstacles at their
//! start positions). A file cut anywhere is read up to its last complete
//! chunk, its metadata from that key when the `safeswarm` record is missing.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::time::{SystemTime, UNIX_EPOCH};

use mcap::records::{MessageHeader, Metadata};
use safeswarm_control::Vec3;
use safeswarm_scenario::Scenario;
use serde::Serialize;

use crate::record::RecordError;
use crate::record_meta::{Tracks, meta_json};
use crate::record_run::{RUN_RECORD, RunMeta};
use crate::record_scene;
use crate::summary::{Event, Summary};
use crate::verify::{Frame, TickRecord};

/// Target size of one MCAP chunk [bytes] (256 KiB, uncompressed; a chunk
/// closes at the first message past it): about what a killed writer loses
/// at most, the chunk it was writing.
pub const CHUNK_BYTES: u64 = 256 * 1024;

/// The `/agents` channel's metadata key holding the recording's metadata as
/// at the start (for a file whose writer died before its end).
pub const START_META_KEY: &str = "safeswarm.meta";

const NUMBER: &str = r#"{"type":["number","null"]}"#;
const VECTOR: &str = r#"{"type":"array","items":{"type":"number"}}"#;

/// A JSON Schema of an object whose fields are all numbers or vectors.
fn schema(title: &str, numbers: &[&str], vectors: &[&str], extra: &str) -> String {
    let mut props: Vec<String> = numbers.iter().map(|n| format!(r#""{n}":{NUMBER}"#)).collect();
    props.extend(vectors.iter().map(|v| format!(r#""{v}":{VECTOR}"#)));
    if !extra.is_empty() {
        props.push(extra.to_owned());
    }
    format!(r#"{{"title":"{title}","type":"object","properties":{{{}}}}}"#, props.join(","))
}

/// One agent at one tick (`/agents`).
#[derive(Serialize)]
struct AgentMsg<'a> {
    tick: u64,
    t: f64,
    agent: usize,
    p: &'a [f64],
    q: &'a [f64],
    u: &'a [f64],
    u_nominal: &'a [f64],
    c: f64,
    h0: f64,
    #[serde(rename = "B")]
    barrier: f64,
    delta_norm: f64,
    /// null when nothing is within R.
    min_d: f64,
}

/// The figures of one tick (`/certificate`).
#[derive(Serialize)]
struct TickMsg {
    tick: u64,
    t: f64,
    #[serde(rename = "ln_H")]
    ln_h: Option<f64>,
    certificate_margin: Option<f64>,
    min_agent_distance: f64,
    min_obstacle_distance: f64,
    leader: Option<Vec<f64>>,
}

#[derive(Serialize)]
struct ObstacleMsg {
    p: Vec<f64>,
    q: Vec<f64>,
}

/// The obstacles of one tick (`/obstacles`).
#[derive(Serialize)]
struct ObstaclesMsg {
    tick: u64,
    t: f64,
    obstacles: Vec<ObstacleMsg>,
}

/// A summary event (`/events`).
#[derive(Serialize)]
struct EventMsg<'a> {
    /// "violation" or "fault".
    class: &'static str,
    #[serde(flatten)]
    event: &'a Event,
}

#[derive(Debug, Clone, Copy)]
struct Channels {
    agents: u16,
    tick: u16,
    obstacles: u16,
    events: u16,
    scene: u16,
    log: u16,
    tf: u16,
}

/// Writes the MCAP as the run goes.
pub(crate) struct McapRecorder {
    writer: Option<mcap::Writer<BufWriter<File>>>,
    path: PathBuf,
    dim: usize,
    channels: Channels,
    sequence: [u32; 7],
    events_written: (usize, usize),
    tracks: Tracks,
    scenario: Scenario,
    buf: Vec<u8>,
}

fn add_channels(w: &mut mcap::Writer<BufWriter<File>>, start_meta: String) -> mcap::McapResult<Channels> {
    let agent = schema(
        "safeswarm.Agent",
        &["tick", "t", "agent", "c", "h0", "B", "delta_norm", "min_d"],
        &["p", "q", "u", "u_nominal"],
        "",
    );
    let tick = schema(
        "safeswarm.Tick",
        &["tick", "t", "ln_H", "certificate_margin", "min_agent_distance", "min_obstacle_distance"],
        &[],
        r#""leader":{"type":["array","null"],"items":{"type":"number"}}"#,
    );
    let obstacle = format!(r#"{{"type":"object","properties":{{"p":{VECTOR},"q":{VECTOR}}}}}"#);
    let obstacles = schema(
        "safeswarm.Obstacles",
        &["tick", "t"],
        &[],
        &format!(r#""obstacles":{{"type":"array","items":{obstacle}}}"#),
    );
    let event = schema(
        "safeswarm.Event",
        &["tick", "t"],
        &["agents"],
        r#""class":{"type":"string"},"kind":{"type":"string"},"detail":{"type":"string"}"#,
    );
    let none = BTreeMap::new();
    let start = BTreeMap::from([(START_META_KEY.to_owned(), start_meta)]);
    let mut channel = |topic: &str, name: &str, s: &str, metadata: &BTreeMap<String, String>| {
        let id = w.add_schema(name, "jsonschema", s.as_bytes())?;
        w.add_channel(id, topic, "json", metadata)
    };
    Ok(Channels {
        agents: channel("/agents", "safeswarm.Agent", &agent, &start)?,
        tick: channel("/certificate", "safeswarm.Tick", &tick, &none)?,
        obstacles: channel("/obstacles", "safeswarm.Obstacles", &obstacles, &none)?,
        events: channel("/events", "safeswarm.Event", &event, &none)?,
        scene: channel("/scene", "foxglove.SceneUpdate", record_scene::SCENE_SCHEMA, &none)?,
        log: channel("/log", "foxglove.Log", record_scene::LOG_SCHEMA, &none)?,
        tf: channel("/tf", "foxglove.FrameTransforms", record_scene::TF_SCHEMA, &none)?,
    })
}

fn wall_ns() -> u64 {
    SystemTime::now().duration_since(UNIX_EPOCH).map_or(0, |d| u64::try_from(d.as_nanos()).unwrap_or(u64::MAX))
}

/// Simulated time t [s] as MCAP nanoseconds (negative or non-finite: 0).
fn sim_ns(t: f64) -> u64 {
    if t.is_finite() && t > 0.0 { (t * 1e9).round() as u64 } else { 0 }
}

impl McapRecorder {
    pub(crate) fn create(path: &Path, scenario: &Scenario, run: Option<&RunMeta>) -> Result<Self, RecordError> {
        let file = File::create(path).map_err(|source| RecordError::Io { path: path.to_path_buf(), source })?;
        let mcap_err = |source| RecordError::Mcap { path: path.to_path_buf(), source };
        let mut writer = mcap::WriteOptions::new()
            .compression(None)
            .chunk_size(Some(CHUNK_BYTES))
            .profile("")
            .library(concat!("safeswarm ", env!("CARGO_PKG_VERSION")))
            .create(BufWriter::with_capacity(1 << 20, file))
            .map_err(mcap_err)?;
        let start = meta_json(scenario, &Tracks::at_start(scenario))
            .map_err(|e| RecordError::Io { path: path.to_path_buf(), source: e.into() })?;
        let channels = add_channels(&mut writer, start).map_err(mcap_err)?;
        if let Some(run) = run {
            let metadata =
                run.to_metadata().map_err(|e| RecordError::Io { path: path.to_path_buf(), source: e.into() })?;
            writer.write_metadata(&Metadata { name: RUN_RECORD.into(), metadata }).map_err(mcap_err)?;
        }
        writer.flush().map_err(mcap_err)?;
        Ok(Self {
            writer: Some(writer),
            path: path.to_path_buf(),
            dim: scenario.dim(),
            channels,
            sequence: [0; 7],
            events_written: (0, 0),
            tracks: Tracks::new(scenario),
            scenario: scenario.clone(),
            buf: Vec::with_capacity(512),
        })
    }

    fn mcap_err(&self) -> impl FnOnce(mcap::McapError) -> RecordError + use<> {
        let path = self.path.clone();
        move |source| RecordError::Mcap { path, source }
    }

    fn vec(&self, v: &Vec3) -> Vec<f64> {
        v.iter().take(self.dim).copied().collect()
    }

    /// Serializes `msg` and writes it on channel `slot` at simulated time `t`.
    fn put<T: Serialize>(&mut self, slot: usize, t: f64, msg: &T) -> Result<(), RecordError> {
        self.buf.clear();
        serde_json::to_writer(&mut self.buf, msg)
            .map_err(|e| RecordError::Io { path: self.path.clone(), source: e.into() })?;
        let c = self.channels;
        let ids = [c.agents, c.tick, c.obstacles, c.events, c.scene, c.log, c.tf];
        let header = MessageHeader {
            channel_id: ids[slot],
            sequence: self.sequence[slot],
            log_time: sim_ns(t),
            publish_time: wall_ns(),
        };
        self.sequence[slot] = self.sequence[slot].wrapping_add(1);
        let err = self.mcap_err();
        match self.writer.as_mut() {
            Some(w) => w.write_to_known_channel(&header, &self.buf).map_err(err),
            None => Ok(()),
        }
    }

    pub(crate) fn write_tick(&mut self, frame: &Frame<'_>, record: &TickRecord) -> Result<(), RecordError> {
        let (tick, t) = (frame.tick, frame.t);
        for (i, x) in frame.agents.iter().enumerate() {
            let a = &record.agents[i];
            let (p, q) = (self.vec(&x.p), self.vec(&x.q));
            let (u, un) = (self.vec(&frame.controls[i]), self.vec(&frame.nominal[i]));
            let msg = AgentMsg {
                tick,
                t,
                agent: i,
                p: &p,
                q: &q,
                u: &u,
                u_nominal: &un,
                c: a.c,
                h0: a.h0,
                barrier: a.barrier,
                delta_norm: a.delta_norm,
                min_d: a.min_d,
            };
            self.put(0, t, &msg)?;
        }
        let leader = frame.leader.map(|l| self.vec(&l.p));
        let msg = TickMsg {
            tick,
            t,
            ln_h: record.ln_h,
            certificate_margin: record.margin,
            min_agent_distance: record.min_agent_distance,
            min_obstacle_distance: record.min_obstacle_distance,
            leader,
        };
        self.put(1, t, &msg)?;
        if !frame.obstacles.is_empty() {
            let obstacles =
                frame.obstacles.iter().map(|o| ObstacleMsg { p: self.vec(&o.p), q: self.vec(&o.q) }).collect();
            self.put(2, t, &ObstaclesMsg { tick, t, obstacles })?;
        }
        if record_scene::has_scene(tick, self.scenario.dt) {
            self.put(6, t, &record_scene::transforms(frame))?;
            let scene = record_scene::scene(&self.scenario, frame, record);
            self.put(4, t, &scene)?;
        }
        self.tracks.sample(frame);
        Ok(())
    }

    pub(crate) fn write_events(&mut self, summary: &Summary) -> Result<(), RecordError> {
        let (v, f) = self.events_written;
        for e in summary.violations.iter().skip(v) {
            self.put(3, e.t, &EventMsg { class: "violation", event: e })?;
            self.put(5, e.t, &record_scene::log("violation", e))?;
        }
        for e in summary.faults.iter().skip(f) {
            self.put(3, e.t, &EventMsg { class: "fault", event: e })?;
            self.put(5, e.t, &record_scene::log("fault", e))?;
        }
        self.events_written = (summary.violations.len().max(v), summary.faults.len().max(f));
        Ok(())
    }

    pub(crate) fn finish(&mut self) -> Result<PathBuf, RecordError> {
        let err = self.mcap_err();
        let Some(mut w) = self.writer.take() else {
            return Ok(self.path.clone());
        };
        let meta = meta_json(&self.scenario, &self.tracks)
            .map_err(|e| RecordError::Io { path: self.path.clone(), source: e.into() })?;
        let metadata = Metadata { name: "safeswarm".into(), metadata: BTreeMap::from([("meta".to_owned(), meta)]) };
        w.write_metadata(&metadata).map_err(self.mcap_err())?;
        w.finish().map_err(err)?;
        let path = self.path.clone();
        std::io::Write::flush(&mut w.into_inner()).map_err(|source| RecordError::Io { path, source })?;
        Ok(self.path.clone())
    }
}
