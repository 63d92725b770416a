//! The agent as a library (docs/runtime.md §1, docs/extending.md): join a
//! run with [`AgentNode::connect`], take events with [`AgentNode::recv`],
//! answer samples with [`AgentNode::reply`]; [`run_with`] is the whole
//! loop over any [`safeswarm_control::nominal::NominalController`], and
//! [`main_with`] the whole program (the `agent` binary is
//! `main_with(|system, id| system.agents[id].nominal)`).
#![forbid(unsafe_code)]

/// `eprintln!` that never panics on a closed or full stderr (see
/// `safeswarm_os::stderr`); it shadows std's in this whole crate.
macro_rules! eprintln {
    ($($arg:tt)*) => {
        safeswarm_os::quiet_eprintln!($($arg)*)
    };
}

/// The estimate of a sample's age and a command's hold (in `safeswarm_control`, which
/// the falsifier shares).
pub use safeswarm_control::age;
pub mod args;
pub mod delay;
pub mod error;
pub mod fault;
mod hooks;
pub mod node;
mod run;
mod screen;
pub mod startup;
mod wake;
mod world_link;

pub use args::AgentArgs;
pub use error::{AgentError, ConnectError, RecvError, ReplyError};
pub use node::{AgentEvent, AgentNode, Sample};
pub use run::{Exit, main_with, main_with_loop, run_with};

impl AgentNode {
    /// Test hooks (the world's `--inject` and `--sensing-log`): commit
    /// `fault`, log every received entity into `log`.
    ///
    /// # Errors
    /// The log cannot be created.
    #[doc(hidden)]
    pub fn with_test_hooks(
        mut self,
        fault: Option<fault::Fault>,
        log: Option<&std::path::Path>,
    ) -> Result<Self, ConnectError> {
        self.hooks = hooks::Hooks::new(fault, log).map_err(ConnectError::Log)?;
        Ok(self)
    }
}
