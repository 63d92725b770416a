//! Today's agent loop over the library: sense → û from a
//! [`NominalController`] → u = û + δ (5), (21) → command, until the world
//! stops the run; and [`main_with`], the whole agent program (command
//! line, key, real-time request, exit code) around it.

use std::process::ExitCode;

use clap::Parser as _;
use safeswarm_control::System;
use safeswarm_control::nominal::NominalController;
use safeswarm_wire::RunName;
use safeswarm_wire::auth::{KEY_TIMEOUT, Key, KeyError};

use crate::args::AgentArgs;
use crate::error::{AgentError, ConnectError, EXIT_RUNTIME, HasExitCode};
use crate::node::{AgentEvent, AgentNode};

/// Why the agent stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Exit {
    /// The world ended the run.
    Stopped,
    /// SIGINT, SIGTERM or SIGHUP.
    Interrupted,
    /// The world's process is gone.
    WorldGone,
}

/// Answers every sample with u = û + δ, û from `controller` (δ ≡ 0 when the
/// run has `--no-safety`), until the run ends.
///
/// # Errors
/// iceoryx2 fails.
pub fn run_with<C: NominalController + ?Sized>(node: &mut AgentNode, controller: &C) -> Result<Exit, AgentError> {
    let (id, safety) = (node.id(), node.safety());
    loop {
        match node.recv()? {
            AgentEvent::Sample(s) => {
                let outcome = node.system().control_with(id, &s.perception(), safety, |i| controller.nominal(i));
                node.reply(&s, outcome)?;
                node.recycle(s);
            }
            AgentEvent::Stop => return Ok(Exit::Stopped),
            AgentEvent::Interrupted => return Ok(Exit::Interrupted),
            AgentEvent::WorldGone => return Ok(Exit::WorldGone),
        }
    }
}

/// A whole agent program: parses the agents' command line ([`AgentArgs`]),
/// reads the key on stdin, joins the run, builds the nominal controller
/// with `make(system, id)` and runs [`run_with`]. Exit 0 when the world
/// stops it or on SIGINT, SIGTERM or SIGHUP; 1 when the world died, no
/// world runs the run, or a runtime failure; 2 on a bad command line, when
/// not started by a world (no credentials), or on an unusable run directory.
#[must_use]
pub fn main_with<C: NominalController, F: FnOnce(&System, usize) -> C>(make: F) -> ExitCode {
    main_with_loop(|node| {
        let controller = make(node.system(), node.id());
        run_with(node, &controller)
    })
}

/// [`main_with`] around a loop of the program's own (docs/extending.md §2,
/// "own the loop"): the command line, the signal handlers, the key, joining
/// and leaving the run and the exit code are the library's; `body` receives
/// the joined node and returns why it stopped. Same exit codes as [`main_with`].
#[must_use]
pub fn main_with_loop<F: FnOnce(&mut AgentNode) -> Result<Exit, AgentError>>(body: F) -> ExitCode {
    let args = AgentArgs::parse();
    let id = args.id;
    if let Err(e) = safeswarm_os::signals::install() {
        eprintln!("agent {id}: error: installing the signal handlers: {e}");
        return ExitCode::from(EXIT_RUNTIME);
    }
    let result = join(&args).and_then(|mut node| body(&mut node));
    if let Ok(name) = RunName::new(&args.run_name) {
        // Whatever happened: a world that is gone left its files to the last one out.
        let _ = safeswarm_wire::naming::leave(&name);
    }
    match result {
        Ok(Exit::Stopped | Exit::Interrupted) => ExitCode::SUCCESS,
        Ok(Exit::WorldGone) => {
            eprintln!("agent {id}: the world of run {} is gone; exiting", args.run_name);
            ExitCode::from(EXIT_RUNTIME)
        }
        Err(e) => {
            eprintln!("agent {id}: error: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}

/// The key, the real-time request, the node and its test hooks.
fn join(args: &AgentArgs) -> Result<AgentNode, AgentError> {
    let run = RunName::new(&args.run_name).map_err(ConnectError::from)?;
    let key = if args.key_from_stdin { Key::from_stdin(KEY_TIMEOUT) } else { Err(KeyError::Missing) };
    let key = key.map_err(ConnectError::from)?;
    // Real time once connected: hundreds of agents starting at FIFO
    // priority on two CPUs run their start-ups one after another (FIFO
    // does not share a CPU), and the last waited past its time-out for the
    // static data (docs/runtime.md §24).
    let node = AgentNode::connect_with_key(&run, args.id, key)?;
    if args.rt {
        let g = safeswarm_os::rt::request(safeswarm_os::rt::AGENT_PRIORITY, &args.rt_cpus);
        for r in &g.refused {
            eprintln!("agent {}: warning: real time: {r}", args.id);
        }
    } else {
        // Without real time too, as the world: lockstep N = 256 ran
        // faster in every pair measured (docs/runtime.md §25). A refusal costs only speed
        // and is said under `--rt` alone.
        let _ = safeswarm_os::huge_text::map_code_on_huge_pages();
    }
    Ok(node.with_test_hooks(args.inject, args.sensing_log.as_deref())?)
}
