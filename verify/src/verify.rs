//! The verifier: every tick, from ground truth (all states and the controls
//! actually applied), with the same `control` functions the agents use —
//! c_i, distances against r (and R on E(0)), ln H and its margin (23),
//! the discrete form, and Assumption 1's live check. Like ripgrep keeps its
//! exit status, it keeps checking after a violation and reports at the end.
//!
//! Lifecycle: 1. [`Verifier::new`] from the scenario; 2. [`Verifier::observe`]
//! once per tick, in tick order (gaps allowed: a late monitor); 3.
//! [`Verifier::summary`] at the end. The runtime's own fault counters are
//! not its concern: they are kept in a [`crate::Ledger`] and merged in.

use safeswarm_control::assumption::{LiveCheck, live_check};
use safeswarm_control::guard::invariant::Breach;
use safeswarm_control::sampled::SafetyMode;
use std::sync::Arc;

use safeswarm_control::certificate::{CertificateScratch, FactorId, certificate_in, discrete_margin};
use safeswarm_control::dynamics::Dynamics;
use safeswarm_control::neighbors::Grid;
use safeswarm_control::sampled::near_assumption1;
use safeswarm_control::saturation::{at_bound, barrier_rate_margin};
use safeswarm_control::system::ControlOutput;
use safeswarm_control::{AgentState, Neighbor, Scene, Vec3, perceive};
use safeswarm_scenario::Scenario;
use safeswarm_scenario::capacity::MAX_NEIGHBORS;

use crate::event::EventKind;
use crate::stall::{AgentSample, StallWatch, largest_goal_error};
use crate::summary::{Event, Summary};

/// Most violation events kept in the summary (all are counted).
pub const MAX_EVENTS: usize = 200;

/// One tick of ground truth.
#[derive(Debug, Clone, Copy)]
pub struct Frame<'a> {
    /// Tick number k (t = k dt).
    pub tick: u64,
    /// Time [s].
    pub t: f64,
    /// Agent states x_i(t).
    pub agents: &'a [AgentState],
    /// Obstacle states.
    pub obstacles: &'a [AgentState],
    /// Leader state.
    pub leader: Option<AgentState>,
    /// Controls applied over the next tick.
    pub controls: &'a [Vec3],
    /// The nominal part of each applied control (δ = u − û).
    pub nominal: &'a [Vec3],
    /// The agents' own control terms, when the caller has them (in-process);
    /// otherwise the verifier recomputes them from the truth.
    pub outputs: Option<&'a [ControlOutput]>,
    /// A grid over the agents then the obstacles of this frame, cell side
    /// R, tabulated for the agents ([`Grid::tabulate`]), when the caller
    /// has one (in-process: the one sensing used); otherwise the verifier
    /// builds its own. Either gives the same figures, bit for bit.
    pub grid: Option<&'a Grid>,
}

/// Per-agent figures of one tick (the recording's agent row).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct AgentRecord {
    /// c_i.
    pub c: f64,
    /// h_i⁰.
    pub h0: f64,
    /// B_i.
    pub barrier: f64,
    /// ‖δ_i‖ = ‖u − û‖.
    pub delta_norm: f64,
    /// Distance to the closest agent or obstacle (∞ if none within R).
    pub min_d: f64,
    /// The safety controller is active (δ ≠ 0).
    pub active: bool,
    /// The near-Assumption-1 indicator (S6) flags the agent this tick.
    pub near_assumption1: bool,
}

/// The figures of one tick.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TickRecord {
    /// Per agent.
    pub agents: Vec<AgentRecord>,
    /// ln H.
    pub ln_h: Option<f64>,
    /// d(ln H)/dt + κN.
    pub margin: Option<f64>,
    /// min d over agent pairs this tick (∞ if none within R).
    pub min_agent_distance: f64,
    /// min d over agent–obstacle pairs this tick.
    pub min_obstacle_distance: f64,
}

fn push_event(summary: &mut Summary, tick: u64, t: f64, kind: EventKind, agents: Vec<usize>, detail: String) {
    if summary.violations.len() < MAX_EVENTS {
        summary.violations.push(Event { tick, t, kind, agents, detail });
    }
}

/// Violations found this tick: kind, agents, detail.
type Found = Vec<(EventKind, Vec<usize>, String)>;

/// The smallest distances of a tick [m] (∞ if no pair is within R).
#[derive(Debug, Clone, Copy)]
struct Nearest {
    /// Over agent pairs.
    agent: f64,
    /// Over agent–obstacle pairs.
    obstacle: f64,
}

