//! docs/extending.md §2's "own the loop" program, as printed there: the
//! to-goal controller of examples/to_goal.rs in a loop of the program's own
//! (dora-style); the library keeps the command line, the signals, the key
//! and the exit code (`main_with_loop`). tests/extending.rs runs it.
//!
//!     cargo build --release --example own_loop
//!     cargo run --release --bin world -- run scenarios/swap.toml \
//!         --agent-bin "${CARGO_TARGET_DIR:-target}/release/examples/own_loop" --monitor

use safeswarm_agent::{AgentEvent, Exit};
use safeswarm_control::Vec3;
use safeswarm_control::nominal::{NominalController, NominalInput};

struct ToGoal {
    goal: Vec3,
}

impl NominalController for ToGoal {
    fn nominal(&self, input: &NominalInput<'_>) -> Vec3 {
        -(input.own.p - self.goal) * 0.8 - input.own.q * 1.2
    }
}

fn main() -> std::process::ExitCode {
    safeswarm_agent::main_with_loop(|node| {
        let (id, safety) = (node.id(), node.safety());
        let controller = ToGoal { goal: Vec3::new(id as f64, 0.0, 0.0) };
        loop {
            match node.recv()? {
                AgentEvent::Sample(s) => {
                    let out = node.system().control_with(id, &s.perception(), safety, |i| controller.nominal(i));
                    node.reply(&s, out)?;
                }
                AgentEvent::Stop => return Ok(Exit::Stopped),
                AgentEvent::Interrupted => return Ok(Exit::Interrupted),
                AgentEvent::WorldGone => return Ok(Exit::WorldGone),
            }
        }
    })
}
