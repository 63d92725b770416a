//! From the raw file to a checked [`Scenario`]: every value finite and in
//! range (positive containment, so NaN fails), capacities respected, and the
//! initial state inside C_ij (every h⁰, z⁰, z¹, z̄⁰, z̄¹ > 0).

use std::path::{Path, PathBuf};

use safeswarm_control::constraint::Constraint;
use safeswarm_control::dynamics::{Model, QuadraticDrag};
use safeswarm_control::math::vec3_from_slice;
use safeswarm_control::nominal::Nominal;
use safeswarm_control::obstacle::ObstacleMotion;
use safeswarm_control::sampled::SafetyMode;
use safeswarm_control::{AgentState, BarrierParams, LeaderSignal, System, Vec3};

use super::error::{LoadError, Problem};
use super::file::*;
use crate::capacity::MAX_AGENTS;

/// The virtual leader (44).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Leader {
    /// x0(0).
    pub initial: AgentState,
    /// Sensed only within R.
    pub range_limited: bool,
}

impl Leader {
    /// x0(t): p0 + q0 t, q0 (exact, no integration drift).
    #[must_use]
    pub fn state_at(&self, t: f64) -> AgentState {
        AgentState::new(self.initial.p + self.initial.q * t, self.initial.q)
    }
}

/// A checked scenario: everything a run needs, nothing unvalidated.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    /// Name (default: the file stem).
    pub name: String,
    /// The file it came from.
    pub source: PathBuf,
    /// The controller's view of the problem.
    pub system: System,
    /// Initial agent states x_i(0).
    pub initial: Vec<AgentState>,
    /// Obstacle motions, indexed after the agents.
    pub obstacles: Vec<ObstacleMotion>,
    /// The virtual leader, if any.
    pub leader: Option<Leader>,
    /// Swap targets (for the goal error), per agent.
    pub targets: Vec<Option<Vec3>>,
    /// Duration [s].
    pub duration: f64,
    /// Tick [s].
    pub dt: f64,
    /// Control norm counted as a runaway.
    pub runaway_control_norm: f64,
    /// The world's fallback for a faulty agent.
    pub fallback: Fallback,
    /// Gain of the brake fallback [1/s].
    pub brake_gain: f64,
    /// The program run as agent i (`agent_bin`, absolute; None: the
    /// world's own executable), per agent.
    pub agent_bins: Vec<Option<PathBuf>>,
    /// The actuator bound ‖u_i‖ ≤ u_max [m/s²] the world clips every
    /// applied control to, per agent (None: unbounded, the paper's).
    pub u_max: Vec<Option<f64>>,
}

impl Scenario {
    /// Reads, parses and validates a scenario file.
    pub fn load(path: &Path) -> Result<Self, LoadError> {
        Self::from_toml(path, &read(path)?)
    }

    /// Parses and validates scenario text; `path` names it in errors.
    pub fn from_toml(path: &Path, text: &str) -> Result<Self, LoadError> {
        validate(path, &parse(path, text)?)
    }

    /// Reads a scenario file and scales its generated placement to `count`
    /// agents (`world stress --agents N`): a circle keeps its spacing (the
    /// radius grows when needed), a random box keeps its density (the extent
    /// grows with the n-th root of the ratio). The result is validated like
    /// any file, so a scaling that leaves the safe set is an error.
    ///
    /// # Errors
    /// The file does not load, has explicit `[[agents]]`, or the scaled
    /// scenario is invalid.
    pub fn load_scaled(path: &Path, count: usize) -> Result<Self, LoadError> {
        let mut raw = parse(path, &read(path)?)?;
        let invalid = |rule: &str| LoadError::Invalid {
            file: path.to_path_buf(),
            problems: vec![Problem::new("--agents", rule, count)],
        };
        if count == 0 || count > MAX_AGENTS {
            return Err(invalid(&format!("must be in 1..={MAX_AGENTS} (the agent capacity)")));
        }
        match raw.placement.as_mut() {
            Some(PlacementFile::Circle(_)) if count % 2 == 1 => {
                return Err(invalid("must be even for a circle placement (each agent swaps with its antipode)"));
            }
            Some(PlacementFile::Circle(CircleFile { count: c, radius, .. })) => {
                let spacing = 2.0 * *radius * (std::f64::consts::PI / (*c).max(2) as f64).sin();
                let needed = spacing / (2.0 * (std::f64::consts::PI / count.max(2) as f64).sin());
                *radius = radius.max(needed);
                *c = count;
            }
            Some(PlacementFile::Random(RandomFile { count: c, extent, .. })) => {
                let ratio = count as f64 / (*c).max(1) as f64;
                *extent *= ratio.max(1.0).powf(1.0 / raw.dim.max(1) as f64);
                *c = count;
            }
            None => return Err(invalid("scales only a generated [placement], not explicit [[agents]]")),
        }
        validate(path, &raw)
    }

