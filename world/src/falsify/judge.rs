//! One run judged (docs/falsify.md §4): unsafe when the verifier saw any
//! safety violation (a collision with an agent or an obstacle, a
//! constraint breach, a lost link) or a runaway; and, for the runs that
//! still pursue the scenario's goals, whether they were reached, when,
//! and who stalled. Everything is read from the verifier's [`Summary`]
//! except who is still at rest at the end (the source's note).

use safeswarm_verify::stall::GOAL_TOLERANCE;
use safeswarm_verify::{Event, EventKind, Summary};
use serde::Serialize;

/// The first safety violation of a run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FirstViolation {
    /// Its kind ("collision", "obstacle_collision", "constraint",
    /// "link_lost", "runaway").
    pub kind: String,
    /// Its tick.
    pub tick: u64,
    /// Its time [s].
    pub t: f64,
    /// The agents (and obstacles, numbered after the agents) involved.
    pub agents: Vec<usize>,
    /// The verifier's detail.
    pub detail: String,
}

impl std::fmt::Display for FirstViolation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} {:?} at t = {:.3} s (tick {}): {}", self.kind, self.agents, self.t, self.tick, self.detail)
    }
}

/// What one run showed.
#[derive(Debug, Clone, PartialEq)]
pub struct Verdict {
    /// An agent–agent or agent–obstacle distance reached r.
    pub collision: bool,
    /// An individual constraint c_i reached 0.
    pub constraint: bool,
    /// A preserved link reached R.
    pub link_lost: bool,
    /// A control or state ran away.
    pub runaway: bool,
    /// Safety violations were counted but none of the listed events
    /// (the summary keeps the first 200 events) says which.
    pub unlisted: bool,
    /// The first safety violation.
    pub first: Option<FirstViolation>,
    /// The least distance to an agent or obstacle over r.
    pub min_distance_over_r: Option<f64>,
    /// Every agent within [`GOAL_TOLERANCE`] of its goal at the end.
    pub goals_reached: bool,
    /// The first time every agent was within [`GOAL_TOLERANCE`] of its goal [s].
    pub time_to_goals: Option<f64>,
    /// Agents the verifier saw stalled and that are still at rest, off
    /// their goal, at the end.
    pub stalls: usize,
}

impl Verdict {
    /// The verdict of a run's summary; `r` [m]; `at_rest` the agents at
    /// rest for the run's last second and off their goal.
    #[must_use]
    pub fn of(summary: &Summary, r: f64, at_rest: &[usize]) -> Self {
        let has = |kinds: &[EventKind]| summary.violations.iter().any(|e| kinds.contains(&e.kind));
        let collision = has(&[EventKind::Collision, EventKind::ObstacleCollision]);
        let constraint = has(&[EventKind::Constraint]);
        let link_lost = has(&[EventKind::LinkLost]);
        let min_d = [summary.min_agent_distance, summary.min_obstacle_distance].into_iter().flatten().reduce(f64::min);
        Verdict {
            collision,
            constraint,
            link_lost,
            runaway: summary.runaway.is_some(),
            unlisted: summary.safety_violations > 0 && !(collision || constraint || link_lost),
            first: summary.violations.iter().find(|e| is_safety(e.kind)).map(first_of),
            min_distance_over_r: min_d.map(|d| d / r),
            goals_reached: summary.max_goal_error.is_some_and(|e| e <= GOAL_TOLERANCE),
            time_to_goals: summary.beyond.time_to_goals,
            stalls: summary.beyond.stalled_agents.iter().filter(|s| at_rest.contains(&s.agent)).count(),
        }
    }

    /// Any safety violation or a runaway.
    #[must_use]
    pub fn is_unsafe(&self) -> bool {
        self.collision || self.constraint || self.link_lost || self.runaway || self.unlisted
    }
}

/// The kinds that make a run unsafe.
fn is_safety(kind: EventKind) -> bool {
    matches!(
        kind,
        EventKind::Collision
            | EventKind::ObstacleCollision
            | EventKind::Constraint
            | EventKind::LinkLost
            | EventKind::Runaway
    )
}

fn first_of(e: &Event) -> FirstViolation {
    FirstViolation {
        kind: e.kind.as_str().into(),
        tick: e.tick,
        t: e.t,
        agents: e.agents.clone(),
        detail: e.detail.clone(),
    }
}

#[cfg(test)]
mod tests {
    use safeswarm_verify::stall::StalledAgent;

    use super::*;

    fn event(kind: EventKind, tick: u64) -> Event {
        Event { tick, t: tick as f64 / 1000.0, kind, agents: vec![0, 1], detail: "d = 0.29 (r = 0.3)".into() }
    }

    #[test]
    fn a_certificate_failure_alone_is_not_unsafe_and_the_first_safety_event_is_kept() {
        let mut s = Summary::empty("t");
        s.certificate_violations = 3;
        s.violations.push(event(EventKind::Certificate, 5));
        s.min_agent_distance = Some(0.6);
        s.max_goal_error = Some(0.05);
        let v = Verdict::of(&s, 0.3, &[]);
        assert!(!v.is_unsafe() && v.goals_reached && v.first.is_none());
        assert_eq!(v.min_distance_over_r, Some(2.0));
        s.safety_violations = 1;
        s.violations.push(event(EventKind::Collision, 9));
        s.beyond.stalled_agents.push(StalledAgent { agent: 1, from_tick: 3, distance_to_goal: 1.0 });
        let v = Verdict::of(&s, 0.3, &[1]);
        assert!(v.is_unsafe() && v.collision && !v.constraint);
        assert_eq!(v.first.map(|f| (f.kind, f.tick)), Some(("collision".into(), 9)));
        assert_eq!(v.stalls, 1);
    }

    #[test]
    fn violations_beyond_the_listed_events_still_count() {
        let mut s = Summary::empty("t");
        s.safety_violations = 4;
        assert!(Verdict::of(&s, 0.3, &[]).unlisted);
    }
}
