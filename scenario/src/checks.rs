//! The checks of single fields and sections of a scenario file, each adding
//! a [`Problem`] that names the field and the rule broken: by positive
//! containment (`!(v > 0.0 && v.is_finite())`), so NaN fails every check.
//! `resolver.rs` applies them in order; [`Scenario`](crate::Scenario)'s
//! command-line overrides re-apply the ones they need.

use safeswarm_control::constraint::Constraint;
use safeswarm_control::dynamics::{Model, QuadraticDrag};
use safeswarm_control::math::vec3_from_slice;
use safeswarm_control::nominal::Nominal;
use safeswarm_control::obstacle::ObstacleMotion;
use safeswarm_control::{BarrierParams, Vec3};

use crate::error::{Problem, short_number};
use crate::file::*;

pub(crate) fn positive(problems: &mut Vec<Problem>, place: &str, v: f64) {
    if !(v > 0.0 && v.is_finite()) {
        problems.push(Problem::new(place, "must be finite and > 0", short_number(v)));
    }
}

/// Largest gain, barrier parameter, drag or placement size accepted (in
/// its own unit: 1/s, 1/s², m, …): beyond it the barrier terms or the
/// integration overflow within a tick.
pub const MAX_PARAMETER: f64 = 1e6;

/// `v` ≤ [`MAX_PARAMETER`] (its sign and finiteness are checked elsewhere).
pub(crate) fn bounded(problems: &mut Vec<Problem>, place: &str, v: f64) {
    if v.is_finite() && v.abs() > MAX_PARAMETER {
        problems.push(Problem::new(place, format!("must be at most {MAX_PARAMETER:e} in magnitude"), short_number(v)));
    }
}

pub(crate) fn non_negative(problems: &mut Vec<Problem>, place: &str, v: f64) {
    if !(v >= 0.0 && v.is_finite()) {
        problems.push(Problem::new(place, "must be finite and ≥ 0", short_number(v)));
    }
}

pub(crate) fn check_ticks(problems: &mut Vec<Problem>, duration: f64, dt: f64) {
    if duration > 0.0 && dt > 0.0 && duration.is_finite() && dt.is_finite() {
        let ticks = duration / dt;
        if !(ticks >= 1.0 - 1e-9) {
            problems.push(Problem::new(
                "simulation.dt",
                "must not exceed the duration",
                format!("dt = {dt}, duration = {duration}"),
            ));
        } else if ticks > 1e9 {
            problems.push(Problem::new("simulation", "duration/dt must be at most 1e9 ticks", short_number(ticks)));
        }
    }
}

/// A vector of length `dim` with finite entries.
pub(crate) fn vector(problems: &mut Vec<Problem>, place: &str, v: &[f64], dim: usize) -> Vec3 {
    if v.len() != dim {
        problems.push(Problem::new(place, format!("must have {dim} components (dim = {dim})"), format!("{v:?}")));
        return Vec3::zeros();
    }
    if !v.iter().all(|x| x.is_finite()) {
        problems.push(Problem::new(place, "every component must be finite", format!("{v:?}")));
        return Vec3::zeros();
    }
    if v.iter().any(|x| x.abs() > MAX_PARAMETER) {
        let rule = format!("every component must be at most {MAX_PARAMETER:e} in magnitude");
        problems.push(Problem::new(place, rule, format!("{v:?}")));
        return Vec3::zeros();
    }
    vec3_from_slice(v).unwrap_or_default()
}

pub(crate) fn dynamics(problems: &mut Vec<Problem>, place: &str, d: &DynamicsFile) -> Model {
    match d {
        DynamicsFile::DoubleIntegrator => Model::DoubleIntegrator,
        DynamicsFile::QuadraticDrag(QuadraticDragFile { drag, gain, gain_fade }) => {
            non_negative(problems, &format!("{place}.drag"), *drag);
            positive(problems, &format!("{place}.gain"), *gain);
            non_negative(problems, &format!("{place}.gain_fade"), *gain_fade);
            for (name, v) in [("drag", drag), ("gain", gain), ("gain_fade", gain_fade)] {
                bounded(problems, &format!("{place}.{name}"), *v);
            }
            Model::QuadraticDrag(QuadraticDrag { drag: *drag, gain: *gain, gain_fade: *gain_fade })
        }
        DynamicsFile::Registered(kind, fields) => match crate::registry::model(kind, fields) {
            Some(Ok(m)) => Model::Custom(m),
            Some(Err(rule)) => {
                problems.push(Problem::new(place, format!("model {kind:?}: {rule}"), fields_text(fields)));
                Model::DoubleIntegrator
            }
            None => {
                let rule = format!("`model` must be one of {}", crate::registry::known_models());
                problems.push(Problem::new(format!("{place}.model"), rule, format!("{kind:?}")));
                Model::DoubleIntegrator
            }
        },
    }
}

/// A table's fields as `{ a = 1, b = 2 }` for a message.
fn fields_text(fields: &toml::Table) -> String {
    toml::Value::Table(fields.clone()).to_string()
}

pub(crate) fn constraint(problems: &mut Vec<Problem>, place: &str, c: &ConstraintFile, dim: usize) -> Constraint {
    match c {
        ConstraintFile::Disc(DiscFile { radius }) => {
            positive(problems, &format!("{place}.radius"), *radius);
            Constraint::Disc { radius: *radius }
        }
        ConstraintFile::HalfPlane(HalfPlaneFile { normal, offset }) => {
            let n = vector(problems, &format!("{place}.normal"), normal, dim);
            if !offset.is_finite() {
                problems.push(Problem::new(format!("{place}.offset"), "must be finite", offset));
            }
            match n.try_normalize(1e-12) {
                Some(n) => Constraint::HalfPlane { normal: n, offset: *offset },
                None => {
                    problems.push(Problem::new(format!("{place}.normal"), "must be non-zero", format!("{normal:?}")));
                    Constraint::None
                }
            }
        }
        ConstraintFile::None => Constraint::None,
    }
}

