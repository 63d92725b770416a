//! One step of one learning environment, in Rust (docs/learning.md): every
//! agent's control from what it senses (the scenario's safety mode through
//! `System::control_with`, or none for the unshielded baseline), clipped to
//! its actuator bound as the world clips it, then integrated by the control
//! crate's RK4 (`integrate::rk4_step`, the world's own) over one tick.
//! Flat slices in and out: the caller (`env_core.rs`) owns the numpy side.

use safeswarm_control::integrate::rk4_step;
use safeswarm_control::neighbors::Grid;
use safeswarm_control::saturation::clip;
use safeswarm_control::{AgentState, Neighbor, Scene, Vec3, perceive};
use safeswarm_scenario::Scenario;
use safeswarm_scenario::capacity::MAX_NEIGHBORS;

use crate::env_obs::{Observer, goal_of};

/// What an environment's step is set up with (fixed for its life).
pub struct Core {
    /// The scenario, its safety mode and tick set for the environment.
    pub scenario: Scenario,
    /// Apply the filter (false: the nominal û as commanded, δ ≡ 0).
    pub safety: bool,
    /// Per agent: its û is the caller's action (else the scenario's nominal).
    pub learned: Vec<bool>,
    /// The observation's layout.
    pub observer: Observer,
}

/// Why a step could not be computed.
#[derive(Debug, thiserror::Error)]
pub enum StepError {
    /// The control crate refused an agent's control (non-finite input or output).
    #[error("environment {env}: {message}")]
    Control {
        /// The environment (0 for a single one).
        env: usize,
        /// The control crate's message, naming the agent.
        message: String,
    },
}

/// One environment's outputs: flat rows, one (or `dim`, `obs_dim`) per agent.
#[derive(Debug, Default)]
pub struct StepOut {
    /// Next positions (N·dim) [m].
    pub p: Vec<f64>,
    /// Next velocities (N·dim) [m/s].
    pub q: Vec<f64>,
    /// Next observations (N·obs_dim).
    pub obs: Vec<f64>,
    /// ‖u_i − û_i‖ of the applied control [m/s²].
    pub delta_norm: Vec<f64>,
    /// B_i (20) at the sample.
    pub barrier: Vec<f64>,
    /// Some body lies within r of agent i after the step.
    pub collision: Vec<bool>,
    /// c_i < 0 after the step.
    pub breach: Vec<bool>,
}

impl StepOut {
    fn new(n: usize, dim: usize, obs_dim: usize) -> Self {
        Self {
            p: vec![0.0; n * dim],
            q: vec![0.0; n * dim],
            obs: vec![0.0; n * obs_dim],
            delta_norm: vec![0.0; n],
            barrier: vec![0.0; n],
            collision: vec![false; n],
            breach: vec![false; n],
        }
    }
}

/// Every body's state at time t: agents from the flat rows, then the
/// scenario's obstacles (V_o order).
pub fn bodies(scenario: &Scenario, p: &[f64], q: &[f64], t: f64) -> Vec<AgentState> {
    let dim = scenario.dim();
    let row = |a: &[f64], i: usize| {
        let mut v = Vec3::zeros();
        v.as_mut_slice()[..dim].copy_from_slice(&a[i * dim..(i + 1) * dim]);
        v
    };
    let n = scenario.system.n_agents();
    let mut all: Vec<AgentState> = (0..n).map(|i| AgentState::new(row(p, i), row(q, i))).collect();
    all.extend(scenario.obstacle_states(t));
    all
}

/// A grid over every body's position, R per cell.
pub fn grid_of(scenario: &Scenario, all: &[AgentState]) -> Grid {
    let mut grid = Grid::new(scenario.system.params.sensing_range, scenario.dim() == 2);
    grid.rebuild(all.iter().map(|s| s.p));
    grid
}

/// Steps one environment at time t [s] under the actions `a` (N·dim) [m/s²].
///
/// # Errors
/// An agent's control is refused by the control crate.
pub fn step(core: &Core, env: usize, (p, q, a): (&[f64], &[f64], &[f64]), t: f64) -> Result<StepOut, StepError> {
    let sc = &core.scenario;
    let (n, dim) = (sc.system.n_agents(), sc.dim());
    let mut out = StepOut::new(n, dim, core.observer.obs_dim());
    let all = bodies(sc, p, q, t);
    let grid = grid_of(sc, &all);
    let leader = sc.leader_signal(sc.leader.map(|l| l.state_at(t)));
    let scene = Scene { states: &all, grid: &grid, leader, t, capacity: MAX_NEIGHBORS };
    let mut nbs: Vec<Neighbor> = Vec::with_capacity(MAX_NEIGHBORS);
    let mut next = all.clone();
    for i in 0..n {
        let (perception, _) = perceive(&sc.system, i, &scene, &mut nbs);
        let o = if core.learned[i] {
            let mut u_hat = Vec3::zeros();
            u_hat.as_mut_slice()[..dim].copy_from_slice(&a[i * dim..(i + 1) * dim]);
            sc.system.control_with(i, &perception, core.safety, |_| u_hat)
        } else {
            sc.system.control(i, &perception, core.safety)
        }
        .map_err(|e| StepError::Control { env, message: e.to_string() })?;
        let u = sc.u_max.get(i).copied().flatten().map_or(o.u, |m| clip(&o.u, m));
        out.delta_norm[i] = (u - o.u_nominal).norm();
        out.barrier[i] = o.barrier;
        next[i] = rk4_step(&sc.system.agents[i].model, &all[i], &u, sc.dt);
    }
    let t1 = t + sc.dt;
    for (slot, o) in next[n..].iter_mut().zip(sc.obstacle_states(t1)) {
        *slot = o;
    }
    let grid = grid_of(sc, &next);
    judge(sc, &next, &grid, (&mut out.collision, &mut out.breach));
    for (i, x) in next[..n].iter().enumerate() {
        out.p[i * dim..(i + 1) * dim].copy_from_slice(&x.p.as_slice()[..dim]);
        out.q[i * dim..(i + 1) * dim].copy_from_slice(&x.q.as_slice()[..dim]);
    }
    core.observer.observe(sc, &next, &grid, t1, &mut out.obs);
    Ok(out)
}

/// Collision (another body at d ≤ r) and breach (c_i ≤ 0) of every agent
/// at the states `all` (agents then obstacles), `grid` built over them: the
/// verifier's edges (`!(d > r)`, `!(c > 0)`, verify/src/verify.rs), so a
/// state that is not a number counts as both.
pub fn judge(sc: &Scenario, all: &[AgentState], grid: &Grid, (collision, breach): (&mut [bool], &mut [bool])) {
    let (r, big_r) = (sc.system.params.r, sc.system.params.sensing_range);
    for i in 0..sc.system.n_agents() {
        let mut hit = !all[i].p.iter().all(|x| x.is_finite());
        // Within R (the grid's cell, r < R), as the verifier asks: d = r is seen.
        grid.for_each_within(&all[i].p, big_r, |j, d| hit |= j != i && !(d > r));
        collision[i] = hit;
        breach[i] = !(sc.system.agents[i].constraint.evaluate(&all[i].p, &all[i].q).c > 0.0);
    }
}

/// The goal of every agent at time t (N·dim) [m]: see [`goal_of`].
pub fn goals(scenario: &Scenario, t: f64, out: &mut [f64]) {
    let dim = scenario.dim();
    for i in 0..scenario.system.n_agents() {
        out[i * dim..(i + 1) * dim].copy_from_slice(&goal_of(scenario, i, t).as_slice()[..dim]);
    }
}
