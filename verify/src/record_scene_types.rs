//! The Foxglove message types the MCAP recording's scene writes, as JSON in
//! the field layout of Foxglove's published schemas (the npm package
//! `@foxglove/schemas`): `foxglove.SceneUpdate` and its primitives,
//! `foxglove.FrameTransforms` and `foxglove.Log`. Every field a schema
//! requires is written, the unused primitive lists as empty arrays.
//! [`crate::record_scene`] fills them.

use safeswarm_control::Vec3;
use serde::Serialize;

/// A `foxglove.Vector3` or `foxglove.Point3` [m].
#[derive(Serialize, Clone, Copy, Debug, PartialEq)]
pub(crate) struct Xyz {
    pub(crate) x: f64,
    pub(crate) y: f64,
    pub(crate) z: f64,
}

impl From<&Vec3> for Xyz {
    fn from(v: &Vec3) -> Self {
        Self { x: v[0], y: v[1], z: v[2] }
    }
}

/// A `foxglove.Quaternion` (x, y, z the vector part, w the scalar part).
#[derive(Serialize, Clone, Copy, Debug, PartialEq)]
pub(crate) struct Quat {
    pub(crate) x: f64,
    pub(crate) y: f64,
    pub(crate) z: f64,
    pub(crate) w: f64,
}

/// The identity rotation.
pub(crate) const IDENTITY: Quat = Quat { x: 0.0, y: 0.0, z: 0.0, w: 1.0 };

/// A `foxglove.Pose`.
#[derive(Serialize, Clone, Copy, Debug)]
pub(crate) struct Pose {
    pub(crate) position: Xyz,
    pub(crate) orientation: Quat,
}

/// The pose at the frame's origin.
pub(crate) const ORIGIN: Pose = Pose { position: Xyz { x: 0.0, y: 0.0, z: 0.0 }, orientation: IDENTITY };

/// A `foxglove.Color` (each component in [0, 1]).
#[derive(Serialize, Clone, Copy, Debug)]
pub(crate) struct Rgba {
    pub(crate) r: f64,
    pub(crate) g: f64,
    pub(crate) b: f64,
    pub(crate) a: f64,
}

/// An opaque colour.
pub(crate) const fn rgba(r: f64, g: f64, b: f64) -> Rgba {
    Rgba { r, g, b, a: 1.0 }
}

/// A time or a duration (`sec`, `nsec`).
#[derive(Serialize, Clone, Copy, Debug)]
pub(crate) struct Stamp {
    sec: u64,
    nsec: u32,
}

/// Simulated time t [s] as a stamp (negative or non-finite: 0).
pub(crate) fn stamp(t: f64) -> Stamp {
    let ns = if t.is_finite() && t > 0.0 { (t * 1e9).round() as u64 } else { 0 };
    Stamp { sec: ns / 1_000_000_000, nsec: (ns % 1_000_000_000) as u32 }
}

/// A `foxglove.SpherePrimitive`.
#[derive(Serialize)]
pub(crate) struct Sphere {
    pub(crate) pose: Pose,
    pub(crate) size: Xyz,
    pub(crate) color: Rgba,
}

/// A `foxglove.LinePrimitive`'s `type` (the scene draws no 0, LINE_STRIP).
#[derive(Clone, Copy)]
pub(crate) enum LineKind {
    /// Consecutive points joined, the last to the first.
    Loop = 1,
    /// Points 2k and 2k + 1 joined.
    List = 2,
}

/// A `foxglove.LinePrimitive`.
#[derive(Serialize)]
pub(crate) struct Line {
    /// A [`LineKind`] as its number.
    #[serde(rename = "type")]
    pub(crate) kind: u8,
    pub(crate) pose: Pose,
    pub(crate) thickness: f64,
    pub(crate) scale_invariant: bool,
    pub(crate) points: Vec<Xyz>,
    pub(crate) color: Rgba,
    pub(crate) colors: [Rgba; 0],
    pub(crate) indices: [u32; 0],
}