/// The control terms of an agent whose control cannot be computed from the
/// truth: B_i, a_i, L_f B_i, c_i and h⁰_i undefined (NaN).
const UNDEFINED_OUTPUT: ControlOutput = ControlOutput {
    u_nominal: Vec3::new(0.0, 0.0, 0.0),
    delta: Vec3::new(0.0, 0.0, 0.0),
    u: Vec3::new(0.0, 0.0, 0.0),
    barrier: f64::NAN,
    a: f64::NAN,
    b: Vec3::new(0.0, 0.0, 0.0),
    lf_b: f64::NAN,
    c: f64::NAN,
    h0: f64::NAN,
    active: 0,
    in_boundary: false,
    outside: true,
    lost_links: 0,
};

fn fmin(a: Option<f64>, b: f64) -> Option<f64> {
    Some(a.map_or(b, |a| a.min(b)))
}

/// Ground-truth verifier.
#[derive(Debug)]
pub struct Verifier {
    scenario: Scenario,
    states: Vec<AgentState>,
    acc: Vec<Vec3>,
    grid: Grid,
    neighbors: Vec<Neighbor>,
    outputs: Vec<ControlOutput>,
    scratch: CertificateScratch,
    prev: Option<(u64, Option<f64>)>,
    record: TickRecord,
    summary: Summary,
    /// Violations active at the previous tick: only onsets become events.
    active: Vec<(EventKind, Vec<usize>)>,
    active_next: Vec<(EventKind, Vec<usize>)>,
    last_agents: Vec<AgentState>,
    stall: StallWatch,
    /// Worker threads of the per-agent searches and the certificate's pairs.
    pool: Option<Arc<rayon::ThreadPool>>,
}

impl Verifier {
    /// A verifier for a scenario.
    #[must_use]
    pub fn new(scenario: &Scenario) -> Self {
        let system = &scenario.system;
        let n = system.n_agents();
        Self {
            scratch: CertificateScratch::new(system),
            grid: Grid::new(system.params.sensing_range, system.dim == 2),
            states: Vec::new(),
            acc: Vec::new(),
            neighbors: Vec::new(),
            outputs: Vec::new(),
            prev: None,
            record: TickRecord { agents: vec![AgentRecord::default(); n], ..TickRecord::default() },
            summary: Summary {
                beyond: crate::beyond::BeyondPaper {
                    safety_mode: system.safety.mode.name().into(),
                    ..crate::beyond::BeyondPaper::default()
                },
                ..Summary::empty(&scenario.name)
            },
            last_agents: Vec::new(),
            active: Vec::new(),
            active_next: Vec::new(),
            stall: StallWatch::new(n, scenario.dt),
            scenario: scenario.clone(),
            pool: None,
        }
    }

    /// Runs every agent's neighbour search and the certificate's pair
    /// factors on `pool` from now on, each agent's into its own slot, read
    /// back in agent order: the same figures, bit for bit.
    pub fn set_pool(&mut self, pool: Arc<rayon::ThreadPool>) {
        self.pool = Some(pool);
    }

    /// Checks one tick and returns its figures: the agents (c_i, distances,
    /// Assumption 1), the links, the certificate (23) and its discrete
    /// form; violations become events at their onset.
    pub fn observe(&mut self, frame: &Frame<'_>) -> &TickRecord {
        self.load(frame);
        if frame.outputs.is_none() {
            self.recompute_outputs(frame);
        }
        let mut found: Found = Vec::new();
        let mut nearest = Nearest { agent: f64::INFINITY, obstacle: f64::INFINITY };
        for i in 0..self.scenario.system.n_agents() {
            self.check_agent(frame, i, &mut found, &mut nearest);
        }
        self.check_links(frame, &mut found);
        self.stall.goals(frame.t, largest_goal_error(&self.scenario.targets, frame.agents));
        self.summary.safety_violations += found.len() as u64;
        if nearest.agent.is_finite() {
            self.summary.min_agent_distance = fmin(self.summary.min_agent_distance, nearest.agent);
        }
        if nearest.obstacle.is_finite() {
            self.summary.min_obstacle_distance = fmin(self.summary.min_obstacle_distance, nearest.obstacle);
        }
        let (ln_h, margin) = self.check_certificate(frame, &mut found);
        if self.scenario.system.safety.mode == SafetyMode::Guarded {
            self.check_guard_invariant(frame, &mut found);
        }
        self.onsets(frame, found);
        self.summary.ticks += 1;
        self.summary.first_tick.get_or_insert(frame.tick);
        self.summary.last_tick = Some(frame.tick);
        self.last_agents.clear();
        self.last_agents.extend_from_slice(frame.agents);
        self.record.ln_h = ln_h;
        self.record.margin = margin;
        self.record.min_agent_distance = nearest.agent;
        self.record.min_obstacle_distance = nearest.obstacle;
        &self.record
    }

