//! A user's own robot model under its own `kind`, with no change to
//! safeswarm: "fading_thrust",
//!
//!     f̂(p, q) = −c q                                  (linear friction, c [1/s])
//!     ĝ(p, q) = g0 (I − β q qᵀ / (1 + ‖q‖²))           (thrust along q fades with speed)
//!
//! C¹ as (2) requires, and ĝ is positive definite for 0 ≤ β < 1 (its
//! eigenvalue along q is g0 (1 − β‖q‖²/(1 + ‖q‖²)) ≥ g0 (1 − β)). This
//! binary registers the kind and then *is* the world: the world starts its
//! agents and monitors as its own executable, so they know the kind too.
//!
//!     cargo run --release --example custom_model -- run examples/custom_model.toml --monitor
//!     cargo run --release --example custom_model -- run examples/custom_model.toml --in-process

use std::process::ExitCode;

use safeswarm_scenario::registry::Registry;

mod fading_thrust;

fn main() -> ExitCode {
    Registry::new().model("fading_thrust", fading_thrust::make).install();
    safeswarm::world::main()
}
