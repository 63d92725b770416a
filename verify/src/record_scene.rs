//! The MCAP recording's scene for the robotics tools (Foxglove, Lichtblick):
//! `foxglove.SceneUpdate` messages on `/scene`, `foxglove.FrameTransforms`
//! on `/tf` and `foxglove.Log` messages on `/log`, JSON in the field layout
//! of Foxglove's published schemas ([`crate::record_scene_types`];
//! `tests/scene.rs` validates every message against them). Everything is
//! drawn in the frame `world`, z = 0 in the plane.
//!
//! One scene and one set of transforms every [`SCENE_PERIOD_S`] of
//! simulated time. The scene: the agents as spheres of radius r/2 coloured
//! by their tightest margin min(c_i, d − r, B_i), the obstacles as grey
//! spheres, the links of E(0) as a line list (when the scenario has links),
//! each agent's sensing circle of radius R, the constraint discs, and each
//! agent's u and û as arrows ([`crate::record_scene_arrow`]). The
//! transforms: `world` the root, and a frame `agent_i` at each agent's p
//! (unrotated), so a tool can follow one agent.

use safeswarm_control::Vec3;
use safeswarm_control::constraint::Constraint;
use safeswarm_scenario::Scenario;

use crate::record_scene_arrow::arrow;
pub use crate::record_scene_arrow::{ARROW_SCALE_S, MIN_ARROW_NORM};
use crate::record_scene_types::{
    Entity, FrameTransform, FrameTransforms, IDENTITY, Line, LineKind, Log, ORIGIN, Pose, Rgba, SceneUpdate, Sphere,
    Xyz, rgba, stamp,
};
pub(crate) use crate::record_scene_types::{LOG_SCHEMA, SCENE_SCHEMA, TF_SCHEMA};
use crate::summary::Event;
use crate::verify::{Frame, TickRecord};

/// Simulated time between two scenes [s] (default 0.05 s, 20 per simulated
/// second): the tools draw at screen rate, and a scene per 1 ms tick would
/// multiply the file's size.
pub const SCENE_PERIOD_S: f64 = 0.05;

/// Points of a drawn circle (sensing radius, constraint disc) [count]
/// (default 24: round at screen size, 24 points per circle per scene).
const CIRCLE_POINTS: usize = 24;

/// Thickness of the drawn lines [m] (default 0.01 m).
const LINE_THICKNESS_M: f64 = 0.01;

/// Colour of the applied control u's arrows (dark).
const CONTROL_COLOR: Rgba = rgba(0.1, 0.1, 0.1);

/// Colour of the nominal control û's arrows (grey).
const NOMINAL_COLOR: Rgba = rgba(0.6, 0.6, 0.6);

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
    Sphere {
        pose: Pose { position: Xyz::from(p), orientation: IDENTITY },
        size: Xyz { x: diameter, y: diameter, z: diameter },
        color,
    }
}

fn line(kind: LineKind, points: Vec<Xyz>, color: Rgba) -> Line {
    let kind = kind as u8;
    Line {
        kind,
        pose: ORIGIN,
        thickness: LINE_THICKNESS_M,
        scale_invariant: false,
        points,
        color,
        colors: [],
        indices: [],
    }
}

fn circle(center: &Vec3, radius: f64) -> Vec<Xyz> {
    (0..CIRCLE_POINTS)
        .map(|k| {
            let a = std::f64::consts::TAU * k as f64 / CIRCLE_POINTS as f64;
            Xyz { x: center[0] + radius * a.cos(), y: center[1] + radius * a.sin(), z: center[2] }
        })
        .collect()
}

/// Whether tick `k` of a run with tick `dt` [s] carries a scene.
#[must_use]
pub(crate) fn has_scene(k: u64, dt: f64) -> bool {
    let every = if dt > 0.0 && dt.is_finite() { (SCENE_PERIOD_S / dt).round().max(1.0) as u64 } else { 1 };
    k.is_multiple_of(every)
}