/// A `foxglove.ArrowPrimitive`: its tail at the pose's position, pointing
/// along the pose's +x axis; the head is drawn past the shaft.
#[derive(Serialize, Debug)]
pub(crate) struct Arrow {
    pub(crate) pose: Pose,
    pub(crate) shaft_length: f64,
    pub(crate) shaft_diameter: f64,
    pub(crate) head_length: f64,
    pub(crate) head_diameter: f64,
    pub(crate) color: Rgba,
}

/// A `foxglove.SceneEntity`: every field the schema requires.
#[derive(Serialize)]
pub(crate) struct Entity {
    pub(crate) timestamp: Stamp,
    pub(crate) frame_id: &'static str,
    pub(crate) id: &'static str,
    pub(crate) lifetime: Stamp,
    pub(crate) frame_locked: bool,
    pub(crate) metadata: [u8; 0],
    pub(crate) arrows: Vec<Arrow>,
    pub(crate) cubes: [u8; 0],
    pub(crate) spheres: Vec<Sphere>,
    pub(crate) cylinders: [u8; 0],
    pub(crate) lines: Vec<Line>,
    pub(crate) triangles: [u8; 0],
    pub(crate) texts: [u8; 0],
    pub(crate) models: [u8; 0],
}

impl Entity {
    /// An empty entity `id` at simulated time `t` [s] in the frame `world`,
    /// kept until the next scene replaces it (lifetime 0).
    pub(crate) fn new(t: f64, id: &'static str) -> Self {
        Self {
            timestamp: stamp(t),
            frame_id: "world",
            id,
            lifetime: Stamp { sec: 0, nsec: 0 },
            frame_locked: false,
            metadata: [],
            arrows: Vec::new(),
            cubes: [],
            spheres: Vec::new(),
            cylinders: [],
            lines: Vec::new(),
            triangles: [],
            texts: [],
            models: [],
        }
    }
}

/// A `foxglove.SceneUpdate`.
#[derive(Serialize)]
pub(crate) struct SceneUpdate {
    pub(crate) deletions: [u8; 0],
    pub(crate) entities: Vec<Entity>,
}

/// A `foxglove.FrameTransform`: the child frame's origin and orientation in
/// its parent.
#[derive(Serialize)]
pub(crate) struct FrameTransform {
    pub(crate) timestamp: Stamp,
    pub(crate) parent_frame_id: &'static str,
    pub(crate) child_frame_id: String,
    pub(crate) translation: Xyz,
    pub(crate) rotation: Quat,
}

/// A `foxglove.FrameTransforms`.
#[derive(Serialize)]
pub(crate) struct FrameTransforms {
    pub(crate) transforms: Vec<FrameTransform>,
}

/// A `foxglove.Log`.
#[derive(Serialize)]
pub(crate) struct Log {
    pub(crate) timestamp: Stamp,
    /// 3 WARNING (a fault), 4 ERROR (a violation).
    pub(crate) level: u8,
    pub(crate) message: String,
    pub(crate) name: &'static str,
    pub(crate) file: &'static str,
    pub(crate) line: u32,
}

/// The JSON Schema declared for `/scene` in the file: the shape of
/// [`SceneUpdate`] in outline (the tools know the type by its name).
pub(crate) const SCENE_SCHEMA: &str = r#"{"title":"foxglove.SceneUpdate","type":"object","properties":{"deletions":{"type":"array"},"entities":{"type":"array","items":{"type":"object"}}}}"#;

/// The JSON Schema declared for `/tf` in the file, in outline.
pub(crate) const TF_SCHEMA: &str = r#"{"title":"foxglove.FrameTransforms","type":"object","properties":{"transforms":{"type":"array","items":{"type":"object"}}}}"#;

/// The JSON Schema declared for `/log` in the file, in outline.
pub(crate) const LOG_SCHEMA: &str = r#"{"title":"foxglove.Log","type":"object","properties":{"timestamp":{"type":"object"},"level":{"type":"integer"},"message":{"type":"string"},"name":{"type":"string"},"file":{"type":"string"},"line":{"type":"integer"}}}"#;
