//! How a run ended, and its exit code.

use std::process::ExitCode;

use safeswarm_verify::Summary;
use safeswarm_wire::exit;

/// The end of a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    /// Exit 0: finished, nothing violated.
    Clean,
    /// Exit 3: a safety or certificate violation was observed.
    Violated,
    /// Exit 4: finished degraded (an agent died, hung or sent invalid data).
    Degraded,
}

impl Outcome {
    /// The outcome a finished run's summary shows: violated, else degraded
    /// ([`Summary::degraded`]: a neighbour overflow alone is not), else clean.
    #[must_use]
    pub fn of(summary: &Summary) -> Self {
        if summary.violated() {
            Outcome::Violated
        } else if summary.degraded() {
            Outcome::Degraded
        } else {
            Outcome::Clean
        }
    }

    /// The documented exit code.
    #[must_use]
    pub fn code(self) -> u8 {
        match self {
            Outcome::Clean => exit::CLEAN,
            Outcome::Violated => exit::VIOLATED,
            Outcome::Degraded => exit::DEGRADED,
        }
    }
}

impl From<Outcome> for ExitCode {
    fn from(o: Outcome) -> Self {
        ExitCode::from(o.code())
    }
}

#[cfg(test)]
mod tests {
    use safeswarm_verify::{Event, EventKind, Summary};

    use super::Outcome;

    fn with_fault(kind: EventKind) -> Summary {
        let mut s = Summary::empty("swap");
        s.faults.push(Event { tick: 3, t: 0.003, kind, agents: vec![2], detail: "agent 2".into() });
        s
    }

    #[test]
    fn the_outcome_follows_the_summary() {
        assert_eq!(Outcome::of(&Summary::empty("swap")), Outcome::Clean);
        assert_eq!(Outcome::of(&with_fault(EventKind::NeighborOverflow)), Outcome::Clean);
        assert_eq!(Outcome::of(&with_fault(EventKind::AgentHung)), Outcome::Degraded);
        let mut s = with_fault(EventKind::AgentDead);
        s.certificate_violations = 1;
        assert_eq!(Outcome::of(&s), Outcome::Violated);
        assert_eq!([Outcome::Clean, Outcome::Violated, Outcome::Degraded].map(Outcome::code), [0, 3, 4]);
    }
}
