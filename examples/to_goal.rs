//! docs/extending.md §2's agent program, as printed there: each agent heads
//! for the goal (id, 0, 0) with û = −0.8 (p − goal) − 1.2 q, a controller
//! nobody tuned for the swap (goals beyond the disc, paths through each
//! other). Under the guarded mode (docs/design.md §21) it runs safe; under
//! the paper's δ (21) it collides (tests/extending.rs runs both).
//!
//!     cargo build --release --example to_goal
//!     cargo run --release --bin world -- run scenarios/swap.toml --safety guarded \
//!         --agent-bin "${CARGO_TARGET_DIR:-target}/release/examples/to_goal" --monitor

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
    safeswarm_agent::main_with(|_system, id| ToGoal { goal: Vec3::new(id as f64, 0.0, 0.0) })
}
