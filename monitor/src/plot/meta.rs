//! The sidecar `<csv>.meta.json`: scenario parameters, E(0) links, obstacles.

use std::path::Path;

use serde::Deserialize;

use super::PlotError;
use super::bounds;

/// Raw JSON shape of the sidecar.
#[derive(Deserialize)]
struct RawMeta {
    #[serde(default)]
    scenario: String,
    dim: usize,
    n_agents: u64,
    r: f64,
    #[serde(rename = "R")]
    big_r: f64,
    #[serde(default)]
    kappa: Option<f64>,
    #[serde(default)]
    edges: Vec<[usize; 2]>,
    #[serde(default)]
    obstacles: Vec<RawObstacle>,
    #[serde(default)]
    constraint_discs: Vec<RawDisc>,
    #[serde(default)]
    targets: Vec<Option<Vec<f64>>>,
}

#[derive(Deserialize)]
struct RawObstacle {
    track: Vec<Vec<f64>>,
}

#[derive(Deserialize)]
struct RawDisc {
    center: Vec<f64>,
    radius: f64,
}

/// An obstacle: position samples `(t, p)` sorted by time.
#[derive(Debug, Clone)]
pub(crate) struct Obstacle {
    pub track: Vec<(f64, [f64; 3])>,
}

impl Obstacle {
    /// Position at time `t`: linear interpolation, held constant past the ends.
    pub fn at(&self, t: f64) -> [f64; 3] {
        let tr = &self.track;
        let k = tr.partition_point(|(ts, _)| *ts <= t);
        if k == 0 {
            return tr[0].1;
        }
        if k == tr.len() {
            return tr[k - 1].1;
        }
        let ((t0, p0), (t1, p1)) = (tr[k - 1], tr[k]);
        let w = if t1 > t0 { (t - t0) / (t1 - t0) } else { 0.0 };
        std::array::from_fn(|d| p0[d] + w * (p1[d] - p0[d]))
    }
}

/// Validated metadata of a recording.
#[derive(Debug, Clone)]
pub(crate) struct Meta {
    pub scenario: String,
    pub dim: usize,
    pub n_agents: usize,
    pub r: f64,
    pub big_r: f64,
    pub kappa: Option<f64>,
    pub edges: Vec<[usize; 2]>,
    pub obstacles: Vec<Obstacle>,
    /// Safe discs `(centre, radius)` in the x–y plane, deduplicated.
    pub discs: Vec<([f64; 2], f64)>,
    /// Per agent: its target (x, y), if any (empty in older recordings).
    pub targets: Vec<Option<[f64; 2]>>,
}

impl Meta {
    /// Reads and validates the sidecar at `path`.
    pub fn load(path: &Path) -> Result<Self, PlotError> {
        let text = safeswarm_scenario::input_file::read_text(path)
            .map_err(|source| PlotError::Io { path: path.to_path_buf(), source })?;
        Self::parse(&text, path)
    }

    /// Validates the metadata JSON `text` read from `path`.
    pub fn parse(text: &str, path: &Path) -> Result<Self, PlotError> {
        let fail = |message: String| PlotError::Meta { path: path.to_path_buf(), message };
        let raw: RawMeta = serde_json::from_str(text).map_err(|e| fail(e.to_string()))?;
        if raw.dim != 2 && raw.dim != 3 {
            return Err(fail(format!("dim must be 2 or 3, got {}", raw.dim)));
        }
        let n_agents = bounds::agents(raw.n_agents).map_err(fail)?;
        let (r, big_r) = (bounds::radius("r", raw.r).map_err(fail)?, bounds::radius("R", raw.big_r).map_err(fail)?);
        bounds::lists(raw.edges.len(), raw.obstacles.len()).map_err(fail)?;
        if let Some([i, j]) = raw.edges.iter().find(|[i, j]| *i.max(j) >= n_agents) {
            return Err(fail(format!("edge [{i},{j}] names an agent >= n_agents")));
        }
        let mut obstacles = Vec::with_capacity(raw.obstacles.len());
        for (k, o) in raw.obstacles.iter().enumerate() {
            obstacles.push(obstacle(k, o, raw.dim).map_err(fail)?);
        }
        Ok(Meta {
            discs: discs(&raw.constraint_discs).map_err(fail)?,
            targets: targets(&raw.targets).map_err(fail)?,
            scenario: raw.scenario,
            dim: raw.dim,
            n_agents,
            r,
            big_r,
            kappa: raw.kappa,
            edges: raw.edges,
            obstacles,
        })
    }
}

/// Obstacle `k`'s track: samples `[t, position]` of `dim + 1` numbers, the
/// position within the plot bound, sorted by time.
fn obstacle(k: usize, o: &RawObstacle, dim: usize) -> Result<Obstacle, String> {
    if o.track.is_empty() {
        return Err(format!("obstacle {k}: empty track"));
    }
    let mut track = Vec::with_capacity(o.track.len());
    for s in &o.track {
        if s.len() != dim + 1 || !s[0].is_finite() || !bounds::time(s[0]) {
            return Err(format!("obstacle {k}: sample {s:?} is not {} finite numbers [t, position]", dim + 1));
        }
        bounds::point(&format!("obstacle {k}: position"), &s[1..])?;
        let mut p = [0.0; 3];
        p[..dim].copy_from_slice(&s[1..]);
        track.push((s[0], p));
    }
    track.sort_by(|a, b| a.0.total_cmp(&b.0));
    Ok(Obstacle { track })
}

/// The constraint discs, each centre and radius within the plot bound, deduplicated.
fn discs(raw: &[RawDisc]) -> Result<Vec<([f64; 2], f64)>, String> {
    let mut discs: Vec<([f64; 2], f64)> = Vec::new();
    for d in raw {
        if d.center.len() < 2 {
            return Err(format!("constraint disc {:?}: bad centre", d.center));
        }
        bounds::point("constraint disc: center", &d.center)?;
        let disc = ([d.center[0], d.center[1]], bounds::radius("constraint disc: radius", d.radius)?);
        if !discs.contains(&disc) {
            discs.push(disc);
        }
    }
    Ok(discs)
}

/// Each agent's target (x, y), if any, within the plot bound.
fn targets(raw: &[Option<Vec<f64>>]) -> Result<Vec<Option<[f64; 2]>>, String> {
    let mut out = Vec::with_capacity(raw.len());
    for t in raw {
        let t = t.as_ref().filter(|t| t.len() >= 2);
        if let Some(t) = t {
            bounds::point("target", t)?;
        }
        out.push(t.map(|t| [t[0], t[1]]));
    }
    Ok(out)
}