/// E(0) as one line list between the linked agents' positions; none when
/// the scenario has no links.
fn links(s: &Scenario, frame: &Frame<'_>) -> Vec<Line> {
    let at = |i: usize| frame.agents.get(i).map(|x| Xyz::from(&x.p));
    let points: Vec<Xyz> = s.system.links.iter().filter_map(|&(i, j)| Some([at(i)?, at(j)?])).flatten().collect();
    if points.is_empty() { Vec::new() } else { vec![line(LineKind::List, points, rgba(0.2, 0.4, 0.9))] }
}

/// Each agent's u (dark) and û (grey) as arrows from its p; none for a zero
/// control.
fn controls(t: f64, frame: &Frame<'_>) -> Entity {
    let drawn = |us: &[Vec3], color: Rgba| {
        frame.agents.iter().zip(us).filter_map(move |(x, u)| arrow(&x.p, u, color)).collect::<Vec<_>>()
    };
    let mut arrows = drawn(frame.controls, CONTROL_COLOR);
    arrows.extend(drawn(frame.nominal, NOMINAL_COLOR));
    Entity { arrows, ..Entity::new(t, "controls") }
}

/// One circle per distinct radius of the constraint discs (42), every disc
/// centred at the origin.
fn discs(s: &Scenario) -> Vec<Line> {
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
    radii.into_iter().map(|radius| line(LineKind::Loop, circle(&Vec3::zeros(), radius), rgba(0.3, 0.3, 0.3))).collect()
}

/// The scene of one tick.
pub(crate) fn scene(s: &Scenario, frame: &Frame<'_>, record: &TickRecord) -> SceneUpdate {
    let p = &s.system.params;
    let agents = frame.agents.iter().zip(&record.agents).map(|(x, a)| {
        let margin = a.c.min(a.min_d - p.r).min(a.barrier);
        sphere(&x.p, p.r, margin_color(if margin.is_nan() { 0.0 } else { margin }))
    });
    let obstacles = frame.obstacles.iter().map(|o| sphere(&o.p, p.r, rgba(0.5, 0.5, 0.5)));
    let sensing = frame.agents.iter().map(|x| line(LineKind::Loop, circle(&x.p, p.sensing_range), rgba(0.6, 0.6, 0.9)));
    let t = frame.t;
    SceneUpdate {
        deletions: [],
        entities: vec![
            Entity { spheres: agents.collect(), ..Entity::new(t, "agents") },
            Entity { spheres: obstacles.collect(), ..Entity::new(t, "obstacles") },
            Entity { lines: links(s, frame), ..Entity::new(t, "links") },
            controls(t, frame),
            Entity { lines: sensing.collect(), ..Entity::new(t, "sensing") },
            Entity { lines: discs(s), ..Entity::new(t, "constraints") },
        ],
    }
}

/// The transforms of one tick: `world` → `agent_i` at each agent's p.
pub(crate) fn transforms(frame: &Frame<'_>) -> FrameTransforms {
    let transforms = frame
        .agents
        .iter()
        .enumerate()
        .map(|(i, x)| FrameTransform {
            timestamp: stamp(frame.t),
            parent_frame_id: "world",
            child_frame_id: format!("agent_{i}"),
            translation: Xyz::from(&x.p),
            rotation: IDENTITY,
        })
        .collect();
    FrameTransforms { transforms }
}

/// The log line of a summary event (`class` "violation" or "fault").
pub(crate) fn log(class: &str, e: &Event) -> Log {
    let level = if class == "violation" { 4 } else { 3 };
    let kind = serde_json::to_value(e.kind).ok().and_then(|v| v.as_str().map(str::to_owned)).unwrap_or_default();
    let message = format!("{class} {kind} agents {:?}: {}", e.agents, e.detail);
    Log { timestamp: stamp(e.t), level, message, name: "safeswarm", file: "", line: 0 }
}
