//! One agent's control computation u = û + δ (sense list given) against
//! its neighbour count; neighbours sit inside r0 so every factor is active.
//! A failed control panics the bench instead of timing a fast error.
//!
//!     cargo bench -p safeswarm-control

use divan::Bencher;
use divan::black_box;

use safeswarm_control::constraint::Constraint;
use safeswarm_control::dynamics::Model;
use safeswarm_control::nominal::Nominal;
use safeswarm_control::system::LinkMode;
use safeswarm_control::{AgentSpec, AgentState, BarrierParams, Neighbor, Perception, System, Vec3};

fn main() {
    divan::main();
}

/// Agent 0 at the origin and `k` neighbours on a spiral between 0.5 and 0.9 m.
fn setting(k: usize) -> (System, Vec<Neighbor>) {
    let spec = AgentSpec {
        model: Model::DoubleIntegrator,
        constraint: Constraint::Disc { radius: 10.0 },
        nominal: Nominal::Swap { k1: 1.0, k2: 1.0, target: Vec3::new(1.0, 1.0, 0.0) },
        offset: Vec3::zeros(),
        informed: false,
    };
    let system = System::new(2, BarrierParams::default(), vec![spec; k + 1], 0, vec![], LinkMode::Directed);
    let neighbors = (0..k)
        .map(|j| {
            let th = std::f64::consts::TAU * j as f64 / k as f64;
            let d = 0.5 + 0.4 * (j as f64 / k as f64);
            Neighbor {
                index: (j + 1) as u32,
                state: AgentState::new(Vec3::new(d * th.cos(), d * th.sin(), 0.0), Vec3::new(0.1, 0.0, 0.0)),
            }
        })
        .collect();
    (system, neighbors)
}

/// One call of `System::control` for agent 0 with `k` neighbours.
#[divan::bench(args = [1, 4, 16, 64])]
fn control(bencher: Bencher, k: usize) {
    let (system, neighbors) = setting(k);
    let own = AgentState::new(Vec3::zeros(), Vec3::new(0.2, -0.1, 0.0));
    let perception = Perception { own, neighbors: &neighbors, leader: None, t: 0.0 };
    bencher.bench_local(|| match system.control(0, black_box(&perception), true) {
        Ok(out) => out,
        Err(e) => panic!("control with {k} neighbours failed: {e}"),
    });
}
