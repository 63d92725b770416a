//! The runtime's own fault counters: faults of processes, rejected messages,
//! stale commands and deadline misses. These are what the world (or a
//! monitor, from the truth flags) reports about the run's processes, not
//! what the truth shows, so they are kept here, apart from the
//! [`crate::Verifier`], and merged into its summary at the end.

use crate::summary::{Event, Summary};

/// Faults and counters of a run's processes.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Ledger {
    faults: Vec<Event>,
    rejected_messages: u64,
    stale_commands: u64,
    deadline_misses_per_agent: Vec<u64>,
    guard_overrides: u64,
}

impl Ledger {
    /// An empty ledger for `n_agents` agents.
    #[must_use]
    pub fn new(n_agents: usize) -> Self {
        Self { deadline_misses_per_agent: vec![0; n_agents], ..Self::default() }
    }

    /// Records a process fault or another degradation: in tick order, and
    /// within one tick by first agent (the order in which one tick's
    /// commands were read is not deterministic; this is). Events of one
    /// agent in one tick keep the order they came in. Callers record in
    /// tick order, so a new event only moves before others of its own
    /// tick: a reader that streams the list (the MCAP recorder) may treat
    /// earlier ticks as final.
    pub fn fault(&mut self, event: Event) {
        let key = |e: &Event| (e.tick, e.agents.first().copied().unwrap_or(usize::MAX));
        let at = self.faults.iter().rposition(|e| key(e) <= key(&event)).map_or(0, |p| p + 1);
        self.faults.insert(at, event);
    }

    /// The faults so far, in order.
    #[must_use]
    pub fn faults(&self) -> &[Event] {
        &self.faults
    }

    /// Counts a rejected message.
    pub fn rejected(&mut self) {
        self.rejected_messages += 1;
    }

    /// Counts `n` commands the guarded mode's actuator stage replaced
    /// (docs/design.md §21).
    pub fn guard_overrides(&mut self, n: usize) {
        self.guard_overrides += n as u64;
    }

    /// Counts a command that came after its tick.
    pub fn stale(&mut self) {
        self.stale_commands += 1;
    }

    /// Counts one deadline miss of `agent` (ignored for an unknown agent).
    pub fn deadline_miss(&mut self, agent: usize) {
        if let Some(m) = self.deadline_misses_per_agent.get_mut(agent) {
            *m += 1;
        }
    }

    /// Sets every agent's deadline misses (a monitor reads them from the
    /// truth samples).
    pub fn set_deadline_misses(&mut self, per_agent: &[u32]) {
        for (m, &v) in self.deadline_misses_per_agent.iter_mut().zip(per_agent) {
            *m = u64::from(v);
        }
    }

    /// Deadline misses of all agents so far.
    #[must_use]
    pub fn deadline_misses(&self) -> u64 {
        self.deadline_misses_per_agent.iter().sum()
    }

    /// Writes the counters into `summary` and judges its verdict again.
    pub fn merge_into(&self, summary: &mut Summary) {
        summary.faults.clone_from(&self.faults);
        summary.rejected_messages = self.rejected_messages;
        summary.stale_commands = self.stale_commands;
        summary.beyond.guard_overrides = self.guard_overrides;
        summary.deadline_misses_per_agent.clone_from(&self.deadline_misses_per_agent);
        summary.deadline_misses = self.deadline_misses();
        summary.verdict = summary.judge().into();
    }

    /// `summary` with the counters merged in.
    #[must_use]
    pub fn merged(&self, mut summary: Summary) -> Summary {
        self.merge_into(&mut summary);
        summary
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::EventKind;

    fn event(kind: EventKind) -> Event {
        Event { tick: 5, t: 0.005, kind, agents: vec![1], detail: "agent 1".into() }
    }

    #[test]
    fn merges_every_counter_and_judges_the_verdict() {
        let mut l = Ledger::new(3);
        l.rejected();
        l.rejected();
        l.stale();
        l.deadline_miss(2);
        l.deadline_miss(2);
        l.deadline_miss(0);
        l.deadline_miss(9);
        l.fault(event(EventKind::AgentHung));
        let s = l.merged(Summary::empty("swap"));
        assert_eq!((s.rejected_messages, s.stale_commands), (2, 1));
        assert_eq!(s.deadline_misses_per_agent, vec![1, 0, 2]);
        assert_eq!(s.deadline_misses, 3);
        assert_eq!(s.faults, vec![event(EventKind::AgentHung)]);
        assert_eq!(s.verdict, "degraded");
    }

    #[test]
    fn one_ticks_faults_are_listed_by_agent_whatever_their_arrival() {
        let at = |tick: u64, agent: usize, kind: EventKind| Event {
            tick,
            t: tick as f64 * 0.001,
            kind,
            agents: vec![agent],
            detail: format!("agent {agent}"),
        };
        let mut l = Ledger::new(6);
        l.fault(at(4, 3, EventKind::AgentHung));
        l.fault(at(5, 5, EventKind::AgentInvalid));
        l.fault(at(5, 2, EventKind::AgentInvalid));
        l.fault(at(5, 2, EventKind::AgentDead));
        l.fault(at(5, 0, EventKind::AgentHung));
        l.fault(at(6, 1, EventKind::AgentDead));
        let order: Vec<(u64, usize, EventKind)> = l.faults().iter().map(|e| (e.tick, e.agents[0], e.kind)).collect();
        assert_eq!(
            order,
            vec![
                (4, 3, EventKind::AgentHung),
                (5, 0, EventKind::AgentHung),
                (5, 2, EventKind::AgentInvalid),
                (5, 2, EventKind::AgentDead),
                (5, 5, EventKind::AgentInvalid),
                (6, 1, EventKind::AgentDead),
            ]
        );
    }

    #[test]
    fn a_neighbor_overflow_alone_stays_safe() {
        let mut l = Ledger::new(2);
        l.fault(event(EventKind::NeighborOverflow));
        assert_eq!(l.merged(Summary::empty("swap")).verdict, "safe");
        l.fault(event(EventKind::AgentDead));
        assert_eq!(l.merged(Summary::empty("swap")).verdict, "degraded");
    }

    #[test]
    fn a_violation_outranks_a_fault() {
        let mut l = Ledger::new(1);
        l.fault(event(EventKind::AgentDead));
        let mut s = Summary::empty("swap");
        s.safety_violations = 1;
        assert_eq!(l.merged(s).verdict, "violated");
    }

    #[test]
    fn a_monitor_sets_misses_from_the_truth() {
        let mut l = Ledger::new(2);
        l.deadline_miss(0);
        l.set_deadline_misses(&[4, 7]);
        assert_eq!(l.deadline_misses(), 11);
    }
}
