//! In-process figures: the swap's wall time (15 000 ticks) and the per-tick
//! time of random safe placements at N = 64, 256, 1024 (sensing, control,
//! verification and integration of every agent).

use std::path::Path;
use std::time::Instant;

use safeswarm_control::Vec3;
use safeswarm_interfaces::Scenario;
use safeswarm_verify::{Frame, Verifier};
use safeswarm_world::inprocess::{RunOptions, run_in_process};
use safeswarm_world::truth::Truth;

fn random_scenario(n: usize) -> Scenario {
    let extent = (n as f64).sqrt() * 1.2;
    let text = format!(
        r#"
dim = 2
[simulation]
duration = 0.5
[barrier]
R = 2.0
r = 0.3
r0 = 1.0
eps = 1.0
eps1 = 1.0
alpha = 1.0
gamma = 0.1
kappa = 8.0
[defaults]
dynamics = {{ model = "double_integrator" }}
constraint = {{ kind = "disc", radius = {} }}
nominal = {{ kind = "swap", k1 = 1.0, k2 = 1.0 }}
[placement]
kind = "random"
count = {n}
seed = 7
extent = {extent}
"#,
        extent * 2.0
    );
    match Scenario::from_toml(Path::new("bench.toml"), &text) {
        Ok(s) => s,
        Err(e) => panic!("bench scenario: {e}"),
    }
}

fn main() {
    let options = RunOptions { safety: true, record: None, progress: false };
    let swap = match Scenario::load(Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../scenarios/swap.toml"))) {
        Ok(s) => s,
        Err(e) => panic!("{e}"),
    };
    let mut best = f64::INFINITY;
    for _ in 0..3 {
        let t0 = Instant::now();
        let _ = run_in_process(&swap, &options);
        best = best.min(t0.elapsed().as_secs_f64());
    }
    println!("in-process swap: 15 000 ticks in {:.3} s ({:.0} ticks/s, best of 3)", best, 15_000.0 / best);
    for n in [64usize, 256, 1024] {
        let sc = random_scenario(n);
        let ticks = sc.ticks() as f64 + 1.0;
        let t0 = Instant::now();
        let _ = run_in_process(&sc, &options);
        let per = t0.elapsed().as_secs_f64() / ticks;
        println!(
            "random placement N = {n:>4}: {:8.1} µs per tick ({:.2} µs per agent)",
            per * 1e6,
            per * 1e6 / n as f64
        );
    }
    // What an attached monitor does per truth sample: the verifier with the
    // agents' terms recomputed from truth (outputs: None).
    for n in [8usize, 64, 256] {
        let sc = random_scenario(n);
        let mut truth = Truth::new(&sc);
        let zeros = vec![Vec3::zeros(); n];
        let mut verifier = Verifier::new(&sc);
        let reps = 200u64;
        let t0 = Instant::now();
        for k in 0..reps {
            let frame = Frame {
                tick: k,
                t: truth.time(&sc),
                agents: truth.agents(),
                obstacles: truth.obstacles(),
                leader: truth.leader,
                controls: &zeros,
                nominal: &zeros,
                outputs: None,
            };
            let _ = verifier.observe(&frame);
            truth.step(&sc, &zeros);
        }
        let per = t0.elapsed().as_secs_f64() / reps as f64;
        println!("monitor per truth sample N = {n:>4}: {:8.1} µs", per * 1e6);
    }
}
