//! Fixed capacities of the wire messages (docs/runtime.md). A scenario beyond them is
//! rejected before anything runs.

/// Most agents in one run.
pub const MAX_AGENTS: usize = 1024;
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
