//! The summary's figures of the sampled-mode work (docs/design.md §15): the
//! near-Assumption-1 indicator, stalled agents and the time to goals. They
//! are flattened into the summary's JSON.

use serde::Serialize;

/// One agent's near-Assumption-1 flags.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct NearAgent {
    /// The agent.
    pub agent: usize,
    /// First tick flagged.
    pub first_tick: u64,
    /// Ticks flagged.
    pub ticks: u64,
}

/// The near-Assumption-1 indicator (S6): a_i > 0 and the closed form's δ
/// moves B_i over one tick by more than η B_i.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Default)]
pub struct NearAssumption1 {
    /// Agent-ticks flagged.
    pub ticks: u64,
    /// The agents flagged, in the order of their first flag.
    pub agents: Vec<NearAgent>,
}

impl NearAssumption1 {
    /// Counts a flag of `agent` at `tick`.
    pub fn flag(&mut self, agent: usize, tick: u64) {
        self.ticks += 1;
        match self.agents.iter_mut().find(|a| a.agent == agent) {
            Some(a) => a.ticks += 1,
            None => self.agents.push(NearAgent { agent, first_tick: tick, ticks: 1 }),
        }
    }

    /// The first tick any agent was flagged.
    #[must_use]
    pub fn first_tick(&self) -> Option<u64> {
        self.agents.iter().map(|a| a.first_tick).min()
    }
}

/// The figures beyond the paper's, in the summary.
#[derive(Debug, Clone, PartialEq, Serialize, Default)]
pub struct BeyondPaper {
    /// The near-Assumption-1 indicator.
    pub near_assumption1: NearAssumption1,
    /// Agents stalled short of their goal (docs/design.md §16).
    pub stalled_agents: Vec<crate::stall::StalledAgent>,
    /// The first time every agent with a goal was within 0.1 m of it [s].
    pub time_to_goals: Option<f64>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flags_keep_the_first_tick_and_count_per_agent() {
        let mut n = NearAssumption1::default();
        n.flag(3, 10);
        n.flag(1, 12);
        n.flag(3, 11);
        assert_eq!(n.ticks, 3);
        assert_eq!(n.agents[0], NearAgent { agent: 3, first_tick: 10, ticks: 2 });
        assert_eq!(n.first_tick(), Some(10));
    }
}