    /// Every state (agents, then obstacles), the grid over them (the
    /// frame's, or one built and tabulated here, on the pool if there is
    /// one), and each agent's acceleration under its applied control.
    fn load(&mut self, frame: &Frame<'_>) {
        let system = &self.scenario.system;
        self.states.clear();
        self.states.extend_from_slice(frame.agents);
        self.states.extend_from_slice(frame.obstacles);
        if frame.grid.is_none() {
            self.grid.rebuild(self.states.iter().map(|s| s.p));
            self.grid.tabulate(frame.agents.len(), self.pool.as_deref());
        }
        self.acc.clear();
        for (i, x) in frame.agents.iter().enumerate() {
            self.acc.push(system.agents[i].model.acceleration(&x.p, &x.q, &frame.controls[i]));
        }
        self.acc.extend(frame.obstacles.iter().map(|_| Vec3::zeros()));
    }

    /// The grid of this frame's states: the frame's, or the verifier's own.
    fn grid<'a>(&'a self, frame: &Frame<'a>) -> &'a Grid {
        frame.grid.unwrap_or(&self.grid)
    }

    /// The agents' control terms recomputed from the truth (a process
    /// whose control fails gets NaN terms: its B_i is undefined).
    fn recompute_outputs(&mut self, frame: &Frame<'_>) {
        let system = &self.scenario.system;
        let scene = Scene {
            states: &self.states,
            grid: frame.grid.unwrap_or(&self.grid),
            leader: self.scenario.leader_signal(frame.leader),
            t: frame.t,
            capacity: MAX_NEIGHBORS,
        };
        self.outputs.clear();
        for i in 0..system.n_agents() {
            let (perception, _) = perceive(system, i, &scene, &mut self.neighbors);
            self.outputs.push(system.control(i, &perception, true).unwrap_or(UNDEFINED_OUTPUT));
        }
    }

    /// Agent i: its constraint c_i, its distances, its record row and the
    /// live Assumption 1 check.
    fn check_agent(&mut self, frame: &Frame<'_>, i: usize, found: &mut Found, nearest: &mut Nearest) {
        let system = &self.scenario.system;
        let x = &frame.agents[i];
        let c = system.agents[i].constraint.evaluate(&x.p, &x.q).c;
        let h0 = system.individual_factor(i, x).value;
        if !(c > 0.0) {
            found.push((EventKind::Constraint, vec![i], format!("c = {c:.6}")));
        }
        self.summary.min_c = fmin(self.summary.min_c, c);
        let min_d = self.distances(self.grid(frame), i, found, nearest);
        let u = frame.controls[i];
        let delta_norm = (u - frame.nominal[i]).norm();
        self.summary.max_control_norm = Some(self.summary.max_control_norm.map_or(u.norm(), |m: f64| m.max(u.norm())));
        let o = frame.outputs.map_or_else(|| self.outputs[i], |v| v[i]);
        let near = near_assumption1(o.a, &o.b, o.barrier, system.params.gamma, self.scenario.dt);
        if near {
            self.summary.beyond.near_assumption1.flag(i, frame.tick);
        }
        let active = delta_norm > 0.0;
        self.record.agents[i] =
            AgentRecord { c, h0, barrier: o.barrier, delta_norm, min_d, active, near_assumption1: near };
        if let Some(goal) = self.scenario.targets[i] {
            let sample =
                AgentSample { speed: x.q.norm(), nominal: frame.nominal[i].norm(), distance: (x.p - goal).norm() };
            self.stall.observe(frame.tick, i, &sample);
        }
        self.check_assumption1(frame, i, &o);
        self.check_saturation(frame, i, &o);
    }

    /// Agent i's bounded actuator (docs/design.md §17): a tick whose
    /// applied u is at u_max is saturated, and unsafe when the paper's
    /// condition (16) fails at it, Ḃ_i + κB_i < 0.
    fn check_saturation(&mut self, frame: &Frame<'_>, i: usize, o: &ControlOutput) {
        let Some(u_max) = self.scenario.u_max[i] else { return };
        let u = frame.controls[i];
        if !at_bound(&u, u_max) {
            return;
        }
        let beyond = &mut self.summary.beyond;
        beyond.saturated_ticks.flag(i, frame.tick);
        if barrier_rate_margin(o, &u, self.scenario.system.params.kappa) < 0.0 {
            beyond.saturated_unsafe.flag(i, frame.tick);
        }
    }