    /// The runaway rule: a control whose norm is not ≤ `runaway_control_norm`
    /// (or is NaN) stops the run; returns what to report.
    #[must_use]
    pub fn runaway(&self, u: &Vec3) -> Option<String> {
        let norm = u.norm();
        (!(norm <= self.runaway_control_norm))
            .then(|| format!("‖u‖ = {norm:.4e} exceeds runaway_control_norm = {:e}", self.runaway_control_norm))
    }

    /// Number of ticks: round(duration / dt).
    #[must_use]
    pub fn ticks(&self) -> u64 {
        (self.duration / self.dt).round() as u64
    }

    /// Position dimension n.
    #[must_use]
    pub fn dim(&self) -> usize {
        self.system.dim
    }

    /// The leader's signal when its state is `state` (`None` without a
    /// leader, in the scenario or in `state`): what [`perceive`] senses of it.
    ///
    /// [`perceive`]: safeswarm_control::perceive
    #[must_use]
    pub fn leader_signal(&self, state: Option<AgentState>) -> Option<LeaderSignal> {
        let spec = self.leader?;
        Some(LeaderSignal { state: state?, range_limited: spec.range_limited })
    }

    /// Obstacle states at time t.
    pub fn obstacle_states(&self, t: f64) -> impl Iterator<Item = AgentState> + '_ {
        self.obstacles.iter().map(move |o| o.state_at(t))
    }

    /// Replaces duration and/or dt (command-line overrides), re-checking them.
    pub fn with_timing(mut self, duration: Option<f64>, dt: Option<f64>) -> Result<Self, LoadError> {
        let mut problems = Vec::new();
        if let Some(d) = duration {
            positive(&mut problems, "--duration", d);
            self.duration = d;
        }
        if let Some(d) = dt {
            positive(&mut problems, "--dt", d);
            self.dt = d;
            self.system.safety.dt = d;
        }
        check_ticks(&mut problems, self.duration, self.dt);
        if problems.is_empty() { Ok(self) } else { Err(LoadError::Invalid { file: self.source.clone(), problems }) }
    }

    /// Replaces the safety mode (`--safety paper|sampled`).
    #[must_use]
    pub fn with_safety_mode(mut self, mode: Option<SafetyMode>) -> Self {
        if let Some(m) = mode {
            self.system.safety.mode = m;
        }
        self
    }

    /// Bounds every agent's actuator to ‖u_i‖ ≤ `u_max` [m/s²] (a sweep's
    /// setting); `place` names the value in the error.
    ///
    /// # Errors
    /// `u_max` is not finite and > 0.
    pub fn with_u_max(mut self, place: &str, u_max: f64) -> Result<Self, LoadError> {
        let mut problems = Vec::new();
        positive(&mut problems, place, u_max);
        if !problems.is_empty() {
            return Err(LoadError::Invalid { file: self.source.clone(), problems });
        }
        self.u_max.iter_mut().for_each(|u| *u = Some(u_max));
        self.system.u_max.clone_from(&self.u_max);
        Ok(self)
    }

    /// A 64-bit FNV-1a hash of a canonical encoding of everything that
    /// determines the run (the layout is in [`super::hash`]); carried by
    /// every message so a process attached to another run or scenario fails
    /// loudly.
    #[must_use]
    pub fn hash(&self) -> u64 {
        super::hash::scenario_hash(self)
    }
}

