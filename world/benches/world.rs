//! In-process figures: the swap's wall time (15 000 ticks), the per-tick
//! time of random safe placements at N = 64, 256, 1024, 4096 and 10 000 (sensing,
//! control, verification and integration of every agent) with 1 and 2
//! threads for the per-agent stage, and what an attached monitor spends per
//! truth sample at N = 8, 64, 256. A failed run panics the bench instead of
//! being timed as a fast one.
//!
//!     cargo bench -p safeswarm-world
//!     cargo bench -p safeswarm-world --bench world -- random

use std::path::Path;

use divan::Bencher;
use divan::counter::ItemsCount;

use safeswarm_control::Vec3;
use safeswarm_scenario::Scenario;
use safeswarm_verify::{Frame, Verifier};
use safeswarm_world::inprocess::{RunOptions, run_in_process};
use safeswarm_world::outcome::Outcome;
use safeswarm_world::truth::Truth;

fn main() {
    divan::main();
}

/// A run with `threads` worker threads for the per-agent stage.
const fn options(threads: usize) -> RunOptions {
    RunOptions { safety: true, record: None, progress: false, threads: Some(threads), run_meta: None }
}

/// The N up to which the random placement swaps at k1 = 0.1 (agents).
const K1_REFERENCE_N: f64 = 1024.0;

/// N agents placed at random (seed 7, at least 0.6 m apart: inside r0, so
/// the safety controller is active from the start) in a box of half-side
/// 1.2 √N m, swapping through the origin slowly enough that the 0.5 s run
/// stays safe at every N (k1 = 1, k2 = 1 ran away at N = 256 and 1024):
/// k1 = 0.1 up to N = 1024, then k1 = 0.1 √(1024 / N), so that the
/// farthest agents start no faster than at N = 1024 (at N = 4096 with
/// k1 = 0.1 two agents met at tick 211 under ‖u‖ ≈ 5·10⁵ m/s², a tick too
/// coarse for such controls). In the paper's mode, the mode these figures
/// were first measured in (a scenario without a mode runs guarded). A
/// scenario file holds up to the in-process limit, so every N is a file.
fn random_scenario(n: usize) -> Scenario {
    let extent = (n as f64).sqrt() * 1.2;
    let k1 = 0.1 * (K1_REFERENCE_N / n as f64).sqrt().min(1.0);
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
nominal = {{ kind = "swap", k1 = {k1}, k2 = 0.6 }}
[placement]
kind = "random"
count = {}
seed = 7
extent = {extent}
min_spacing = 0.6
[safety]
mode = "paper"
"#,
        extent * 2.0,
        n
    );
    Scenario::from_toml(Path::new("bench.toml"), &text).unwrap_or_else(|e| panic!("bench scenario: {e}"))
}

/// A whole in-process run with `threads` threads, which must finish clean.
fn run_clean(scenario: &Scenario, threads: usize) {
    match run_in_process(scenario, &options(threads)) {
        Ok(run) if run.outcome == Outcome::Clean => {}
        Ok(run) => panic!("{}: the run ended {:?}: {:?}", scenario.name, run.outcome, run.summary),
        Err(e) => panic!("{}: the run failed: {e:#}", scenario.name),
    }
}

/// The paper's swap (§5.1), 15 000 ticks, in one process.
#[divan::bench(sample_count = 10, sample_size = 1)]
fn in_process_swap(bencher: Bencher) {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../scenarios/swap.toml");
    let swap = Scenario::load(Path::new(path)).unwrap_or_else(|e| panic!("{e}"));
    bencher.counter(ItemsCount::new(swap.ticks() + 1)).bench_local(|| run_clean(&swap, 1));
}

/// A random placement of N agents, whole run, with `THREADS` threads for
/// the per-agent stage (sequential below the parallel threshold); the
/// counter is ticks, so the throughput is ticks/s (per tick = 1 /
/// throughput). The 1- and 2-thread figures of one run are comparable.
#[divan::bench(consts = [1, 2], args = [64, 256, 1024, 4096], sample_count = 10, sample_size = 1)]
fn random_placement_run<const THREADS: usize>(bencher: Bencher, n: usize) {
    let sc = random_scenario(n);
    bencher.counter(ItemsCount::new(sc.ticks() + 1)).bench_local(|| run_clean(&sc, THREADS));
}

/// [`random_placement_run`] at N = 10 000, three samples (a sample is
/// 501 ticks of about 10 ms).
#[divan::bench(consts = [1, 2], args = [10_000], sample_count = 3, sample_size = 1)]
fn random_placement_run_large<const THREADS: usize>(bencher: Bencher, n: usize) {
    random_placement_run::<THREADS>(bencher, n);
}

/// What an attached monitor does per truth sample: the verifier with the
/// agents' terms recomputed from truth (outputs: None), then a step.
#[divan::bench(args = [8, 64, 256])]
fn monitor_per_truth_sample(bencher: Bencher, n: usize) {
    let sc = random_scenario(n);
    let mut truth = Truth::new(&sc);
    let zeros = vec![Vec3::zeros(); n];
    let mut verifier = Verifier::new(&sc);
    let mut tick = 0;
    bencher.bench_local(|| {
        let frame = Frame {
            tick,
            t: truth.time(&sc),
            agents: truth.agents(),
            obstacles: truth.obstacles(),
            leader: truth.leader,
            controls: &zeros,
            nominal: &zeros,
            outputs: None,
            grid: None,
        };
        divan::black_box(verifier.observe(&frame));
        truth.step(&sc, &zeros);
        tick += 1;
    });
}
