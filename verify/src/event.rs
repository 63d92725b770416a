//! What an event of the summary is: a violation the verifier saw in the
//! truth, or a fault the runtime reported. Serialized as the snake-case
//! names the summary JSON has always used (`"collision"`, `"agent_dead"`, …).

use serde::Serialize;

/// The kind of a summary event.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
pub enum EventKind {
    /// d_ij ≤ r between two agents.
    #[serde(rename = "collision")]
    Collision,
    /// d_ij ≤ r between an agent and an obstacle.
    #[serde(rename = "obstacle_collision")]
    ObstacleCollision,
    /// c_i ≤ 0.
    #[serde(rename = "constraint")]
    Constraint,
    /// d_ij ≥ R on a link of E(0).
    #[serde(rename = "link_lost")]
    LinkLost,
    /// d(ln H)/dt + κN ≤ 0, or H ≤ 0 (ln H undefined).
    #[serde(rename = "certificate")]
    Certificate,
    /// Assumption 1's live check (16) failed.
    #[serde(rename = "assumption1")]
    Assumption1,
    /// A control or state beyond the runaway bound stopped the run.
    #[serde(rename = "runaway")]
    Runaway,
    /// More entities within R than fit one sensing sample.
    #[serde(rename = "neighbor_overflow")]
    NeighborOverflow,
    /// An agent's process died.
    #[serde(rename = "agent_dead")]
    AgentDead,
    /// An agent stopped answering in time.
    #[serde(rename = "agent_hung")]
    AgentHung,
    /// An agent sent invalid data (a non-finite command).
    #[serde(rename = "agent_invalid")]
    AgentInvalid,
    /// A dead agent's process was started again.
    #[serde(rename = "agent_restarted")]
    AgentRestarted,
    /// A restarted agent answered and rejoined the run.
    #[serde(rename = "agent_recovered")]
    AgentRecovered,
    /// A monitor saw the world apply an agent's fault fallback (the truth
    /// flags say so, not why).
    #[serde(rename = "agent_fault")]
    AgentFault,
}

impl EventKind {
    /// The name in the summary JSON.
    #[must_use]
    pub const fn as_str(self) -> &'static str {
        match self {
            Self::Collision => "collision",
            Self::ObstacleCollision => "obstacle_collision",
            Self::Constraint => "constraint",
            Self::LinkLost => "link_lost",
            Self::Certificate => "certificate",
            Self::Assumption1 => "assumption1",
            Self::Runaway => "runaway",
            Self::NeighborOverflow => "neighbor_overflow",
            Self::AgentDead => "agent_dead",
            Self::AgentHung => "agent_hung",
            Self::AgentInvalid => "agent_invalid",
            Self::AgentRestarted => "agent_restarted",
            Self::AgentRecovered => "agent_recovered",
            Self::AgentFault => "agent_fault",
        }
    }

    /// A fault of this kind makes an otherwise safe run "degraded" (exit 4).
    /// The one exception is a crowded sensing sample: it is reported, but the
    /// controller still had the nearest neighbours, so it degrades nothing.
    #[must_use]
    pub const fn degrades(self) -> bool {
        match self {
            Self::NeighborOverflow => false,
            Self::AgentDead
            | Self::AgentHung
            | Self::AgentInvalid
            | Self::AgentRestarted
            | Self::AgentRecovered
            | Self::AgentFault => true,
            // Never recorded as faults; a violation is worse than degraded.
            Self::Collision
            | Self::ObstacleCollision
            | Self::Constraint
            | Self::LinkLost
            | Self::Certificate
            | Self::Assumption1
            | Self::Runaway => true,
        }
    }
}

impl std::fmt::Display for EventKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

#[cfg(test)]
mod tests {
    use super::EventKind::{self, *};

    const ALL: [EventKind; 14] = [
        Collision,
        ObstacleCollision,
        Constraint,
        LinkLost,
        Certificate,
        Assumption1,
        Runaway,
        NeighborOverflow,
        AgentDead,
        AgentHung,
        AgentInvalid,
        AgentRestarted,
        AgentRecovered,
        AgentFault,
    ];

    #[test]
    fn serializes_to_its_name() {
        for k in ALL {
            assert_eq!(serde_json::to_string(&k).unwrap(), format!("\"{}\"", k.as_str()));
            assert_eq!(k.to_string(), k.as_str());
        }
        assert_eq!(serde_json::to_string(&Assumption1).unwrap(), "\"assumption1\"");
        assert_eq!(serde_json::to_string(&AgentRestarted).unwrap(), "\"agent_restarted\"");
    }

    #[test]
    fn only_a_neighbor_overflow_degrades_nothing() {
        let mild: Vec<_> = ALL.into_iter().filter(|k| !k.degrades()).collect();
        assert_eq!(mild, vec![NeighborOverflow]);
    }
}
