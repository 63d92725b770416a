//! Fixed capacities (docs/runtime.md). A scenario beyond them is rejected
//! before anything runs.
//!
//! Two agent limits: the wire's, [`MAX_AGENTS`], binds only a run whose
//! agents talk over iceoryx2 (one process per agent, a monitor attached, a
//! bridge); a run in one process has no wire and is bounded by memory,
//! [`MAX_AGENTS_IN_PROCESS`], which every scenario file and `--agents` is
//! checked against on load.

/// Most agents of a run over the wire (multi-process `world run` and
/// `world stress`, an attached monitor, the bridge): the capacity of the
/// truth and command services (default 1024).
pub const MAX_AGENTS: usize = 1024;
/// Most agents of any scenario, the in-process run's limit (default
/// 1 000 000): a run keeps about 1.3 kB per agent (states, grids, controls,
/// the verifier's rows; docs/performance.md §1), so a million agents take
/// about 1.3 GB, and a typo such as `count = 1e9` is refused on load
/// instead of exhausting memory.
pub const MAX_AGENTS_IN_PROCESS: usize = 1_000_000;
/// Most obstacles in one run.
pub const MAX_OBSTACLES: usize = 64;
/// Most agents and obstacles one agent can be told about in one sensing
/// sample; beyond it the farthest are dropped and the drop is reported.
pub const MAX_NEIGHBORS: usize = 64;
/// Most preserved links E(0).
pub const MAX_LINKS: usize = 4096;
/// Capacity of the scenario path in the run's static data (`RunInfo` of
/// the wire messages) [bytes]: a longer scenario path is refused on load.
pub const PATH_CAPACITY: usize = 1024;

/// A run over the wire with more agents than it carries.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "{field} = {count}: a run over the wire (one process per agent) carries at most {MAX_AGENTS} agents; \
     `--in-process` has no wire and runs up to {MAX_AGENTS_IN_PROCESS}"
)]
pub struct WireCapacityError {
    /// Where the count came from (`--agents`, `placement.count`, `agents`).
    pub field: String,
    /// The scenario's agent count.
    pub count: usize,
}

/// Checks that `count` agents (given by `field`) fit a run over the wire.
///
/// # Errors
/// `count` is above [`MAX_AGENTS`].
pub fn over_the_wire(field: &str, count: usize) -> Result<(), WireCapacityError> {
    if count <= MAX_AGENTS { Ok(()) } else { Err(WireCapacityError { field: field.into(), count }) }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_wire_takes_its_capacity_and_refuses_one_more_naming_the_field() {
        assert_eq!(over_the_wire("--agents", MAX_AGENTS), Ok(()));
        let e = over_the_wire("placement.count", MAX_AGENTS + 1).map_err(|e| e.to_string());
        let want = "placement.count = 1025: a run over the wire (one process per agent) carries at most 1024 \
                    agents; `--in-process` has no wire and runs up to 1000000";
        assert_eq!(e, Err(want.to_string()));
    }
}
