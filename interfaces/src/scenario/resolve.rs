//! From the raw file to a checked [`Scenario`]: every value finite and in
//! range (positive containment, so NaN fails), capacities respected, and the
//! initial state inside C_ij (every h⁰, z⁰, z¹, z̄⁰, z̄¹ > 0).

use std::path::{Path, PathBuf};

use safeswarm_control::constraint::Constraint;
use safeswarm_control::dynamics::{Model, QuadraticDrag};
use safeswarm_control::factor;
use safeswarm_control::math::vec3_from_slice;
use safeswarm_control::nominal::Nominal;
use safeswarm_control::obstacle::ObstacleMotion;
use safeswarm_control::system::LinkMode;
use safeswarm_control::{AgentSpec, AgentState, BarrierParams, System, Vec3};

use super::error::{LoadError, Problem};
use super::file::*;
use super::placement;
use crate::capacity::{MAX_AGENTS, MAX_LINKS, MAX_OBSTACLES};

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

    /// What agent i senses of the leader: its state if the agent is informed
    /// (and, when the scenario limits the leader's range, within R of `own`).
    /// The one rule used by the world, the verifier and `eval`.
    #[must_use]
    pub fn sensed_leader(&self, i: usize, own: &AgentState, leader: Option<AgentState>) -> Option<AgentState> {
        let spec = self.leader?;
        let x = leader?;
        let informed = self.system.agents.get(i).is_some_and(|a| a.informed);
        let within = (x.p - own.p).norm() < self.system.params.sensing_range;
        (informed && (!spec.range_limited || within)).then_some(x)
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
        }
        check_ticks(&mut problems, self.duration, self.dt);
        if problems.is_empty() { Ok(self) } else { Err(LoadError::Invalid { file: self.source.clone(), problems }) }
    }

    /// A 64-bit FNV-1a hash of everything that determines the trajectory;
    /// carried by every message so a process attached to another run or
    /// scenario fails loudly.
    #[must_use]
    pub fn hash(&self) -> u64 {
        let text = format!(
            "{:?}|{:?}|{:?}|{:?}|{:?}|{:?}|{:?}|{:?}|{:?}",
            self.system,
            self.initial,
            self.obstacles,
            self.leader,
            self.targets,
            self.dt,
            self.duration,
            self.fallback,
            self.brake_gain
        );
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        for b in text.bytes() {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
        h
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
    resolve(path, raw).map_err(|problems| LoadError::Invalid { file: path.to_path_buf(), problems })
}

use super::error::short_number;

fn positive(problems: &mut Vec<Problem>, place: &str, v: f64) {
    if !(v > 0.0 && v.is_finite()) {
        problems.push(Problem::new(place, "must be finite and > 0", short_number(v)));
    }
}

/// Largest gain, barrier parameter, drag or placement size accepted (in
/// its own unit: 1/s, 1/s², m, …): beyond it the barrier terms or the
/// integration overflow within a tick.
pub const MAX_PARAMETER: f64 = 1e6;

/// `v` ≤ [`MAX_PARAMETER`] (its sign and finiteness are checked elsewhere).
fn bounded(problems: &mut Vec<Problem>, place: &str, v: f64) {
    if v.is_finite() && v.abs() > MAX_PARAMETER {
        problems.push(Problem::new(place, format!("must be at most {MAX_PARAMETER:e} in magnitude"), short_number(v)));
    }
}

fn non_negative(problems: &mut Vec<Problem>, place: &str, v: f64) {
    if !(v >= 0.0 && v.is_finite()) {
        problems.push(Problem::new(place, "must be finite and ≥ 0", short_number(v)));
    }
}

fn check_ticks(problems: &mut Vec<Problem>, duration: f64, dt: f64) {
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
fn vector(problems: &mut Vec<Problem>, place: &str, v: &[f64], dim: usize) -> Vec3 {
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

fn dynamics(problems: &mut Vec<Problem>, place: &str, d: &DynamicsFile) -> Model {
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
    }
}

fn constraint(problems: &mut Vec<Problem>, place: &str, c: &ConstraintFile, dim: usize) -> Constraint {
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

fn nominal(problems: &mut Vec<Problem>, place: &str, n: &NominalFile, target: Vec3) -> Nominal {
    match *n {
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

fn barrier(problems: &mut Vec<Problem>, b: &BarrierFile, links: bool) -> BarrierParams {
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

fn obstacle(problems: &mut Vec<Problem>, k: usize, o: &ObstacleFile, dim: usize) -> ObstacleMotion {
    let place = format!("obstacles[{k}]");
    if o.looped && o.waypoints.is_none() {
        problems.push(Problem::new(format!("{place}.looped"), "applies only to a path (waypoints and speed)", true));
    }
    match (&o.p, &o.velocity, &o.waypoints, o.speed) {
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
            ObstacleMotion::Waypoints { points, speed, looped: o.looped }
        }
        _ => {
            problems.push(Problem::new(
                place,
                "give exactly one of: p (static); p and velocity; waypoints and speed",
                format!(
                    "p {:?}, velocity {:?}, waypoints {:?}, speed {:?}",
                    o.p.is_some(),
                    o.velocity.is_some(),
                    o.waypoints.is_some(),
                    o.speed
                ),
            ));
            ObstacleMotion::Static { p: Vec3::zeros() }
        }
    }
}

/// An agent before its nominal controller is built.
struct Pending {
    initial: AgentState,
    target: Option<Vec3>,
    swap_with: Option<usize>,
    informed: bool,
    offset: Vec3,
    model: Model,
    constraint: Constraint,
    nominal: NominalFile,
    /// The agent gives its own nominal (not `defaults.nominal`).
    own_nominal: bool,
}

#[allow(clippy::too_many_lines)]
fn resolve(path: &Path, raw: &ScenarioFile) -> Result<Scenario, Vec<Problem>> {
    let mut problems = Vec::new();
    let pr = &mut problems;
    let dim = raw.dim;
    if dim != 2 && dim != 3 {
        pr.push(Problem::new("dim", "must be 2 or 3", dim));
        return Err(problems);
    }
    let sim = &raw.simulation;
    positive(pr, "simulation.duration", sim.duration);
    positive(pr, "simulation.dt", sim.dt);
    positive(pr, "simulation.runaway_control_norm", sim.runaway_control_norm);
    positive(pr, "simulation.brake_gain", sim.brake_gain);
    bounded(pr, "simulation.brake_gain", sim.brake_gain);
    check_ticks(pr, sim.duration, sim.dt);
    let params = barrier(pr, &raw.barrier, raw.connectivity.is_some());
    let d = &raw.defaults;
    let def_model = dynamics(pr, "defaults.dynamics", &d.dynamics);
    let def_constraint = constraint(pr, "defaults.constraint", &d.constraint, dim);
    let obstacles: Vec<ObstacleMotion> =
        raw.obstacles.iter().enumerate().map(|(k, o)| obstacle(pr, k, o, dim)).collect();
    if obstacles.len() > MAX_OBSTACLES {
        pr.push(Problem::new("obstacles", format!("at most {MAX_OBSTACLES} obstacles (capacity)"), obstacles.len()));
    }

    let mut pending: Vec<Pending> = Vec::new();
    match (&raw.placement, raw.agents.is_empty()) {
        (Some(_), false) => {
            pr.push(Problem::new("placement", "give either [placement] or [[agents]], not both", "both"))
        }
        (None, true) => {
            pr.push(Problem::new("agents", "at least one agent is required ([[agents]] or [placement])", 0))
        }
        (Some(pl), true) => {
            let placed = match *pl {
                PlacementFile::Circle(CircleFile { count, radius, angle_offset }) => {
                    positive(pr, "placement.radius", radius);
                    bounded(pr, "placement.radius", radius);
                    if !angle_offset.is_finite() {
                        pr.push(Problem::new("placement.angle_offset", "must be finite", angle_offset));
                    }
                    if count < 2 || count % 2 != 0 {
                        pr.push(Problem::new(
                            "placement.count",
                            "must be even and ≥ 2 (agents swap with antipodes)",
                            count,
                        ));
                    }
                    if count > MAX_AGENTS {
                        pr.push(Problem::new(
                            "placement.count",
                            format!("at most {MAX_AGENTS} agents (capacity)"),
                            count,
                        ));
                        return Err(problems);
                    }
                    placement::circle(count, radius, angle_offset)
                }
                PlacementFile::Random(RandomFile { count, seed, extent, min_spacing }) => {
                    positive(pr, "placement.extent", extent);
                    bounded(pr, "placement.extent", extent);
                    let spacing = min_spacing.unwrap_or(params.r0);
                    positive(pr, "placement.min_spacing", spacing);
                    bounded(pr, "placement.min_spacing", spacing);
                    if !(1..=MAX_AGENTS).contains(&count) {
                        pr.push(Problem::new(
                            "placement.count",
                            format!("must be between 1 and {MAX_AGENTS} (capacity)"),
                            count,
                        ));
                    }
                    if !pr.is_empty() {
                        return Err(problems);
                    }
                    let obs: Vec<Vec3> = obstacles.iter().map(|o| o.state_at(0.0).p).collect();
                    let eps = params.eps;
                    match placement::random(dim, count, seed, extent, spacing, &obs, |p| {
                        def_constraint.evaluate(p, &Vec3::zeros()).c >= eps
                    }) {
                        Ok(v) => v,
                        Err(e) => {
                            pr.push(Problem::new("placement", "the agents must fit in the box", e));
                            return Err(problems);
                        }
                    }
                }
            };
            for pl in placed {
                pending.push(Pending {
                    initial: AgentState::new(pl.p, Vec3::zeros()),
                    target: Some(pl.target),
                    swap_with: None,
                    informed: false,
                    offset: Vec3::zeros(),
                    model: def_model,
                    constraint: def_constraint,
                    nominal: d.nominal.clone(),
                    own_nominal: false,
                });
            }
        }
        (None, false) => {
            if raw.agents.len() > MAX_AGENTS {
                pr.push(Problem::new("agents", format!("at most {MAX_AGENTS} agents (capacity)"), raw.agents.len()));
                return Err(problems);
            }
            for (i, a) in raw.agents.iter().enumerate() {
                let place = format!("agents[{i}]");
                let p = vector(pr, &format!("{place}.p"), &a.p, dim);
                let q = a.q.as_ref().map_or(Vec3::zeros(), |q| vector(pr, &format!("{place}.q"), q, dim));
                pending.push(Pending {
                    initial: AgentState::new(p, q),
                    target: a.target.as_ref().map(|t| vector(pr, &format!("{place}.target"), t, dim)),
                    swap_with: a.swap_with,
                    informed: a.informed,
                    offset: a.offset.as_ref().map_or(Vec3::zeros(), |o| vector(pr, &format!("{place}.offset"), o, dim)),
                    model: a.dynamics.as_ref().map_or(def_model, |m| dynamics(pr, &format!("{place}.dynamics"), m)),
                    constraint: a
                        .constraint
                        .as_ref()
                        .map_or(def_constraint, |c| constraint(pr, &format!("{place}.constraint"), c, dim)),
                    nominal: a.nominal.clone().unwrap_or_else(|| d.nominal.clone()),
                    own_nominal: a.nominal.is_some(),
                });
            }
        }
    }
    let n = pending.len();

    // Nominal controllers (swap targets need the partner's initial position).
    let mut agents = Vec::with_capacity(n);
    let mut targets = Vec::with_capacity(n);
    for (i, a) in pending.iter().enumerate() {
        let place = format!("agents[{i}]");
        let target = match (a.target, a.swap_with) {
            (Some(_), Some(_)) => {
                pr.push(Problem::new(&place, "give swap_with or target, not both", "both"));
                None
            }
            (Some(t), None) => Some(t),
            (None, Some(j)) if j < n && j != i => Some(pending[j].initial.p),
            (None, Some(j)) => {
                pr.push(Problem::new(
                    format!("{place}.swap_with"),
                    format!("must name another agent (0..{n}, not itself)"),
                    j,
                ));
                None
            }
            (None, None) => None,
        };
        if matches!(a.nominal, NominalFile::Swap(_)) && target.is_none() && a.swap_with.is_none() {
            pr.push(Problem::new(&place, "the swap controller needs swap_with or target", "neither"));
        }
        targets.push(if matches!(a.nominal, NominalFile::Swap(_)) { target } else { None });
        // A bad default gain is one problem, not one per agent.
        let nominal_place = if a.own_nominal { format!("{place}.nominal") } else { "defaults.nominal".into() };
        let mut found = Vec::new();
        let nom = nominal(&mut found, &nominal_place, &a.nominal, target.unwrap_or_default());
        for p in found {
            if !pr.contains(&p) {
                pr.push(p);
            }
        }
        agents.push(AgentSpec {
            model: a.model,
            constraint: a.constraint,
            nominal: nom,
            offset: a.offset,
            informed: a.informed,
        });
    }

    // Links and leader.
    let (links, mode) = match &raw.connectivity {
        None => (Vec::new(), LinkMode::Directed),
        Some(c) => {
            if c.links.len() > MAX_LINKS {
                pr.push(Problem::new(
                    "connectivity.links",
                    format!("at most {MAX_LINKS} links (capacity)"),
                    c.links.len(),
                ));
            }
            let mut links = Vec::new();
            for (k, &[i, j]) in c.links.iter().enumerate() {
                if i >= n || j >= n || i == j {
                    pr.push(Problem::new(
                        format!("connectivity.links[{k}]"),
                        format!("must join two different agents in 0..{n}"),
                        format!("[{i}, {j}]"),
                    ));
                } else if links.contains(&(i, j)) {
                    pr.push(Problem::new(
                        format!("connectivity.links[{k}]"),
                        "must not repeat a link",
                        format!("[{i}, {j}]"),
                    ));
                } else {
                    links.push((i, j));
                }
            }
            let mode = match c.mode {
                LinkModeFile::Directed => LinkMode::Directed,
                LinkModeFile::Undirected => LinkMode::Undirected,
            };
            (links, mode)
        }
    };
    let leader = raw.leader.as_ref().map(|l| Leader {
        initial: AgentState::new(vector(pr, "leader.p", &l.p, dim), vector(pr, "leader.q", &l.q, dim)),
        range_limited: l.range_limited,
    });
    if leader.is_none()
        && let Some(i) = agents.iter().position(|a| a.informed)
    {
        pr.push(Problem::new(format!("agents[{i}].informed"), "an informed agent needs a [leader]", "no [leader]"));
    }
    let total = n + obstacles.len();
    let far = params.far_factor().powi(i32::try_from(total).unwrap_or(i32::MAX));
    if problems.is_empty() && !(far > 1e-280 && far < 1e280) {
        problems.push(Problem::new(
            "barrier",
            "(α ε1)^(N + N_o) must stay within 1e±280 (B_i would under/overflow)",
            far,
        ));
    }
    if !problems.is_empty() {
        return Err(problems);
    }
    let system = System::new(dim, params, agents, obstacles.len(), links, mode);
    let initial: Vec<AgentState> = pending.iter().map(|a| a.initial).collect();
    check_initial_state(&mut problems, &system, &initial, &obstacles);
    if !problems.is_empty() {
        return Err(problems);
    }
    let name = raw
        .name
        .clone()
        .unwrap_or_else(|| path.file_stem().map_or_else(|| "scenario".into(), |s| s.to_string_lossy().into_owned()));
    Ok(Scenario {
        name,
        source: path.to_path_buf(),
        system,
        initial,
        obstacles,
        leader,
        targets,
        duration: sim.duration,
        dt: sim.dt,
        runaway_control_norm: sim.runaway_control_norm,
        fallback: sim.fault_fallback,
        brake_gain: sim.brake_gain,
    })
}

/// The initial state must be inside C_ij: h⁰ > 0 for every agent, z⁰ > 0 and
/// z¹ > 0 for every agent–agent and agent–obstacle pair, z̄⁰ > 0 and z̄¹ > 0
/// on every preserved link (Theorem 1's hypothesis).
fn check_initial_state(
    problems: &mut Vec<Problem>,
    system: &System,
    initial: &[AgentState],
    obstacles: &[ObstacleMotion],
) {
    let p = &system.params;
    let obs: Vec<AgentState> = obstacles.iter().map(|o| o.state_at(0.0)).collect();
    for (i, x) in initial.iter().enumerate() {
        let h = system.individual_factor(i, x);
        if !(h.value > 0.0) {
            let c = system.agents[i].constraint.evaluate(&x.p, &x.q).c;
            problems.push(Problem::new(
                format!("agents[{i}]"),
                "must start inside its constraint (c_i > 0, h⁰ > 0)",
                format!("c = {c}, h⁰ = {}", h.value),
            ));
        }
        let others = initial
            .iter()
            .enumerate()
            .skip(i + 1)
            .map(|(j, s)| (format!("agents[{j}]"), s))
            .chain(obs.iter().enumerate().map(|(k, s)| (format!("obstacles[{k}]"), s)));
        for (name, s) in others {
            let e = x.p - s.p;
            let f = factor::collision(p, &e, &(x.q - s.q));
            if !(f.level > 0.0 && f.value > 0.0) {
                problems.push(Problem::new(
                    format!("agents[{i}] and {name}"),
                    "must start inside C_ij (d > r, z⁰ > 0, z¹ > 0)",
                    format!("d = {}, r = {}, z⁰ = {}, z¹ = {}", e.norm(), p.r, f.level, f.value),
                ));
            }
        }
    }
    for &(i, j) in &system.links {
        let e = initial[i].p - initial[j].p;
        let f = factor::link(p, &e, &(initial[i].q - initial[j].q));
        if !(f.level > 0.0 && f.value > 0.0) {
            problems.push(Problem::new(
                format!("connectivity link [{i}, {j}]"),
                "must start inside the preserved set (d < R, z̄⁰ > 0, z̄¹ > 0)",
                format!("d = {}, R = {}, z̄⁰ = {}, z̄¹ = {}", e.norm(), p.sensing_range, f.level, f.value),
            ));
        }
    }
}
