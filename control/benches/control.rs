//! One agent's control computation (sense list given) vs neighbour count.
//! Prints ns per call; neighbours sit inside r0 so every factor is active.

use std::hint::black_box;
use std::time::Instant;

use safeswarm_control::constraint::Constraint;
use safeswarm_control::dynamics::Model;
use safeswarm_control::nominal::Nominal;
use safeswarm_control::system::LinkMode;
use safeswarm_control::{AgentSpec, AgentState, BarrierParams, Neighbor, Perception, System, Vec3};

fn main() {
    let spec = AgentSpec {
        model: Model::DoubleIntegrator,
        constraint: Constraint::Disc { radius: 10.0 },
        nominal: Nominal::Swap { k1: 1.0, k2: 1.0, target: Vec3::new(1.0, 1.0, 0.0) },
        offset: Vec3::zeros(),
        informed: false,
    };
    println!("control: one agent's u = û + δ (release, this machine)");
    for k in [1usize, 4, 16, 64] {
        let system = System::new(2, BarrierParams::default(), vec![spec; k + 1], 0, vec![], LinkMode::Directed);
        let neighbors: Vec<Neighbor> = (0..k)
            .map(|j| {
                let th = std::f64::consts::TAU * j as f64 / k as f64;
                let d = 0.5 + 0.4 * (j as f64 / k as f64);
                Neighbor {
                    index: (j + 1) as u32,
                    state: AgentState::new(Vec3::new(d * th.cos(), d * th.sin(), 0.0), Vec3::new(0.1, 0.0, 0.0)),
                }
            })
            .collect();
        let own = AgentState::new(Vec3::zeros(), Vec3::new(0.2, -0.1, 0.0));
        let perception = Perception { own, neighbors: &neighbors, leader: None };
        let iters = 2_000_000 / k as u32;
        let mut best = f64::INFINITY;
        for _ in 0..5 {
            let t0 = Instant::now();
            for _ in 0..iters {
                black_box(system.control(0, black_box(&perception), true).ok());
            }
            best = best.min(t0.elapsed().as_secs_f64() * 1e9 / f64::from(iters));
        }
        println!("  {k:>3} neighbours: {best:8.1} ns per control (best of 5)");
    }
}
