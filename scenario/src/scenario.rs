//! The checked scenario: everything a run needs, nothing unvalidated (built
//! by `load.rs` and `resolver.rs`), and the virtual leader's
//! motion.

use std::path::PathBuf;

use safeswarm_control::obstacle::ObstacleMotion;
use safeswarm_control::sampled::SafetyMode;
use safeswarm_control::{AgentState, LeaderSignal, System, Vec3};

use crate::checks::{check_ticks, positive};
use crate::error::LoadError;
use crate::file::Fallback;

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
