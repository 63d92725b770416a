//! The summary's figures beyond the paper: the near-Assumption-1 indicator,
//! stalled agents and the time to goals (docs/design.md §15–§16), and the
//! bounded actuators' counters (§17). They are flattened into the
//! summary's JSON.

use serde::Serialize;

/// One agent's flags of one kind.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct FlaggedAgent {
    /// The agent.
    pub agent: usize,
    /// First tick flagged.
    pub first_tick: u64,
    /// Ticks flagged.
    pub ticks: u64,
}

/// Agent-ticks flagged by one per-agent, per-tick test, with each agent's
/// first tick.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Default)]
pub struct Flagged {
    /// Agent-ticks flagged.
    pub ticks: u64,
    /// The first tick any agent was flagged.
    pub first_tick: Option<u64>,
    /// The agents flagged, in the order of their first flag.
    pub agents: Vec<FlaggedAgent>,
}

/// One agent's near-Assumption-1 flags.
pub type NearAgent = FlaggedAgent;

/// The near-Assumption-1 indicator (S6): a_i > 0 and the closed form's δ
/// moves B_i over one tick by more than η B_i.
pub type NearAssumption1 = Flagged;

impl Flagged {
    /// Counts a flag of `agent` at `tick` (ticks are observed in order).
    pub fn flag(&mut self, agent: usize, tick: u64) {
        self.ticks += 1;
        self.first_tick.get_or_insert(tick);
        match self.agents.iter_mut().find(|a| a.agent == agent) {
            Some(a) => a.ticks += 1,
            None => self.agents.push(FlaggedAgent { agent, first_tick: tick, ticks: 1 }),
        }
    }

    /// Whether `agent` was ever flagged.
    #[must_use]
    pub fn has(&self, agent: usize) -> bool {
        self.agents.iter().any(|a| a.agent == agent)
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
    /// Agent-ticks whose applied u was at the agent's bound u_max
    /// (docs/design.md §17).
    pub saturated_ticks: Flagged,
    /// Agent-ticks at the bound where the applied u breaks the paper's
    /// condition, Ḃ_i + κB_i < 0 (docs/design.md §17).
    pub saturated_unsafe: Flagged,
    /// The run lost safety (a safety violation or a runaway).
    pub safety_lost: bool,
    /// The safety mode the agents ran: "paper", "sampled" or "guarded".
    pub safety_mode: String,
    /// Guarded mode: ticks where the paper's certificate (23) failed. The
    /// mode keeps its own invariant set (docs/design.md §21), whose breaches
    /// are the run's certificate violations; the paper's H is reported
    /// beside it and is not part of the verdict. Always 0 in the other modes.
    pub paper_certificate_violations: u64,
    /// Guarded mode: agent-ticks whose command the world's actuator stage
    /// replaced (a late, held, fallback or lying one; docs/design.md §21).
    /// Sampled mode: agent-ticks whose held command (not computed on the
    /// tick's sample) failed (S1) on the truth and was replaced by the
    /// rule's choice (docs/design.md §20, (S16)). The world's count: a
    /// monitor, which sees the truth and not the requests, reports 0.
    pub guard_overrides: u64,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flags_keep_the_first_tick_and_count_per_agent() {
        let mut n = Flagged::default();
        n.flag(3, 10);
        n.flag(1, 12);
        n.flag(3, 11);
        assert_eq!(n.ticks, 3);
        assert_eq!(n.agents[0], FlaggedAgent { agent: 3, first_tick: 10, ticks: 2 });
        assert_eq!(n.agents[1], FlaggedAgent { agent: 1, first_tick: 12, ticks: 1 });
        assert_eq!(n.first_tick, Some(10));
        assert!(n.has(1) && !n.has(0));
    }
}
