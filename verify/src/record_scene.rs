//! The MCAP recording's scene for the robotics tools (Foxglove, Lichtblick):
//! `foxglove.SceneUpdate` messages on `/scene` and `foxglove.Log` messages
//! on `/log`, JSON in the field layout of Foxglove's published schemas (the
//! npm package `@foxglove/schemas`; `tests/scene.rs` validates every
//! message against them). Everything is drawn in the frame `world`, z = 0
//! in the plane.
//!
//! One scene every [`SCENE_PERIOD_S`] of simulated time: the agents as
//! spheres of radius r/2 coloured by their tightest margin
//! min(c_i, d − r, B_i), the obstacles as grey spheres, the links of E(0),
//! each agent's sensing circle of radius R, the constraint discs, and
//! each agent's u and û as segments 0.05 s long.

use safeswarm_control::Vec3;
use safeswarm_control::constraint::Constraint;
use safeswarm_scenario::Scenario;
use serde::Serialize;

use crate::summary::Event;
use crate::verify::{Frame, TickRecord};

/// Simulated time between two scenes [s] (default 0.05 s, 20 per simulated
/// second): the tools draw at screen rate, and a scene per 1 ms tick would
/// multiply the file's size.
pub const SCENE_PERIOD_S: f64 = 0.05;

/// Points of a drawn circle (sensing radius, constraint disc) [count]
/// (default 24: round at screen size, 24 points per circle per scene).
const CIRCLE_POINTS: usize = 24;

/// Length of the drawn u and û segments, as a time [s] (default 0.05 s):
/// from p to p + 0.05 u, the velocity change u gives in 50 ms.
const CONTROL_SCALE_S: f64 = 0.05;

#[derive(Serialize, Clone, Copy)]
struct Xyz {
    x: f64,
    y: f64,
    z: f64,
}

#[derive(Serialize, Clone, Copy)]
struct Quat {
    x: f64,
    y: f64,
    z: f64,
    w: f64,
}

#[derive(Serialize, Clone, Copy)]
struct Pose {
    position: Xyz,
    orientation: Quat,
}

#[derive(Serialize, Clone, Copy)]
struct Rgba {
    r: f64,
    g: f64,
    b: f64,
    a: f64,
}

/// A time or a duration (`sec`, `nsec`).
#[derive(Serialize, Clone, Copy)]
pub(crate) struct Stamp {
    sec: u64,
    nsec: u32,
}

#[derive(Serialize)]
struct Sphere {
    pose: Pose,
    size: Xyz,
    color: Rgba,
}

#[derive(Serialize)]
struct Line {
    /// 0 LINE_STRIP, 1 LINE_LOOP, 2 LINE_LIST.
    #[serde(rename = "type")]
    kind: u8,
    pose: Pose,
    thickness: f64,
    scale_invariant: bool,
    points: Vec<Xyz>,
    color: Rgba,
    colors: [Rgba; 0],
    indices: [u32; 0],
}

#[derive(Serialize)]
struct KeyValue {
    key: String,
    value: String,
}

/// A `foxglove.SceneEntity`: every field the schema requires.
#[derive(Serialize)]
struct Entity {
    timestamp: Stamp,
    frame_id: &'static str,
    id: &'static str,
    lifetime: Stamp,
    frame_locked: bool,
    metadata: Vec<KeyValue>,
    arrows: [u8; 0],
    cubes: [u8; 0],
    spheres: Vec<Sphere>,
    cylinders: [u8; 0],
    lines: Vec<Line>,
    triangles: [u8; 0],
    texts: [u8; 0],
    models: [u8; 0],
}

/// A `foxglove.SceneUpdate`.
#[derive(Serialize)]
pub(crate) struct SceneUpdate {
    deletions: [u8; 0],
    entities: Vec<Entity>,
}

/// A `foxglove.Log`.
#[derive(Serialize)]
pub(crate) struct Log {
    timestamp: Stamp,
    /// 3 WARNING (a fault), 4 ERROR (a violation).
    level: u8,
    message: String,
    name: &'static str,
    file: &'static str,
    line: u32,
}

const IDENTITY: Quat = Quat { x: 0.0, y: 0.0, z: 0.0, w: 1.0 };
const ORIGIN: Pose = Pose { position: Xyz { x: 0.0, y: 0.0, z: 0.0 }, orientation: IDENTITY };

fn xyz(v: &Vec3) -> Xyz {
    Xyz { x: v[0], y: v[1], z: v[2] }
}

/// Simulated time t [s] as a stamp (negative or non-finite: 0).
pub(crate) fn stamp(t: f64) -> Stamp {
    let ns = if t.is_finite() && t > 0.0 { (t * 1e9).round() as u64 } else { 0 };
    Stamp { sec: ns / 1_000_000_000, nsec: (ns % 1_000_000_000) as u32 }
}

const fn rgba(r: f64, g: f64, b: f64) -> Rgba {
    Rgba { r, g, b, a: 1.0 }
}

/// Green for a margin ≥ 1, orange in (0, 1), red at 0 or below (or
/// undefined), as the live map colours them.
fn margin_color(m: f64) -> Rgba {
    if m >= 1.0 {
        rgba(0.2, 0.7, 0.3)
    } else if m > 0.0 {
        rgba(1.0, 0.6, 0.1)
    } else {
        rgba(0.9, 0.1, 0.1)
    }
}