    /// Agent i's distances within R: collisions (d ≤ r) with agents j > i
    /// and with obstacles; returns its nearest distance (∞ if none).
    fn distances(&self, grid: &Grid, i: usize, found: &mut Found, nearest: &mut Nearest) -> f64 {
        let p = self.scenario.system.params;
        let n = self.scenario.system.n_agents();
        let mut min_d = f64::INFINITY;
        let mut visit = |j: usize, d: f64| {
            if j == i {
                return;
            }
            min_d = min_d.min(d);
            if j < n {
                if j > i {
                    nearest.agent = nearest.agent.min(d);
                    if !(d > p.r) {
                        found.push((EventKind::Collision, vec![i, j], format!("d = {d:.6} (r = {})", p.r)));
                    }
                }
            } else {
                nearest.obstacle = nearest.obstacle.min(d);
                if !(d > p.r) {
                    let detail = format!("d = {d:.6} (r = {}), obstacle {}", p.r, j - n);
                    found.push((EventKind::ObstacleCollision, vec![i, j], detail));
                }
            }
        };
        grid.for_each_near(i, p.sensing_range, &mut visit);
        min_d
    }

    /// Assumption 1 (16) at agent i's state: counted, the first 20
    /// violations listed.
    fn check_assumption1(&mut self, frame: &Frame<'_>, i: usize, o: &ControlOutput) {
        match live_check(o, self.scenario.system.params.kappa) {
            LiveCheck::NotRequired => {}
            LiveCheck::Holds => self.summary.assumption1_checks += 1,
            LiveCheck::Violated { required_kappa } => {
                self.summary.assumption1_checks += 1;
                self.summary.assumption1_violations += 1;
                if self.summary.assumption1_violations <= 20 {
                    let detail = format!("‖b‖ ≈ 0 and L_f B = {:.4e} ≤ −κB: needs κ > {required_kappa:.3}", o.lf_b);
                    push_event(&mut self.summary, frame.tick, frame.t, EventKind::Assumption1, vec![i], detail);
                }
            }
        }
    }

    /// Every link of E(0) stays within R.
    fn check_links(&mut self, frame: &Frame<'_>, found: &mut Found) {
        let range = self.scenario.system.params.sensing_range;
        for &(i, j) in &self.scenario.system.links {
            let d = (frame.agents[i].p - frame.agents[j].p).norm();
            self.summary.min_link_distance = fmin(self.summary.min_link_distance, d);
            self.summary.max_link_distance = Some(self.summary.max_link_distance.map_or(d, |m: f64| m.max(d)));
            if !(d < range) {
                found.push((EventKind::LinkLost, vec![i, j], format!("d = {d:.6} (R = {range})")));
            }
        }
    }

    /// ln H and its margin d(ln H)/dt + κN (23) (its pairs on the pool if
    /// there is one), and the discrete margin against the previous tick;
    /// returns (ln H, margin).
    fn check_certificate(&mut self, frame: &Frame<'_>, found: &mut Found) -> (Option<f64>, Option<f64>) {
        let tick = frame.tick;
        let system = &self.scenario.system;
        let grid = frame.grid.unwrap_or(&self.grid);
        let truth = (self.states.as_slice(), self.acc.as_slice());
        let cert = certificate_in(self.pool.as_deref(), system, truth, grid, &mut self.scratch);
        let guarded = system.safety.mode == SafetyMode::Guarded;
        let before = self.summary.certificate_violations;
        let mut paper_found = Vec::new();
        let found_paper = if guarded { &mut paper_found } else { &mut *found };
        match (cert.ln_h, cert.margin) {
            (Some(l), Some(m)) => {
                self.summary.min_ln_h = fmin(self.summary.min_ln_h, l);
                self.summary.min_certificate_margin = fmin(self.summary.min_certificate_margin, m);
                if !(m > 0.0) {
                    self.summary.certificate_violations += 1;
                    found_paper.push((EventKind::Certificate, vec![], format!("d(ln H)/dt + κN = {m:.6e}")));
                }
            }
            _ => {
                self.summary.certificate_violations += 1;
                self.summary.certificate_undefined_ticks += 1;
                let (agents, what) = match cert.broken {
                    Some(FactorId::Individual { agent }) => (vec![agent], "h⁰"),
                    Some(FactorId::Collision { i, j }) => (vec![i, j], "z¹"),
                    Some(FactorId::Link { i, j }) => (vec![i, j], "z̄¹"),
                    None => (vec![], "?"),
                };
                found_paper.push((EventKind::Certificate, agents, format!("H ≤ 0: factor {what} ≤ 0, ln H undefined")));
            }
        }
        if guarded {
            self.summary.beyond.paper_certificate_violations += self.summary.certificate_violations - before;
            self.summary.certificate_violations = before;
        }
        let (kappa, n) = (system.params.kappa, system.n_agents());
        if let Some((prev_tick, prev_ln)) = self.prev
            && prev_tick + 1 == tick
            && let Some(dm) = discrete_margin(prev_ln, cert.ln_h, kappa, n, self.scenario.dt)
        {
            self.summary.min_discrete_margin = fmin(self.summary.min_discrete_margin, dm);
            if !(dm >= 0.0) {
                self.summary.discrete_certificate_violations += 1;
            }
        }
        self.prev = Some((tick, cert.ln_h));
        (cert.ln_h, cert.margin)
    }