fn gains(problems: &mut Vec<Problem>, place: &str, named: &[(&str, f64)]) {
    for (name, v) in named {
        non_negative(problems, &format!("{place}.{name}"), *v);
        bounded(problems, &format!("{place}.{name}"), *v);
    }
}

pub(crate) fn nominal(problems: &mut Vec<Problem>, place: &str, n: &NominalFile, target: Vec3) -> Nominal {
    match *n {
        NominalFile::Registered(ref kind, ref fields) => match crate::registry::nominal(kind, fields) {
            Some(Ok(c)) => Nominal::Custom(c),
            Some(Err(rule)) => {
                problems.push(Problem::new(place, format!("kind {kind:?}: {rule}"), fields_text(fields)));
                Nominal::Swap { k1: 0.0, k2: 0.0, target }
            }
            None => {
                let rule = format!("`kind` must be one of {}", crate::registry::known_nominals());
                problems.push(Problem::new(format!("{place}.kind"), rule, format!("{kind:?}")));
                Nominal::Swap { k1: 0.0, k2: 0.0, target }
            }
        },
        NominalFile::Swap(SwapFile { k1, k2 }) => {
            gains(problems, place, &[("k1", k1), ("k2", k2)]);
            Nominal::Swap { k1, k2, target }
        }
        NominalFile::Flocking(FlockingFile { consensus_gain, leader_gain }) => {
            gains(problems, place, &[("consensus_gain", consensus_gain), ("leader_gain", leader_gain)]);
            Nominal::Flocking { consensus_gain, leader_gain }
        }
        NominalFile::Formation(FormationFile { kp, kv, kd }) | NominalFile::Consensus(FormationFile { kp, kv, kd }) => {
            gains(problems, place, &[("kp", kp), ("kv", kv), ("kd", kd)]);
            Nominal::Formation { kp, kv, kd }
        }
    }
}

pub(crate) fn barrier(problems: &mut Vec<Problem>, b: &BarrierFile, links: bool) -> BarrierParams {
    for (name, v) in [
        ("barrier.R", b.sensing_range),
        ("barrier.r", b.r),
        ("barrier.r0", b.r0),
        ("barrier.eps", b.eps),
        ("barrier.eps1", b.eps1),
        ("barrier.alpha", b.alpha),
        ("barrier.gamma", b.gamma),
        ("barrier.kappa", b.kappa),
    ] {
        positive(problems, name, v);
        bounded(problems, name, v);
    }
    if !(b.r < b.r0 && b.r0 < b.sensing_range) {
        problems.push(Problem::new(
            "barrier.r0",
            "must satisfy r < r0 < R",
            format!("r = {}, r0 = {}, R = {}", b.r, b.r0, b.sensing_range),
        ));
    }
    let r1 = match (b.r1, links) {
        (Some(r1), _) => {
            if !(b.r < r1 && r1 < b.sensing_range) {
                problems.push(Problem::new(
                    "barrier.r1",
                    "must satisfy r < r1 < R",
                    format!("r = {}, r1 = {r1}, R = {}", b.r, b.sensing_range),
                ));
            }
            r1
        }
        (None, true) => {
            problems.push(Problem::new("barrier.r1", "is required with [connectivity]", "nothing"));
            f64::NAN
        }
        (None, false) => 0.5 * (b.r + b.sensing_range),
    };
    BarrierParams {
        eps: b.eps,
        eps1: b.eps1,
        alpha: b.alpha,
        r: b.r,
        r0: b.r0,
        sensing_range: b.sensing_range,
        r1,
        gamma: b.gamma,
        kappa: b.kappa,
    }
}

pub(crate) fn obstacle(problems: &mut Vec<Problem>, k: usize, entry: &ObstacleFile, dim: usize) -> ObstacleMotion {
    let place = format!("obstacles[{k}]");
    if entry.looped && entry.waypoints.is_none() {
        problems.push(Problem::new(format!("{place}.looped"), "applies only to a path (waypoints and speed)", true));
    }
    match (&entry.p, &entry.velocity, &entry.waypoints, entry.speed) {
        (Some(p), None, None, None) => ObstacleMotion::Static { p: vector(problems, &format!("{place}.p"), p, dim) },
        (Some(p), Some(v), None, None) => ObstacleMotion::ConstantVelocity {
            p0: vector(problems, &format!("{place}.p"), p, dim),
            v: vector(problems, &format!("{place}.velocity"), v, dim),
        },
        (None, None, Some(w), Some(speed)) => {
            positive(problems, &format!("{place}.speed"), speed);
            bounded(problems, &format!("{place}.speed"), speed);
            if w.len() < 2 {
                problems.push(Problem::new(format!("{place}.waypoints"), "needs at least 2 points", w.len()));
            }
            let points = w
                .iter()
                .enumerate()
                .map(|(i, p)| vector(problems, &format!("{place}.waypoints[{i}]"), p, dim))
                .collect();
            ObstacleMotion::Waypoints { points, speed, looped: entry.looped }
        }
        _ => {
            problems.push(Problem::new(
                place,
                "give exactly one of: p (static); p and velocity; waypoints and speed",
                format!(
                    "p {:?}, velocity {:?}, waypoints {:?}, speed {:?}",
                    entry.p.is_some(),
                    entry.velocity.is_some(),
                    entry.waypoints.is_some(),
                    entry.speed
                ),
            ));
            ObstacleMotion::Static { p: Vec3::zeros() }
        }
    }
}