fn sphere(p: &Vec3, diameter: f64, color: Rgba) -> Sphere {
    let position = xyz(p);
    Sphere {
        pose: Pose { position, orientation: IDENTITY },
        size: Xyz { x: diameter, y: diameter, z: diameter },
        color,
    }
}

fn line(kind: u8, points: Vec<Xyz>, color: Rgba) -> Line {
    Line { kind, pose: ORIGIN, thickness: 0.01, scale_invariant: false, points, color, colors: [], indices: [] }
}

fn circle(center: &Vec3, radius: f64) -> Vec<Xyz> {
    (0..CIRCLE_POINTS)
        .map(|k| {
            let a = std::f64::consts::TAU * k as f64 / CIRCLE_POINTS as f64;
            Xyz { x: center[0] + radius * a.cos(), y: center[1] + radius * a.sin(), z: center[2] }
        })
        .collect()
}

fn entity(t: f64, id: &'static str, spheres: Vec<Sphere>, lines: Vec<Line>) -> Entity {
    Entity {
        timestamp: stamp(t),
        frame_id: "world",
        id,
        lifetime: Stamp { sec: 0, nsec: 0 },
        frame_locked: false,
        metadata: Vec::new(),
        arrows: [],
        cubes: [],
        spheres,
        cylinders: [],
        lines,
        triangles: [],
        texts: [],
        models: [],
    }
}

/// Whether tick `k` of a run with tick `dt` [s] carries a scene.
#[must_use]
pub(crate) fn has_scene(k: u64, dt: f64) -> bool {
    let every = if dt > 0.0 && dt.is_finite() { (SCENE_PERIOD_S / dt).round().max(1.0) as u64 } else { 1 };
    k.is_multiple_of(every)
}

/// The scene of one tick.
pub(crate) fn scene(s: &Scenario, frame: &Frame<'_>, record: &TickRecord) -> SceneUpdate {
    let p = &s.system.params;
    let agents = frame.agents.iter().zip(&record.agents).map(|(x, a)| {
        let margin = a.c.min(a.min_d - p.r).min(a.barrier);
        sphere(&x.p, p.r, margin_color(if margin.is_nan() { 0.0 } else { margin }))
    });
    let obstacles = frame.obstacles.iter().map(|o| sphere(&o.p, p.r, rgba(0.5, 0.5, 0.5)));
    let links =
        s.system.links.iter().filter_map(|&(i, j)| Some([xyz(&frame.agents.get(i)?.p), xyz(&frame.agents.get(j)?.p)]));
    let segments = |us: &[Vec3]| -> Vec<Xyz> {
        frame.agents.iter().zip(us).flat_map(|(x, u)| [xyz(&x.p), xyz(&(x.p + u * CONTROL_SCALE_S))]).collect()
    };
    let sensing = frame.agents.iter().map(|x| line(1, circle(&x.p, p.sensing_range), rgba(0.6, 0.6, 0.9)));
    // Every disc is centred at the origin: one circle per distinct radius, not one per agent.
    let mut radii: Vec<f64> = s
        .system
        .agents
        .iter()
        .filter_map(|a| match a.constraint {
            Constraint::Disc { radius } => Some(radius),
            _ => None,
        })
        .collect();
    radii.sort_by(f64::total_cmp);
    radii.dedup();
    let discs = radii.into_iter().map(|radius| line(1, circle(&Vec3::zeros(), radius), rgba(0.3, 0.3, 0.3)));
    let t = frame.t;
    SceneUpdate {
        deletions: [],
        entities: vec![
            entity(t, "agents", agents.collect(), Vec::new()),
            entity(t, "obstacles", obstacles.collect(), Vec::new()),
            entity(t, "links", Vec::new(), vec![line(2, links.flatten().collect(), rgba(0.2, 0.4, 0.9))]),
            entity(
                t,
                "controls",
                Vec::new(),
                vec![
                    line(2, segments(frame.controls), rgba(0.1, 0.1, 0.1)),
                    line(2, segments(frame.nominal), rgba(0.6, 0.6, 0.6)),
                ],
            ),
            entity(t, "sensing", Vec::new(), sensing.collect()),
            entity(t, "constraints", Vec::new(), discs.collect()),
        ],
    }
}

/// The log line of a summary event (`class` "violation" or "fault").
pub(crate) fn log(class: &str, e: &Event) -> Log {
    let level = if class == "violation" { 4 } else { 3 };
    let kind = serde_json::to_value(e.kind).ok().and_then(|v| v.as_str().map(str::to_owned)).unwrap_or_default();
    let message = format!("{class} {kind} agents {:?}: {}", e.agents, e.detail);
    Log { timestamp: stamp(e.t), level, message, name: "safeswarm", file: "", line: 0 }
}

/// The JSON Schema declared for `/scene` in the file: the shape of
/// [`SceneUpdate`] in outline (the tools know the type by its name).
pub(crate) const SCENE_SCHEMA: &str = r#"{"title":"foxglove.SceneUpdate","type":"object","properties":{"deletions":{"type":"array"},"entities":{"type":"array","items":{"type":"object"}}}}"#;

/// The JSON Schema declared for `/log` in the file, in outline.
pub(crate) const LOG_SCHEMA: &str = r#"{"title":"foxglove.Log","type":"object","properties":{"timestamp":{"type":"object"},"level":{"type":"integer"},"message":{"type":"string"},"name":{"type":"string"},"file":{"type":"string"},"line":{"type":"integer"}}}"#;
