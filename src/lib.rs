//! The command lines of the `agent` and `monitor` programs, shared by their
//! thin binaries and by `world`, which runs its own children with them
//! (`world agent …`, `world monitor …`): a run needs only the `world`
//! executable, wherever cargo put it.

pub mod cli;
