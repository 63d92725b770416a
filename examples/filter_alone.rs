//! docs/extending.md §1's program, as printed there: the safety filter as a
//! plain function, no runtime: the paper's δ (21) and the guarded mode's law
//! for one agent closing on another. tests/extending_guide.rs keeps the
//! guide's text equal to this file; `cargo run --release --example filter_alone`.

use safeswarm_control::filter::{FilterParams, safety_filter};
use safeswarm_control::guard::plain::{GuardedParams, guarded_filter};
use safeswarm_control::{BarrierParams, constraint::Constraint, dynamics::Model};

fn main() -> Result<(), safeswarm_control::system::ControlError> {
    // Each state is [p_x, p_y, p_z, q_x, q_y, q_z] (planar: z = 0); `sensed`
    // holds what the agent senses within R, nothing else.
    let own = [-0.4, 0.0, 0.0, 0.2, 0.0, 0.0]; // closing at 0.2 m/s ...
    let sensed = [[0.4, 0.0, 0.0, -0.2, 0.0, 0.0]]; // ... on an agent 0.8 m away
    let u_hat = [1.0, 0.0, 0.0]; // û pushes on towards it

    let params = FilterParams {
        barrier: BarrierParams::default(),            // R, r, r0, ε, ε1, α, γ, κ
        constraint: Constraint::Disc { radius: 2.0 }, // c_i (4)
        model: Model::DoubleIntegrator,               // f̂_i, ĝ_i (2)
        others: 1,                                    // N + N_o − 1
    };
    let f = safety_filter(&params, &own, &sensed, u_hat);
    // f.u = û + δ (5), f.delta (21), f.barrier B_i (20), f.a (22b), f.b (22a)
    println!("paper's δ:  u = {:?}, δ = {:?}, B = {:.4}", f.u, f.delta, f.barrier);

    let params = GuardedParams {
        barrier: BarrierParams::default(),
        constraint: Constraint::Disc { radius: 2.0 },
        dt: 0.001,        // the tick the command is held for [s]
        brake_accel: 5.0, // a [m/s²], capped by u_max
        u_max: Some(8.0), // the actuator bound [m/s²], if any
        others: 1,        // N + N_o − 1
    };
    let g = guarded_filter(&params, &own, &sensed, &[], u_hat)?;
    // g.u: the command to apply; g.delta = u − û
    println!("guarded:    u = {:?}, δ = {:?}", g.u, g.delta);
    Ok(())
}
