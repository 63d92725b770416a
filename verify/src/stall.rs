//! Stalled agents and the time to goals, from the truth (docs/design.md
//! §16): an agent with a goal (a swap target) is stalled when, over a
//! whole window of [`STALL_WINDOW`] seconds, it is slower than
//! [`STALL_SPEED`], its applied nominal still asks for at least
//! [`STALL_NOMINAL`], it is farther than [`GOAL_TOLERANCE`] from its goal,
//! and its distance to the goal fell by at most [`STALL_PROGRESS`].

use safeswarm_control::{AgentState, Vec3};
use serde::Serialize;

/// The window [s] over which a stall must hold (1 s).
pub const STALL_WINDOW: f64 = 1.0;

/// ‖q_i‖ below this [m/s] (0.05).
pub const STALL_SPEED: f64 = 0.05;

/// ‖û_i‖ at least this [m/s²] (0.1): the nominal still wants to move.
pub const STALL_NOMINAL: f64 = 0.1;

/// Progress to the goal over the window at most this [m] (0.01).
pub const STALL_PROGRESS: f64 = 0.01;

/// An agent within this distance of its goal has arrived [m] (0.1).
pub const GOAL_TOLERANCE: f64 = 0.1;

/// One stalled agent (its first stall).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StalledAgent {
    /// The agent.
    pub agent: usize,
    /// The tick its stall began (the start of the first full window).
    pub from_tick: u64,
    /// Its distance to the goal at the last tick it was still stalled [m].
    pub distance_to_goal: f64,
}

/// One agent's current candidate window: its first tick and distance.
#[derive(Debug, Clone, Copy)]
struct Window {
    tick: u64,
    distance: f64,
}

/// What one agent shows at one tick.
#[derive(Debug, Clone, Copy)]
pub struct AgentSample {
    /// ‖q_i‖ [m/s].
    pub speed: f64,
    /// ‖û_i‖ of the applied control [m/s²].
    pub nominal: f64,
    /// ‖p_i − p_i*‖ [m].
    pub distance: f64,
}

impl AgentSample {
    fn at_rest_off_goal(&self) -> bool {
        self.speed < STALL_SPEED && self.nominal >= STALL_NOMINAL && self.distance > GOAL_TOLERANCE
    }
}

/// The stall detector and the goal clock over a run.
#[derive(Debug, Clone)]
pub struct StallWatch {
    window_ticks: u64,
    windows: Vec<Option<Window>>,
    stalled: Vec<StalledAgent>,
    /// Agents currently in their first stall (index into `stalled`).
    ongoing: Vec<Option<usize>>,
    time_to_goals: Option<f64>,
}

impl StallWatch {
    /// A watch over `n` agents at tick length `dt` [s].
    #[must_use]
    pub fn new(n: usize, dt: f64) -> Self {
        Self {
            window_ticks: (STALL_WINDOW / dt).ceil().max(1.0) as u64,
            windows: vec![None; n],
            stalled: Vec::new(),
            ongoing: vec![None; n],
            time_to_goals: None,
        }
    }

    /// Agent `i` at `tick`.
    pub fn observe(&mut self, tick: u64, i: usize, s: &AgentSample) {
        if !s.at_rest_off_goal() {
            self.windows[i] = None;
            self.ongoing[i] = None;
            return;
        }
        let w = *self.windows[i].get_or_insert(Window { tick, distance: s.distance });
        if let Some(k) = self.ongoing[i] {
            self.stalled[k].distance_to_goal = s.distance;
            return;
        }
        let full = tick.saturating_sub(w.tick) >= self.window_ticks;
        let first = !self.stalled.iter().any(|a| a.agent == i);
        if full && first && w.distance - s.distance <= STALL_PROGRESS {
            self.ongoing[i] = Some(self.stalled.len());
            self.stalled.push(StalledAgent { agent: i, from_tick: w.tick, distance_to_goal: s.distance });
        } else if full {
            // Progress was made: slide the window to start here.
            self.windows[i] = Some(Window { tick, distance: s.distance });
        }
    }

    /// The largest distance to a goal this tick (`None`: no agent has a
    /// goal); the first time `t` [s] it is within [`GOAL_TOLERANCE`] is kept.
    pub fn goals(&mut self, t: f64, largest: Option<f64>) {
        if self.time_to_goals.is_none() && largest.is_some_and(|d| d <= GOAL_TOLERANCE) {
            self.time_to_goals = Some(t);
        }
    }

    /// The stalled agents, in the order their stall was found.
    #[must_use]
    pub fn stalled(&self) -> &[StalledAgent] {
        &self.stalled
    }

    /// The first time every agent with a goal was within
    /// [`GOAL_TOLERANCE`] of it [s].
    #[must_use]
    pub fn time_to_goals(&self) -> Option<f64> {
        self.time_to_goals
    }
}

/// max_i ‖p_i − p_i*‖ over the agents with a goal [m] (`None`: none has one).
#[must_use]
pub fn largest_goal_error(targets: &[Option<Vec3>], agents: &[AgentState]) -> Option<f64> {
    targets.iter().zip(agents).filter_map(|(t, x)| t.map(|t| (x.p - t).norm())).reduce(f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;

    const REST: AgentSample = AgentSample { speed: 0.0, nominal: 1.0, distance: 1.5 };

    #[test]
    fn a_full_window_at_rest_off_goal_is_a_stall_from_its_start() {
        let mut w = StallWatch::new(1, 0.1);
        for k in 5..=15 {
            w.observe(k, 0, &REST);
        }
        assert_eq!(w.stalled(), &[StalledAgent { agent: 0, from_tick: 5, distance_to_goal: 1.5 }]);
    }

    #[test]
    fn moving_arrived_or_unasked_agents_are_not_stalled() {
        let mut w = StallWatch::new(1, 0.1);
        for k in 0..30 {
            let s = match k % 3 {
                0 => AgentSample { speed: 0.2, ..REST },
                1 => AgentSample { distance: 0.05, ..REST },
                _ => AgentSample { nominal: 0.0, ..REST },
            };
            w.observe(k, 0, &s);
        }
        for k in 30..39 {
            w.observe(k, 0, &REST);
        }
        assert!(w.stalled().is_empty());
    }

    #[test]
    fn slow_progress_beyond_the_bound_is_not_a_stall() {
        let mut w = StallWatch::new(1, 0.1);
        for k in 0..40 {
            w.observe(k, 0, &AgentSample { distance: 1.5 - 0.004 * k as f64, ..REST });
        }
        assert!(w.stalled().is_empty());
    }

    #[test]
    fn the_goal_clock_keeps_the_first_arrival() {
        let mut w = StallWatch::new(1, 0.1);
        w.goals(1.0, Some(0.5));
        w.goals(2.0, Some(0.1));
        w.goals(3.0, Some(0.0));
        assert_eq!(w.time_to_goals(), Some(2.0));
    }
}