fn read(path: &Path) -> Result<String, LoadError> {
    crate::input_file::read_text(path).map_err(|error| LoadError::Read { file: path.to_path_buf(), error })
}

/// The raw schema: TOML syntax, unknown, missing and mistyped fields.
fn parse(path: &Path, text: &str) -> Result<ScenarioFile, LoadError> {
    let message = |m: String| LoadError::Parse { file: path.to_path_buf(), message: m };
    if text.trim().is_empty() {
        return Err(message("the file is empty".into()));
    }
    toml::from_str(text).map_err(|e| {
        let text_of_error = e.to_string();
        if let Some(fields) = all_missing(text, &text_of_error) {
            return LoadError::Missing { file: path.to_path_buf(), fields };
        }
        message(super::error::capped(text_of_error.trim_end()))
    })
}

/// Every missing required field, when serde's error is a missing field
/// that the lists of [`super::required`] know.
fn all_missing(text: &str, error: &str) -> Option<Vec<String>> {
    let name = error.split("missing field `").nth(1)?.split('`').next()?;
    let fields = super::required::missing(&toml::from_str::<toml::Table>(text).ok()?);
    fields.iter().any(|f| f.rsplit('.').next() == Some(name)).then_some(fields)
}

fn validate(path: &Path, raw: &ScenarioFile) -> Result<Scenario, LoadError> {
    super::resolver::resolve(path, raw).map_err(|problems| LoadError::Invalid { file: path.to_path_buf(), problems })
}

use super::error::short_number;

pub(super) fn positive(problems: &mut Vec<Problem>, place: &str, v: f64) {
    if !(v > 0.0 && v.is_finite()) {
        problems.push(Problem::new(place, "must be finite and > 0", short_number(v)));
    }
}

/// Largest gain, barrier parameter, drag or placement size accepted (in
/// its own unit: 1/s, 1/s², m, …): beyond it the barrier terms or the
/// integration overflow within a tick.
pub const MAX_PARAMETER: f64 = 1e6;

/// `v` ≤ [`MAX_PARAMETER`] (its sign and finiteness are checked elsewhere).
pub(super) fn bounded(problems: &mut Vec<Problem>, place: &str, v: f64) {
    if v.is_finite() && v.abs() > MAX_PARAMETER {
        problems.push(Problem::new(place, format!("must be at most {MAX_PARAMETER:e} in magnitude"), short_number(v)));
    }
}

pub(super) fn non_negative(problems: &mut Vec<Problem>, place: &str, v: f64) {
    if !(v >= 0.0 && v.is_finite()) {
        problems.push(Problem::new(place, "must be finite and ≥ 0", short_number(v)));
    }
}

pub(super) fn check_ticks(problems: &mut Vec<Problem>, duration: f64, dt: f64) {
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
pub(super) fn vector(problems: &mut Vec<Problem>, place: &str, v: &[f64], dim: usize) -> Vec3 {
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

pub(super) fn dynamics(problems: &mut Vec<Problem>, place: &str, d: &DynamicsFile) -> Model {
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

pub(super) fn constraint(problems: &mut Vec<Problem>, place: &str, c: &ConstraintFile, dim: usize) -> Constraint {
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

pub(super) fn nominal(problems: &mut Vec<Problem>, place: &str, n: &NominalFile, target: Vec3) -> Nominal {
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

pub(super) fn barrier(problems: &mut Vec<Problem>, b: &BarrierFile, links: bool) -> BarrierParams {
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

pub(super) fn obstacle(problems: &mut Vec<Problem>, k: usize, entry: &ObstacleFile, dim: usize) -> ObstacleMotion {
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
