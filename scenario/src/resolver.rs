//! The checks of a whole scenario, in order: dimension, timing, barrier,
//! defaults, obstacles, agents (placed or explicit), nominal controllers,
//! links, leader, and last the initial state inside C_ij. A [`Resolver`]
//! owns the dimension and the list of problems; each step adds to the list,
//! and a step that cannot go on without a valid earlier one stops the run.

use std::path::Path;

use safeswarm_control::constraint::Constraint;
use safeswarm_control::dynamics::Model;
use safeswarm_control::factor;
use safeswarm_control::neighbors::Grid;
use safeswarm_control::obstacle::ObstacleMotion;
use safeswarm_control::sampled::SafetyConfig;
use safeswarm_control::system::LinkMode;
use safeswarm_control::{AgentSpec, AgentState, BarrierParams, System, Vec3};

use super::error::Problem;
use super::file::*;
use super::placement::{self, Placed};
use crate::capacity::{MAX_AGENTS_IN_PROCESS, MAX_LINKS, MAX_OBSTACLES};
use crate::checks::{barrier, bounded, check_ticks, constraint, dynamics, nominal, obstacle, positive, vector};
use crate::scenario::{Leader, Scenario};

/// Validates `raw` (read from `path`) into a [`Scenario`], or every
/// problem found.
pub(super) fn resolve(path: &Path, raw: &ScenarioFile) -> Result<Scenario, Vec<Problem>> {
    let mut resolver = Resolver { path, raw, dim: raw.dim, problems: Vec::new() };
    match resolver.scenario() {
        Ok(scenario) => Ok(scenario),
        Err(Stop) => Err(resolver.problems),
    }
}

/// The check cannot go on: the problems found so far are the answer.
struct Stop;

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
    /// `agent_bin`, checked.
    agent_bin: Option<std::path::PathBuf>,
}

/// `[defaults]`'s model and constraint, checked once.
struct Defaults {
    model: Model,
    constraint: Constraint,
}

/// One scenario's check: the file, its dimension n and the problems so far.
struct Resolver<'a> {
    path: &'a Path,
    raw: &'a ScenarioFile,
    dim: usize,
    problems: Vec<Problem>,
}

