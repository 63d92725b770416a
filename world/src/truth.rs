//! The world's truth and its step: RK4 with zero-order hold for every agent,
//! analytic motion for obstacles and the leader. The in-process and the
//! multi-process runs both step with this code, so lockstep runs agree
//! exactly.

use rayon::prelude::*;
use safeswarm_control::integrate::rk4_step;
use safeswarm_control::neighbors::Grid;
use safeswarm_control::perception::{SenseReport, sense};
use safeswarm_control::{AgentState, Neighbor, Perception, Scene, Vec3, perceive};
use safeswarm_scenario::Scenario;
use safeswarm_scenario::capacity::MAX_NEIGHBORS;
use safeswarm_verify::Frame;

/// Fewest agents a worker takes at a time in [`Truth::step_on`].
const MIN_AGENTS_PER_JOB: usize = 64;

/// Every state at one tick.
#[derive(Debug, Clone)]
pub struct Truth {
    /// Tick k.
    pub tick: u64,
    /// Agents then obstacles (V_o order).
    pub states: Vec<AgentState>,
    /// The leader, if any.
    pub leader: Option<AgentState>,
    n_agents: usize,
    /// The grid over `states`' positions, rebuilt once per step.
    grid: Grid,
    /// The tick whose neighbours the grid holds ([`Truth::tabulate`]).
    tabulated: Option<u64>,
}

impl Truth {
    /// The initial truth of a scenario.
    #[must_use]
    pub fn new(scenario: &Scenario) -> Self {
        let mut states = scenario.initial.clone();
        states.extend(scenario.obstacle_states(0.0));
        let mut t = Self {
            tick: 0,
            states,
            leader: scenario.leader.map(|l| l.state_at(0.0)),
            n_agents: scenario.initial.len(),
            grid: Grid::new(scenario.system.params.sensing_range, scenario.dim() == 2),
            tabulated: None,
        };
        t.grid.rebuild(t.states.iter().map(|s| s.p));
        t
    }

    /// What the verifier checks at tick k (time t [s]): this truth and the
    /// controls applied over the next tick; `outputs`, the agents' own
    /// control terms when the caller has them (in-process).
    #[must_use]
    pub fn frame<'a>(
        &'a self,
        (k, t): (u64, f64),
        controls: &'a [Vec3],
        nominal: &'a [Vec3],
        outputs: Option<&'a [safeswarm_control::ControlOutput]>,
    ) -> Frame<'a> {
        Frame {
            tick: k,
            t,
            agents: self.agents(),
            obstacles: self.obstacles(),
            leader: self.leader,
            controls,
            nominal,
            outputs,
            grid: Some(&self.grid),
        }
    }

    /// Tabulates every agent's neighbours within R for this tick's searches
    /// (sensing, the actuator stage, the verifier), on `pool` if given;
    /// once per tick, a second call is free.
    pub fn tabulate(&mut self, pool: Option<&rayon::ThreadPool>) {
        if self.tabulated != Some(self.tick) {
            self.grid.tabulate(self.n_agents, pool);
            self.tabulated = Some(self.tick);
        }
    }

    /// Time of the current tick [s]: k dt.
    #[must_use]
    pub fn time(&self, scenario: &Scenario) -> f64 {
        self.tick as f64 * scenario.dt
    }

    /// The agents' states.
    #[must_use]
    pub fn agents(&self) -> &[AgentState] {
        &self.states[..self.n_agents]
    }

    /// The obstacles' states.
    #[must_use]
    pub fn obstacles(&self) -> &[AgentState] {
        &self.states[self.n_agents..]
    }

    /// The instant the agents sense at this tick: every body, the leader's
    /// signal, t, and the sensing sample's capacity.
    #[must_use]
    pub fn scene<'a>(&'a self, scenario: &Scenario) -> Scene<'a> {
        Scene {
            states: &self.states,
            grid: &self.grid,
            leader: scenario.leader_signal(self.leader),
            t: self.time(scenario),
            capacity: MAX_NEIGHBORS,
        }
    }

    /// The sensing service (docs/runtime.md §6): what agent i is told this
    /// tick by the one sensing rule, [`perceive`].
    pub fn perceive<'a>(
        &self,
        scenario: &Scenario,
        i: usize,
        out: &'a mut Vec<Neighbor>,
    ) -> (Perception<'a>, SenseReport) {
        perceive(&scenario.system, i, &self.scene(scenario), out)
    }

    /// Every agent and obstacle within R of agent i, in index order, with
    /// no capacity (the guarded mode's actuator stage, docs/design.md §21).
    pub fn sense_unbounded(&self, scenario: &Scenario, i: usize, out: &mut Vec<Neighbor>) {
        sense(&scenario.system.params, i, &self.states, &self.grid, usize::MAX, out);
    }

    /// Advances one tick: every agent by RK4 under its held control, the
    /// obstacles and the leader to t_{k+1} exactly.
    pub fn step(&mut self, scenario: &Scenario, controls: &[Vec3]) {
        self.step_on(scenario, controls, None);
    }

    /// [`Truth::step`] with the agents' RK4 steps on `pool` if given (each
    /// agent's step depends on its own state and control: the same states).
    pub fn step_on(&mut self, scenario: &Scenario, controls: &[Vec3], pool: Option<&rayon::ThreadPool>) {
        let (dt, agents) = (scenario.dt, &scenario.system.agents);
        let advance = |(i, x): (usize, &mut AgentState)| *x = rk4_step(&agents[i].model, x, &controls[i], dt);
        let states = &mut self.states[..self.n_agents];
        match pool {
            Some(pool) => {
                pool.install(|| states.par_iter_mut().enumerate().with_min_len(MIN_AGENTS_PER_JOB).for_each(advance))
            }
            None => states.iter_mut().enumerate().for_each(advance),
        }
        self.tick += 1;
        let t = self.time(scenario);
        for (k, o) in scenario.obstacles.iter().enumerate() {
            self.states[self.n_agents + k] = o.state_at(t);
        }
        self.leader = scenario.leader.map(|l| l.state_at(t));
        self.grid.rebuild(self.states.iter().map(|s| s.p));
    }

    /// The first agent whose state is not finite.
    #[must_use]
    pub fn first_non_finite(&self) -> Option<usize> {
        self.agents().iter().position(|x| !x.is_finite())
    }

    /// Tests: every agent's own safe control u = û + δ (5) at this tick.
    #[cfg(test)]
    pub(crate) fn own_controls(&self, scenario: &Scenario) -> Vec<Vec3> {
        let mut neighbors = Vec::new();
        (0..scenario.system.n_agents())
            .map(|i| {
                let (p, _) = self.perceive(scenario, i, &mut neighbors);
                scenario.system.control(i, &p, true).expect("control").u
            })
            .collect()
    }
}
