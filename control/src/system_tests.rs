//! Identities of §3–§4 at random states: Lemma 1 (24)/(26), exact zeros in
//! the interior, smooth link changes at d = R, and the factorisation (34).

use super::*;
use crate::certificate::{CertificateScratch, certificate};
use crate::dynamics::{Dynamics, QuadraticDrag};
use crate::integrate::derivative;
use crate::neighbors::Grid;
use crate::perception::sense;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Relative tolerance of identities checked by central differences.
const FD_TOL: f64 = 1e-6;

fn spec(model: Model, constraint: Constraint) -> AgentSpec {
    AgentSpec {
        model,
        constraint,
        nominal: Nominal::Swap { k1: 1.0, k2: 1.0, target: Vec3::new(0.5, -0.3, 0.0) },
        offset: Vec3::zeros(),
        informed: false,
    }
}

fn test_system(dim: usize, links: Vec<(usize, usize)>, mode: LinkMode) -> System {
    let drag = Model::QuadraticDrag(QuadraticDrag::default());
    let disc = Constraint::Disc { radius: 2.0 };
    let wall = Constraint::HalfPlane { normal: Vec3::new(0.0, 1.0, 0.0), offset: 1.8 };
    let agents = vec![
        spec(Model::DoubleIntegrator, disc),
        spec(drag, disc),
        spec(drag, wall),
        spec(Model::DoubleIntegrator, wall),
    ];
    let params = BarrierParams { r1: 1.0, alpha: 1.2, eps1: 0.9, ..BarrierParams::default() };
    System::new(dim, params, agents, 1, links, mode)
}

fn random_vec(rng: &mut ChaCha8Rng, dim: usize, s: f64) -> Vec3 {
    let mut v = Vec3::zeros();
    for k in 0..dim {
        v[k] = rng.random_range(-s..s);
    }
    v
}

/// Random states (agents then the obstacle) with every factor of every B_i
/// positive and some factor in the boundary set.
fn random_safe_states(system: &System, rng: &mut ChaCha8Rng) -> Vec<AgentState> {
    let n = system.n_agents();
    loop {
        let mut states: Vec<AgentState> = (0..n)
            .map(|_| AgentState::new(random_vec(rng, system.dim, 1.2), random_vec(rng, system.dim, 0.6)))
            .collect();
        states.push(AgentState::new(random_vec(rng, system.dim, 0.8), Vec3::zeros()));
        let mut ok = true;
        let mut boundary = false;
        for i in 0..n {
            let nbs = neighbors_of(system, i, &states);
            let (b, lost) = system.local_barrier(i, &states[i], &nbs);
            ok &= !b.outside && lost == 0;
            boundary |= b.in_boundary;
        }
        if ok && boundary {
            return states;
        }
    }
}

fn neighbors_of(system: &System, i: usize, states: &[AgentState]) -> Vec<Neighbor> {
    let mut grid = Grid::new(system.params.sensing_range, system.dim == 2);
    grid.rebuild(states.iter().map(|s| s.p));
    let mut out = Vec::new();
    sense(&system.params, i, states, &grid, 64, &mut out);
    out
}

#[test]
fn lemma_1_identity_holds_at_random_states() {
    // Ḃ_i = −κ B_i + √(a_i² + γ‖b_i‖⁴)   (26), Ḃ_i along agent i's closed loop.
    for dim in [2, 3] {
        let system = test_system(dim, vec![(0, 1)], LinkMode::Directed);
        let mut rng = ChaCha8Rng::seed_from_u64(11 + dim as u64);
        let mut checked = 0;
        while checked < 300 {
            let states = random_safe_states(&system, &mut rng);
            for i in 0..system.n_agents() {
                let nbs = neighbors_of(&system, i, &states);
                let perception = Perception { own: states[i], neighbors: &nbs, leader: None, t: 0.0 };
                let out = system.control(i, &perception, true).expect("finite control");
                if out.b == Vec3::zeros() {
                    continue;
                }
                let xdot = derivative(&system.agents[i].model, &states[i], &out.u);
                let h = 1e-6;
                let shifted = |s: f64| AgentState::new(states[i].p + xdot.p * s, states[i].q + xdot.q * s);
                let b_plus = system.local_barrier(i, &shifted(h), &nbs).0.value;
                let b_minus = system.local_barrier(i, &shifted(-h), &nbs).0.value;
                let fd = (b_plus - b_minus) / (2.0 * h);
                let p = &system.params;
                let lemma = -p.kappa * out.barrier + (out.a * out.a + p.gamma * out.b.norm_squared().powi(2)).sqrt();
                assert!(
                    (fd - lemma).abs() <= FD_TOL * (1.0 + fd.abs().max(lemma.abs())),
                    "dim {dim} agent {i}: Ḃ {fd} vs {lemma}"
                );
                assert!(fd > -p.kappa * out.barrier, "(24) fails");
                checked += 1;
            }
        }
    }
}

#[test]
fn delta_is_exactly_zero_in_the_internal_set() {
    let system = test_system(2, vec![], LinkMode::Directed);
    // Agents far apart and deep inside their constraints.
    let own = AgentState::new(Vec3::new(0.0, 0.0, 0.0), Vec3::new(0.1, 0.0, 0.0));
    let nbs = [Neighbor { index: 1, state: AgentState::new(Vec3::new(1.5, 0.0, 0.0), Vec3::new(-0.2, 0.0, 0.0)) }];
    let out = system.control(0, &Perception { own, neighbors: &nbs, leader: None, t: 0.0 }, true).expect("finite");
    assert_eq!(out.b, Vec3::zeros());
    assert_eq!(out.delta, Vec3::zeros());
    assert_eq!(out.u, out.u_nominal);
    assert!(!out.in_boundary);
}

