//! A user's own agent program: a swirling potential field to a goal,
//!
//!     û = −k_p (p − p*) − k_d q + k_s J (p − p*)      (J: +90° about z)
//!
//! (the swirl sends agents that meet head-on around each other like a
//! roundabout), made safe by the paper's δ (21): u = û + δ (5). The goal
//! p* is the agent's swap target in the scenario. Run it as every agent:
//!
//!     cargo build --release --example custom_agent
//!     cargo run --release --bin world -- run scenarios/swap.toml \
//!         --agent-bin "${CARGO_TARGET_DIR:-target}/release/examples/custom_agent" --monitor
//!
//! The controller reads only its `NominalInput` (own state, what it senses
//! within R, the leader if informed, the time): the library has no path to
//! anything else (docs/extending.md).

use std::process::ExitCode;

use safeswarm_control::Vec3;
use safeswarm_control::nominal::{Nominal, NominalController, NominalInput};

/// Attraction gain k_p [1/s²].
pub const KP: f64 = 0.8;
/// Damping k_d [1/s].
pub const KD: f64 = 1.2;
/// Swirl gain k_s [1/s²].
pub const KS: f64 = 0.4;

/// The swirling potential field to `goal`.
struct Swirl {
    goal: Vec3,
}

impl NominalController for Swirl {
    fn nominal(&self, input: &NominalInput<'_>) -> Vec3 {
        let e = input.own.p - self.goal;
        let swirl = Vec3::new(-e.y, e.x, 0.0);
        -e * KP - input.own.q * KD + swirl * KS
    }
}

fn main() -> ExitCode {
    safeswarm_agent::main_with(|system, id| {
        let goal = match system.agents[id].nominal {
            Nominal::Swap { target, .. } => target,
            // Without a swap target: hold the origin.
            _ => Vec3::zeros(),
        };
        Swirl { goal }
    })
}