    /// Guarded mode: the invariant set (G8) of docs/design.md §21 at this
    /// tick's truth; a tick outside it is a certificate violation, each
    /// breach an event.
    fn check_guard_invariant(&mut self, frame: &Frame<'_>, found: &mut Found) {
        let system = &self.scenario.system;
        let n = system.n_agents();
        let (grid, states, range) = (self.grid(frame), &self.states, system.params.sensing_range);
        let slack = safeswarm_control::guard::invariant::VERIFY_SLACK;
        let breaches = system.guard_breaches_near(&states[..n], &states[n..], slack, |i, visit| {
            grid.for_each_near(i, range, |j, _| visit(j));
        });
        if breaches.is_empty() {
            return;
        }
        self.summary.certificate_violations += 1;
        for b in breaches {
            let agents = match b {
                Breach::Speed { agent, .. } | Breach::Constraint { agent, .. } => vec![agent],
                Breach::Pair { i, j, .. } => vec![i, j],
                Breach::Obstacle { agent, obstacle, .. } => vec![agent, obstacle],
            };
            found.push((EventKind::Certificate, agents, b.to_string()));
        }
    }

    /// Each violation is an event when it starts (or restarts after a gap
    /// in observation); every tick of it is counted by the checks.
    fn onsets(&mut self, frame: &Frame<'_>, found: Found) {
        let contiguous = self.summary.last_tick.is_some_and(|l| l + 1 == frame.tick);
        self.active_next.clear();
        for (kind, agents, detail) in found {
            let key = (kind, agents);
            if !(contiguous && self.active.contains(&key)) {
                push_event(&mut self.summary, frame.tick, frame.t, key.0, key.1.clone(), detail);
            }
            self.active_next.push(key);
        }
        std::mem::swap(&mut self.active, &mut self.active_next);
    }

    /// Records a runaway (the run stopped early).
    pub fn runaway(&mut self, tick: u64, agent: usize, detail: String) {
        let e =
            Event { tick, t: tick as f64 * self.scenario.dt, kind: EventKind::Runaway, agents: vec![agent], detail };
        self.summary.violations.push(e.clone());
        self.summary.runaway = Some(e);
    }

    /// The summary so far, without the end-of-run figures.
    #[must_use]
    pub fn current(&self) -> &Summary {
        &self.summary
    }

    /// True when anything that makes the verdict "violated" was seen.
    #[must_use]
    pub fn violated(&self) -> bool {
        self.summary.violated()
    }

    /// The summary so far; `wall_time` [s] is the caller's.
    #[must_use]
    pub fn summary(&self, wall_time: f64) -> Summary {
        let mut s = self.summary.clone();
        s.wall_time = wall_time;
        if let (Some(a), Some(b)) = (s.first_tick, s.last_tick) {
            s.sim_time = (b - a) as f64 * self.scenario.dt;
        }
        s.max_goal_error = largest_goal_error(&self.scenario.targets, &self.last_agents);
        s.beyond.stalled_agents = self.stall.stalled().to_vec();
        s.beyond.time_to_goals = self.stall.time_to_goals();
        s.beyond.safety_lost = s.safety_violations > 0 || s.runaway.is_some();
        s.verdict = s.judge().into();
        s
    }
}

#[cfg(test)]
mod tests;