#[test]
fn a_link_entering_at_the_sensing_range_leaves_b_unchanged() {
    let system = test_system(2, vec![], LinkMode::Directed);
    let own = AgentState::new(Vec3::new(0.0, 0.2, 0.0), Vec3::new(0.3, 0.1, 0.0));
    let near = Neighbor { index: 1, state: AgentState::new(Vec3::new(0.5, 0.2, 0.0), Vec3::zeros()) };
    let at_range = Neighbor {
        index: 2,
        state: AgentState::new(own.p + Vec3::new(system.params.sensing_range * (1.0 - 1e-12), 0.0, 0.0), Vec3::zeros()),
    };
    let (without, _) = system.local_barrier(0, &own, &[near]);
    let (with, _) = system.local_barrier(0, &own, &[near, at_range]);
    assert_eq!(without, LocalBarrier { ..with });
}

#[test]
fn certificate_rate_factors_as_34_when_symmetric() {
    // With symmetric factors only (undirected links, a static obstacle),
    // d(ln H)/dt = Σ_k (∂B_k/∂x_k · ẋ_k) / B_k.
    for dim in [2, 3] {
        let system = test_system(dim, vec![(0, 1), (2, 3)], LinkMode::Undirected);
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let mut scratch = CertificateScratch::new(&system);
        for _ in 0..200 {
            let states = random_safe_states(&system, &mut rng);
            let n = system.n_agents();
            let mut acc = Vec::new();
            let mut sum34 = 0.0;
            for k in 0..n {
                let u = random_vec(&mut rng, dim, 2.0);
                let a = system.agents[k].model.acceleration(&states[k].p, &states[k].q, &u);
                let nbs = neighbors_of(&system, k, &states);
                let (b, _) = system.local_barrier(k, &states[k], &nbs);
                sum34 += b.rate(&states[k].q, &a) / b.value;
                acc.push(a);
            }
            acc.push(Vec3::zeros());
            let cert = certificate(&system, &states, &acc, &mut scratch);
            let rate = cert.rate.expect("inside the safe set");
            assert!((rate - sum34).abs() <= 1e-9 * (1.0 + rate.abs()), "{rate} vs {sum34}");
        }
    }
}

#[test]
fn certificate_rate_matches_a_finite_difference_of_ln_h() {
    let system = test_system(2, vec![(0, 1)], LinkMode::Directed);
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let mut scratch = CertificateScratch::new(&system);
    for _ in 0..100 {
        let states = random_safe_states(&system, &mut rng);
        let mut acc: Vec<Vec3> = (0..system.n_agents()).map(|_| random_vec(&mut rng, 2, 1.0)).collect();
        acc.push(Vec3::zeros());
        let along = |s: f64| -> Vec<AgentState> {
            states
                .iter()
                .zip(&acc)
                .map(|(x, a)| AgentState::new(x.p + x.q * s + a * (s * s / 2.0), x.q + a * s))
                .collect()
        };
        let h = 1e-6;
        let lp = certificate(&system, &along(h), &acc, &mut scratch).ln_h.expect("safe");
        let lm = certificate(&system, &along(-h), &acc, &mut scratch).ln_h.expect("safe");
        let rate = certificate(&system, &states, &acc, &mut scratch).rate.expect("safe");
        let fd = (lp - lm) / (2.0 * h);
        assert!((fd - rate).abs() <= 1e-5 * (1.0 + rate.abs()), "{fd} vs {rate}");
    }
}

#[test]
fn local_barrier_gradient_matches_finite_differences() {
    for dim in [2, 3] {
        let system = test_system(dim, vec![(0, 1), (2, 3)], LinkMode::Directed);
        let mut rng = ChaCha8Rng::seed_from_u64(21 + dim as u64);
        for _ in 0..100 {
            let states = random_safe_states(&system, &mut rng);
            for i in 0..system.n_agents() {
                let nbs = neighbors_of(&system, i, &states);
                let (b, _) = system.local_barrier(i, &states[i], &nbs);
                let h = 1e-6;
                for k in 0..dim {
                    let mut d = Vec3::zeros();
                    d[k] = h;
                    let at = |dp: Vec3, dq: Vec3| {
                        system.local_barrier(i, &AgentState::new(states[i].p + dp, states[i].q + dq), &nbs).0.value
                    };
                    let fdp = (at(d, Vec3::zeros()) - at(-d, Vec3::zeros())) / (2.0 * h);
                    let fdq = (at(Vec3::zeros(), d) - at(Vec3::zeros(), -d)) / (2.0 * h);
                    let tol = |a: f64, g: f64| FD_TOL * (1.0 + a.abs().max(g.abs()));
                    assert!((fdp - b.d_dp[k]).abs() <= tol(fdp, b.d_dp[k]), "∂B/∂p[{k}] {fdp} vs {}", b.d_dp[k]);
                    assert!((fdq - b.d_dq[k]).abs() <= tol(fdq, b.d_dq[k]), "∂B/∂q[{k}] {fdq} vs {}", b.d_dq[k]);
                }
            }
        }
    }
}