impl Resolver<'_> {
    fn push(&mut self, problem: Problem) {
        self.problems.push(problem);
    }

    /// Stops when any problem was found.
    fn stop_if_any(&self) -> Result<(), Stop> {
        if self.problems.is_empty() { Ok(()) } else { Err(Stop) }
    }

    fn scenario(&mut self) -> Result<Scenario, Stop> {
        let raw = self.raw;
        if self.dim != 2 && self.dim != 3 {
            self.push(Problem::new("dim", "must be 2 or 3", self.dim));
            return Err(Stop);
        }
        self.simulation();
        let params = barrier(&mut self.problems, &raw.barrier, raw.connectivity.is_some());
        let defaults = Defaults {
            model: dynamics(&mut self.problems, "defaults.dynamics", &raw.defaults.dynamics),
            constraint: constraint(&mut self.problems, "defaults.constraint", &raw.defaults.constraint, self.dim),
        };
        let obstacles = self.obstacles();
        let pending = self.pending(&params, &defaults, &obstacles)?;
        let (agents, targets) = self.nominals(&pending);
        let (links, mode) = self.links(pending.len());
        let u_max = self.u_max(pending.len());
        let leader = self.leader(&agents);
        self.far_factor(&params, pending.len() + obstacles.len());
        self.stop_if_any()?;
        let mut system = System::new(self.dim, params, agents, obstacles.len(), links, mode);
        system.safety = SafetyConfig {
            // A scenario that names no mode runs guarded (docs/design.md §21).
            mode: raw.safety.as_ref().map_or(SafetyModeFile::Guarded, |s| s.mode).mode(),
            dt: raw.simulation.dt,
            brake_gain: raw.simulation.brake_gain,
            escape: raw.safety.as_ref().map_or_else(Default::default, |s| s.escape.escape()),
            brake_accel: self.brake_accel(),
            ..SafetyConfig::default()
        };
        system.u_max.clone_from(&u_max);
        let initial: Vec<AgentState> = pending.iter().map(|a| a.initial).collect();
        let agent_bins = pending.iter().map(|a| a.agent_bin.clone()).collect();
        check_initial_state(&mut self.problems, &system, &initial, &obstacles);
        self.stop_if_any()?;
        let sim = &raw.simulation;
        Ok(Scenario {
            name: self.name(),
            source: self.path.to_path_buf(),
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
            agent_bins,
            u_max,
        })
    }

    /// Every agent's actuator bound: its own `u_max`, else `safety.u_max`,
    /// else none; each given value finite and > 0 [m/s²].
    fn u_max(&mut self, n: usize) -> Vec<Option<f64>> {
        let raw = self.raw;
        let default = raw.safety.as_ref().and_then(|s| s.u_max);
        if let Some(v) = default {
            positive(&mut self.problems, "safety.u_max", v);
        }
        (0..n)
            .map(|i| match raw.agents.get(i).and_then(|a| a.u_max) {
                Some(v) => {
                    positive(&mut self.problems, &format!("agents[{i}].u_max"), v);
                    Some(v)
                }
                None => default,
            })
            .collect()
    }

    /// `[safety] brake_accel` [m/s²], finite and > 0; default 5
    /// (docs/design.md §21).
    fn brake_accel(&mut self) -> f64 {
        match self.raw.safety.as_ref().and_then(|s| s.brake_accel) {
            Some(v) => {
                positive(&mut self.problems, "safety.brake_accel", v);
                v
            }
            None => safeswarm_control::guard::DEFAULT_BRAKE,
        }
    }

    /// `[simulation]`: duration, dt, runaway norm and brake gain.
    fn simulation(&mut self) {
        let sim = &self.raw.simulation;
        let problems = &mut self.problems;
        positive(problems, "simulation.duration", sim.duration);
        positive(problems, "simulation.dt", sim.dt);
        positive(problems, "simulation.runaway_control_norm", sim.runaway_control_norm);
        positive(problems, "simulation.brake_gain", sim.brake_gain);
        bounded(problems, "simulation.brake_gain", sim.brake_gain);
        check_ticks(problems, sim.duration, sim.dt);
    }

    /// `[[obstacles]]`, within the capacity.
    fn obstacles(&mut self) -> Vec<ObstacleMotion> {
        let raw = self.raw;
        let obstacles: Vec<ObstacleMotion> =
            raw.obstacles.iter().enumerate().map(|(k, o)| obstacle(&mut self.problems, k, o, self.dim)).collect();
        if obstacles.len() > MAX_OBSTACLES {
            let rule = format!("at most {MAX_OBSTACLES} obstacles (capacity)");
            self.push(Problem::new("obstacles", rule, obstacles.len()));
        }
        obstacles
    }

    /// The agents, from `[placement]` or `[[agents]]` (exactly one of them).
    fn pending(
        &mut self,
        params: &BarrierParams,
        defaults: &Defaults,
        obstacles: &[ObstacleMotion],
    ) -> Result<Vec<Pending>, Stop> {
        let raw = self.raw;
        match (&raw.placement, raw.agents.is_empty()) {
            (Some(_), false) => {
                self.push(Problem::new("placement", "give either [placement] or [[agents]], not both", "both"));
                Ok(Vec::new())
            }
            (None, true) => {
                self.push(Problem::new("agents", "at least one agent is required ([[agents]] or [placement])", 0));
                Ok(Vec::new())
            }
            (Some(placement), true) => {
                let placed = match *placement {
                    PlacementFile::Circle(circle) => self.circle(circle)?,
                    PlacementFile::Random(random) => self.random(random, params, defaults, obstacles)?,
                };
                Ok(placed.into_iter().map(|p| Self::placed_agent(&p, defaults, &raw.defaults.nominal)).collect())
            }
            (None, false) => self.explicit(defaults),
        }
    }

    /// A generated agent: at rest, with the defaults.
    fn placed_agent(placed: &Placed, defaults: &Defaults, nominal: &NominalFile) -> Pending {
        Pending {
            initial: AgentState::new(placed.p, Vec3::zeros()),
            target: Some(placed.target),
            swap_with: None,
            informed: false,
            offset: Vec3::zeros(),
            model: defaults.model,
            constraint: defaults.constraint,
            nominal: nominal.clone(),
            own_nominal: false,
            agent_bin: None,
        }
    }

    /// `[placement] kind = "circle"`.
    fn circle(&mut self, circle: CircleFile) -> Result<Vec<Placed>, Stop> {
        let CircleFile { count, radius, angle_offset } = circle;
        positive(&mut self.problems, "placement.radius", radius);
        bounded(&mut self.problems, "placement.radius", radius);
        if !angle_offset.is_finite() {
            self.push(Problem::new("placement.angle_offset", "must be finite", angle_offset));
        }
        if count < 2 || count % 2 != 0 {
            self.push(Problem::new("placement.count", "must be even and ≥ 2 (agents swap with antipodes)", count));
        }
        if count > MAX_AGENTS_IN_PROCESS {
            self.push(Problem::new("placement.count", agents_rule(), count));
            return Err(Stop);
        }
        Ok(placement::circle(count, radius, angle_offset))
    }

    /// `[placement] kind = "random"`: needs everything before it valid.
    fn random(
        &mut self,
        random: RandomFile,
        params: &BarrierParams,
        defaults: &Defaults,
        obstacles: &[ObstacleMotion],
    ) -> Result<Vec<Placed>, Stop> {
        let RandomFile { count, seed, extent, min_spacing } = random;
        let problems = &mut self.problems;
        positive(problems, "placement.extent", extent);
        bounded(problems, "placement.extent", extent);
        let spacing = min_spacing.unwrap_or(params.r0);
        positive(problems, "placement.min_spacing", spacing);
        bounded(problems, "placement.min_spacing", spacing);
        if !(1..=MAX_AGENTS_IN_PROCESS).contains(&count) {
            self.push(Problem::new("placement.count", format!("must be at least 1 and {}", agents_rule()), count));
        }
        self.stop_if_any()?;
        let starts: Vec<Vec3> = obstacles.iter().map(|o| o.state_at(0.0).p).collect();
        let (eps, constraint) = (params.eps, defaults.constraint);
        let inside = |p: &Vec3| constraint.evaluate(p, &Vec3::zeros()).c >= eps;
        placement::random(self.dim, count, seed, extent, spacing, &starts, inside).map_err(|e| {
            self.push(Problem::new("placement", "the agents must fit in the box", e));
            Stop
        })
    }

    /// `[[agents]]`, within the capacity; each entry overrides the defaults.
    fn explicit(&mut self, defaults: &Defaults) -> Result<Vec<Pending>, Stop> {
        let raw = self.raw;
        if raw.agents.len() > MAX_AGENTS_IN_PROCESS {
            self.push(Problem::new("agents", agents_rule(), raw.agents.len()));
            return Err(Stop);
        }
        Ok(raw.agents.iter().enumerate().map(|(i, a)| self.explicit_agent(i, a, defaults)).collect())
    }

    fn explicit_agent(&mut self, i: usize, a: &AgentFile, defaults: &Defaults) -> Pending {
        let (dim, place) = (self.dim, format!("agents[{i}]"));
        let problems = &mut self.problems;
        let p = vector(problems, &format!("{place}.p"), &a.p, dim);
        let q = a.q.as_ref().map_or(Vec3::zeros(), |q| vector(problems, &format!("{place}.q"), q, dim));
        let target = a.target.as_ref().map(|t| vector(problems, &format!("{place}.target"), t, dim));
        let offset = a.offset.as_ref().map_or(Vec3::zeros(), |o| vector(problems, &format!("{place}.offset"), o, dim));
        let model = a.dynamics.as_ref().map_or(defaults.model, |m| dynamics(problems, &format!("{place}.dynamics"), m));
        let constraint = a
            .constraint
            .as_ref()
            .map_or(defaults.constraint, |c| constraint(problems, &format!("{place}.constraint"), c, dim));
        Pending {
            initial: AgentState::new(p, q),
            target,
            swap_with: a.swap_with,
            informed: a.informed,
            offset,
            model,
            constraint,
            nominal: a.nominal.clone().unwrap_or_else(|| self.raw.defaults.nominal.clone()),
            own_nominal: a.nominal.is_some(),
            agent_bin: a.agent_bin.as_ref().and_then(|b| self.agent_bin(&place, b)),
        }
    }

    /// An agent's `agent_bin`, against the scenario's folder.
    fn agent_bin(&mut self, place: &str, given: &Path) -> Option<std::path::PathBuf> {
        let folder = self.path.parent().unwrap_or(Path::new(""));
        crate::program::agent_program(folder, given)
            .map_err(|rule| self.push(Problem::new(format!("{place}.agent_bin"), rule, given.display())))
            .ok()
    }

    /// Every agent's nominal controller (swap targets need the partner's
    /// initial position) and its swap target.
    fn nominals(&mut self, pending: &[Pending]) -> (Vec<AgentSpec>, Vec<Option<Vec3>>) {
        pending.iter().enumerate().map(|(i, a)| self.nominal_of(i, a, pending)).unzip()
    }

    fn nominal_of(&mut self, i: usize, a: &Pending, pending: &[Pending]) -> (AgentSpec, Option<Vec3>) {
        let place = format!("agents[{i}]");
        let target = self.target_of(i, a, pending);
        let swap = matches!(a.nominal, NominalFile::Swap(_));
        if swap && target.is_none() && a.swap_with.is_none() {
            self.push(Problem::new(&place, "the swap controller needs swap_with or target", "neither"));
        }
        // A bad default gain is one problem, not one per agent.
        let nominal_place = if a.own_nominal { format!("{place}.nominal") } else { "defaults.nominal".into() };
        let mut found = Vec::new();
        let built = nominal(&mut found, &nominal_place, &a.nominal, target.unwrap_or_default());
        for problem in found {
            if !self.problems.contains(&problem) {
                self.push(problem);
            }
        }
        let spec = AgentSpec {
            model: a.model,
            constraint: a.constraint,
            nominal: built,
            offset: a.offset,
            informed: a.informed,
        };
        (spec, if swap { target } else { None })
    }

    /// Agent i's swap target: its own `target` or its partner's start.
    fn target_of(&mut self, i: usize, a: &Pending, pending: &[Pending]) -> Option<Vec3> {
        let (n, place) = (pending.len(), format!("agents[{i}]"));
        match (a.target, a.swap_with) {
            (Some(_), Some(_)) => {
                self.push(Problem::new(&place, "give swap_with or target, not both", "both"));
                None
            }
            (Some(t), None) => Some(t),
            (None, Some(j)) if j < n && j != i => Some(pending[j].initial.p),
            (None, Some(j)) => {
                let rule = format!("must name another agent (0..{n}, not itself)");
                self.push(Problem::new(format!("{place}.swap_with"), rule, j));
                None
            }
            (None, None) => None,
        }
    }

    /// `[connectivity]`: the preserved links among `n` agents and their mode.
    fn links(&mut self, n: usize) -> (Vec<(usize, usize)>, LinkMode) {
        let Some(c) = &self.raw.connectivity else {
            return (Vec::new(), LinkMode::Directed);
        };
        if c.links.len() > MAX_LINKS {
            let rule = format!("at most {MAX_LINKS} links (capacity)");
            self.push(Problem::new("connectivity.links", rule, c.links.len()));
        }
        let mut links = Vec::new();
        for (k, &[i, j]) in c.links.iter().enumerate() {
            let place = format!("connectivity.links[{k}]");
            if i >= n || j >= n || i == j {
                let rule = format!("must join two different agents in 0..{n}");
                self.push(Problem::new(place, rule, format!("[{i}, {j}]")));
            } else if links.contains(&(i, j)) {
                self.push(Problem::new(place, "must not repeat a link", format!("[{i}, {j}]")));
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

    /// `[leader]`; an informed agent needs one.
    fn leader(&mut self, agents: &[AgentSpec]) -> Option<Leader> {
        let (raw, dim) = (self.raw, self.dim);
        let leader = raw.leader.as_ref().map(|l| Leader {
            initial: AgentState::new(
                vector(&mut self.problems, "leader.p", &l.p, dim),
                vector(&mut self.problems, "leader.q", &l.q, dim),
            ),
            range_limited: l.range_limited,
        });
        if leader.is_none()
            && let Some(i) = agents.iter().position(|a| a.informed)
        {
            self.push(Problem::new(
                format!("agents[{i}].informed"),
                "an informed agent needs a [leader]",
                "no [leader]",
            ));
        }
        leader
    }

    /// With everything else valid: (α ε1)^(N + N_o), the far value of B_i,
    /// must be representable.
    fn far_factor(&mut self, params: &BarrierParams, total: usize) {
        let far = params.far_factor().powi(i32::try_from(total).unwrap_or(i32::MAX));
        if self.problems.is_empty() && !(far > 1e-280 && far < 1e280) {
            let rule = "(α ε1)^(N + N_o) must stay within 1e±280 (B_i would under/overflow)";
            self.push(Problem::new("barrier", rule, far));
        }
    }

    /// The `name` field, or the file stem.
    fn name(&self) -> String {
        self.raw.name.clone().unwrap_or_else(|| {
            self.path.file_stem().map_or_else(|| "scenario".into(), |s| s.to_string_lossy().into_owned())
        })
    }
}

/// The rule of an agent count: the in-process limit (capacity.rs), which a
/// run over the wire narrows further when it starts.
fn agents_rule() -> String {
    format!("at most {MAX_AGENTS_IN_PROCESS} agents (capacity: the in-process limit, set by memory)")
}

/// The initial state must be inside C_ij: h⁰ > 0 for every agent, z⁰ > 0 and
/// z¹ > 0 for every agent–agent and agent–obstacle pair, z̄⁰ > 0 and z̄¹ > 0
/// on every preserved link (Theorem 1's hypothesis). A pair of agents at
/// d ≥ R > r0 has the constant factors ε1 and α ε1 (19a), both positive, so
/// only the pairs a grid finds within R are evaluated (O(N), not O(N²));
/// the problems come in the order of a scan over every pair.
fn check_initial_state(
    problems: &mut Vec<Problem>,
    system: &System,
    initial: &[AgentState],
    obstacles: &[ObstacleMotion],
) {
    let p = &system.params;
    let obs: Vec<AgentState> = obstacles.iter().map(|o| o.state_at(0.0)).collect();
    let mut grid = Grid::new(p.sensing_range, system.dim == 2);
    grid.rebuild(initial.iter().map(|x| x.p));
    let mut near = Vec::new();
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
        near.clear();
        grid.for_each_within(&x.p, p.sensing_range, |j, _| {
            if j > i {
                near.push(j);
            }
        });
        near.sort_unstable();
        let agents = near.iter().map(|&j| (Other::Agent(j), &initial[j]));
        for (other, s) in agents.chain(obs.iter().enumerate().map(|(k, s)| (Other::Obstacle(k), s))) {
            let e = x.p - s.p;
            let f = factor::collision(p, &e, &(x.q - s.q));
            if !(f.level > 0.0 && f.value > 0.0) {
                problems.push(Problem::new(
                    format!("agents[{i}] and {other}"),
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

/// The other end of a pair in a problem's place.
#[derive(Debug, Clone, Copy)]
enum Other {
    /// agents[j].
    Agent(usize),
    /// obstacles[k].
    Obstacle(usize),
}

impl std::fmt::Display for Other {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Other::Agent(j) => write!(f, "agents[{j}]"),
            Other::Obstacle(k) => write!(f, "obstacles[{k}]"),
        }
    }
}
