//! Assumption 1 (16): where agent i is in the boundary set and
//! L_g B_i = 0, the drift alone must satisfy L_f B_i > −κ B_i.
//!
//! Two tools (docs/design.md §10): a **live check** of each agent's terms every tick,
//! and an **offline estimator** of the smallest κ for which (16) holds over a
//! stated region, with the worst state found as witness.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::math::{AgentState, Vec3};
use crate::perception::Neighbor;
use crate::safety::safety_terms;
use crate::system::{ControlOutput, System};

/// ‖b_i‖ ≤ `B_TOLERANCE` · B_i counts as "L_g B_i = 0" in the live check
/// (dimensionless; b has the units of B per unit of control).
pub const B_TOLERANCE: f64 = 1e-3;

/// The live verdict for one agent at one tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LiveCheck {
    /// Not in the boundary set, or ‖b‖ above the tolerance: (16) not required.
    NotRequired,
    /// Required and satisfied.
    Holds,
    /// Required and violated: κ would have to exceed `required_kappa`.
    Violated {
        /// −L_f B / B.
        required_kappa: f64,
    },
}

/// The per-tick check of (16) from an agent's control terms.
#[must_use]
pub fn live_check(out: &ControlOutput, kappa: f64) -> LiveCheck {
    if !out.in_boundary || out.outside || out.b.norm() > B_TOLERANCE * out.barrier.abs() {
        return LiveCheck::NotRequired;
    }
    if out.lf_b > -kappa * out.barrier {
        LiveCheck::Holds
    } else {
        LiveCheck::Violated { required_kappa: -out.lf_b / out.barrier }
    }
}

/// Which neighbour the offline region contains besides the agent's own constraint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RegionNeighbor {
    /// Only the individual constraint c_i.
    None,
    /// One other agent anywhere within R, at speed ≤ the bound.
    Agent,
    /// One static obstacle at this position.
    Obstacle(Vec3),
}

/// The region over which (16) is checked offline.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Region {
    /// Speed bound V [m/s]: ‖q_i‖ ≤ V and ‖q_j‖ ≤ V.
    pub speed_bound: f64,
    /// The neighbour kind.
    pub neighbor: RegionNeighbor,
    /// Position bound [m]: the agent's position stays in the ball ‖p_i‖ ≤
    /// `extent` (drawn there, and the hill climb may not leave it).
    pub extent: f64,
}

/// Search effort of the estimator.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SearchBudget {
    /// Random starting states (default 3000).
    pub starts: usize,
    /// Hill-climbing steps from the best start (default 1500).
    pub refine: usize,
    /// Seed of the sampler (default 1).
    pub seed: u64,
}

impl Default for SearchBudget {
    fn default() -> Self {
        Self { starts: 3000, refine: 1500, seed: 1 }
    }
}

/// The estimator's answer for one agent and region.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KappaEstimate {
    /// The largest −L_f B / B found where L_g B = 0 in the boundary set: (16)
    /// holds on the states found iff κ exceeds it. `None` when no state with
    /// L_g B = 0 exists in the region (then (16) holds vacuously).
    pub required_kappa: Option<f64>,
    /// The agent's state at the worst case found.
    pub witness: Option<AgentState>,
    /// The neighbour's state at the worst case found (if any neighbour).
    pub witness_neighbor: Option<AgentState>,
    /// States on L_g B = 0 inside the region that were found.
    pub samples_on_manifold: usize,
}

/// Solves b(q_i) = 0 by Levenberg–Marquardt on the agent's velocity (the
/// Jacobian by central differences; it is rank-deficient on the manifold, so
/// plain Newton would fail). Returns the velocity when it converges.
fn solve_b_zero(system: &System, agent: usize, p: Vec3, q0: Vec3, neighbors: &[Neighbor]) -> Option<Vec3> {
    let dims = system.dim;
    let spec = &system.agents[agent];
    let b_of = |q: &Vec3| {
        let own = AgentState::new(p, *q);
        let (barrier, _) = system.local_barrier(agent, &own, neighbors);
        let t = safety_terms(&barrier, &spec.model, &p, q, &Vec3::zeros(), system.params.kappa, system.params.gamma);
        (t.b, barrier.value)
    };
    let mut q = q0;
    let mut lambda = 1e-3;
    for _ in 0..60 {
        let (b, bv) = b_of(&q);
        if !(bv > 0.0) {
            return None;
        }
        if b.norm() <= 1e-12 * bv {
            return Some(q);
        }
        let h = 1e-7 * (1.0 + q.norm());
        let mut jac = nalgebra::Matrix3::<f64>::zeros();
        for k in 0..dims {
            let mut d = Vec3::zeros();
            d[k] = h;
            jac.set_column(k, &((b_of(&(q + d)).0 - b_of(&(q - d)).0) / (2.0 * h)));
        }
        let jtj = jac.transpose() * jac;
        let scale = jtj.diagonal().max().max(1e-300);
        let mut improved = false;
        for _ in 0..8 {
            let mut m = jtj + nalgebra::Matrix3::<f64>::identity() * (lambda * scale);
            for k in dims..3 {
                m[(k, k)] = 1.0;
            }
            let Some(step) = m.lu().solve(&(jac.transpose() * b)) else { break };
            let cand = q - step;
            if cand.iter().all(|v| v.is_finite()) && b_of(&cand).0.norm() < b.norm() {
                q = cand;
                lambda = (lambda * 0.3).max(1e-12);
                improved = true;
                break;
            }
            lambda *= 10.0;
        }
        if !improved {
            return None;
        }
    }
    None
}

/// The unit direction of −∂c/∂q at p (where L_g h⁰ points); `None` where the
/// constraint does not depend on q there.
fn constraint_direction(system: &System, agent: usize, p: &Vec3) -> Option<Vec3> {
    let g = system.agents[agent].constraint.evaluate(p, &Vec3::zeros()).dc_dq;
    (-g).try_normalize(1e-12)
}

/// A configuration of the region: the agent's position, its neighbour (if
/// any) and a starting velocity for the solver.
#[derive(Debug, Clone, Copy)]
struct Config {
    own: AgentState,
    neighbor: Option<AgentState>,
}

/// The required κ at a configuration, if the solver reaches L_g B = 0 there
/// inside the region.
fn evaluate(system: &System, agent: usize, region: &Region, c: &Config) -> Option<(f64, AgentState)> {
    if !(c.own.p.norm() <= region.extent) {
        return None;
    }
    let n = system.n_agents();
    let index =
        if matches!(region.neighbor, RegionNeighbor::Agent) { ((agent + 1) % n.max(2)) as u32 } else { n as u32 };
    let list: Vec<Neighbor> = c
        .neighbor
        .map(|s| Neighbor { index, state: s })
        .into_iter()
        .filter(|x| (x.state.p - c.own.p).norm() < system.params.sensing_range)
        .collect();
    let q = solve_b_zero(system, agent, c.own.p, c.own.q, &list)?;
    if q.norm() > region.speed_bound {
        return None;
    }
    let x = AgentState::new(c.own.p, q);
    let (barrier, _) = system.local_barrier(agent, &x, &list);
    if barrier.outside || !barrier.in_boundary {
        return None;
    }
    let spec = &system.agents[agent];
    let t = safety_terms(&barrier, &spec.model, &x.p, &x.q, &Vec3::zeros(), system.params.kappa, system.params.gamma);
    Some((-t.lf_b / barrier.value, x))
}

fn random_in_ball(rng: &mut ChaCha8Rng, dim: usize, radius: f64) -> Vec3 {
    loop {
        let mut v = Vec3::zeros();
        for k in 0..dim {
            v[k] = rng.random_range(-1.0..1.0);
        }
        if v.norm_squared() <= 1.0 {
            return v * radius;
        }
    }
}

fn random_unit(rng: &mut ChaCha8Rng, dim: usize) -> Vec3 {
    random_in_ball(rng, dim, 1.0).try_normalize(1e-9).unwrap_or_else(Vec3::x)
}

/// Draws a configuration. L_g B = 0 needs the gradients of the factors with
/// respect to q_i to cancel, which for one neighbour happens only when
/// e = p_i − p_j is aligned with −∂c/∂q (a set of measure zero in position
/// space): half of the draws are placed on that alignment.
fn draw(system: &System, agent: usize, region: &Region, rng: &mut ChaCha8Rng) -> Config {
    let dim = system.dim;
    let p = &system.params;
    let v = region.speed_bound;
    let aligned = rng.random_bool(0.5);
    let d = rng.random_range(p.r..p.r0);
    match region.neighbor {
        RegionNeighbor::None => Config {
            own: AgentState::new(random_in_ball(rng, dim, region.extent), random_in_ball(rng, dim, v)),
            neighbor: None,
        },
        RegionNeighbor::Agent => {
            let pi = random_in_ball(rng, dim, region.extent);
            let dir = if aligned {
                constraint_direction(system, agent, &pi).unwrap_or_else(|| random_unit(rng, dim))
            } else {
                random_unit(rng, dim)
            };
            Config {
                own: AgentState::new(pi, random_in_ball(rng, dim, v)),
                neighbor: Some(AgentState::new(pi - dir * d, random_in_ball(rng, dim, v))),
            }
        }
        RegionNeighbor::Obstacle(o) => {
            let mut pi = o + random_unit(rng, dim) * d;
            if aligned {
                // Fixed point of p_i = o + d · dir(p_i).
                for _ in 0..20 {
                    if let Some(dir) = constraint_direction(system, agent, &pi) {
                        pi = o + dir * d;
                    }
                }
            }
            Config {
                own: AgentState::new(pi, random_in_ball(rng, dim, v)),
                neighbor: Some(AgentState::new(o, Vec3::zeros())),
            }
        }
    }
}

/// Perturbs a configuration by `step`, keeping an aligned one aligned.
fn perturb(system: &System, agent: usize, region: &Region, c: &Config, step: f64, rng: &mut ChaCha8Rng) -> Config {
    let dim = system.dim;
    let v = region.speed_bound;
    let clamp = |q: Vec3| if q.norm() > v { q * (v / q.norm()) } else { q };
    let q = clamp(c.own.q + random_in_ball(rng, dim, step));
    match (region.neighbor, c.neighbor) {
        (RegionNeighbor::Agent, Some(nb)) => {
            let pi = c.own.p + random_in_ball(rng, dim, step);
            let e = c.own.p - nb.p;
            let aligned =
                constraint_direction(system, agent, &c.own.p).is_some_and(|dir| (e.normalize() - dir).norm() < 1e-9);
            let d = (e.norm() + rng.random_range(-step..step)).max(system.params.r * (1.0 + 1e-9));
            let dir = if aligned {
                constraint_direction(system, agent, &pi).unwrap_or_else(|| e.normalize())
            } else {
                (e + random_in_ball(rng, dim, step)).normalize()
            };
            Config {
                own: AgentState::new(pi, q),
                neighbor: Some(AgentState::new(pi - dir * d, clamp(nb.q + random_in_ball(rng, dim, step)))),
            }
        }
        (RegionNeighbor::Obstacle(o), _) => {
            let e = c.own.p - o;
            let d = (e.norm() + rng.random_range(-step..step)).max(system.params.r * (1.0 + 1e-9));
            Config { own: AgentState::new(o + e.normalize() * d, q), neighbor: c.neighbor }
        }
        _ => Config { own: AgentState::new(c.own.p + random_in_ball(rng, dim, step), q), neighbor: c.neighbor },
    }
}

/// Estimates the smallest κ for which (16) holds for `agent` over `region`:
/// random configurations, each solved onto L_g B = 0 in q_i, then a hill
/// climb from the worst one. A numerical estimate, like the paper's (§5.1):
/// it reports the worst state it found, not a proof.
#[must_use]
pub fn estimate_kappa(system: &System, agent: usize, region: &Region, budget: &SearchBudget) -> KappaEstimate {
    let mut rng = ChaCha8Rng::seed_from_u64(budget.seed);
    let mut best: Option<(f64, AgentState, Config)> = None;
    let mut found = 0;
    for _ in 0..budget.starts {
        let c = draw(system, agent, region, &mut rng);
        if let Some((k, x)) = evaluate(system, agent, region, &c) {
            found += 1;
            if best.as_ref().is_none_or(|b| k > b.0) {
                best = Some((k, x, c));
            }
        }
    }
    let Some((mut k, mut x, mut c)) = best else {
        return KappaEstimate { required_kappa: None, witness: None, witness_neighbor: None, samples_on_manifold: 0 };
    };
    let mut step = 0.05 * system.params.r0;
    for it in 0..budget.refine {
        let cand = perturb(system, agent, region, &Config { own: x, neighbor: c.neighbor }, step, &mut rng);
        if let Some((kc, xc)) = evaluate(system, agent, region, &cand) {
            found += 1;
            if kc > k {
                (k, x, c) = (kc, xc, cand);
            }
        }
        if it % 300 == 299 {
            step *= 0.5;
        }
    }
    KappaEstimate {
        required_kappa: Some(k),
        witness: Some(x),
        witness_neighbor: c.neighbor,
        samples_on_manifold: found,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::constraint::Constraint;
    use crate::dynamics::Model;
    use crate::nominal::Nominal;
    use crate::params::BarrierParams;
    use crate::system::{AgentSpec, LinkMode};

    fn swap_system() -> System {
        let spec = AgentSpec {
            model: Model::DoubleIntegrator,
            constraint: Constraint::Disc { radius: 2.0 },
            nominal: Nominal::Swap { k1: 1.0, k2: 1.0, target: Vec3::zeros() },
            offset: Vec3::zeros(),
            informed: false,
        };
        System::new(2, BarrierParams::default(), vec![spec; 8], 3, vec![], LinkMode::Directed)
    }

    #[test]
    fn estimator_finds_states_on_the_manifold_for_an_agent_neighbour() {
        let system = swap_system();
        let region = Region { speed_bound: 1.0, neighbor: RegionNeighbor::Agent, extent: 2.0 };
        let e = estimate_kappa(&system, 0, &region, &SearchBudget::default());
        assert!(e.samples_on_manifold > 0);
        // The witness really lies on L_g B = 0 in the boundary set, and its
        // required κ is −L_f B / B there.
        let (x, nb) = (e.witness.expect("witness"), e.witness_neighbor.expect("neighbour"));
        let list = [Neighbor { index: 1, state: nb }];
        let (barrier, _) = system.local_barrier(0, &x, &list);
        let t = safety_terms(&barrier, &Model::DoubleIntegrator, &x.p, &x.q, &Vec3::zeros(), 8.0, 0.1);
        assert!(barrier.in_boundary && !barrier.outside);
        assert!(t.b.norm() <= 1e-9 * barrier.value, "‖b‖ = {}", t.b.norm());
        let k = e.required_kappa.expect("found");
        assert!((k - (-t.lf_b / barrier.value)).abs() <= 1e-9 * k.abs());
        assert!(x.q.norm() <= 1.0 + 1e-12);
    }

    #[test]
    fn a_single_obstacle_needs_little_kappa_and_no_constraint_is_vacuous() {
        let system = swap_system();
        let budget = SearchBudget::default();
        let near =
            Region { speed_bound: 1.0, neighbor: RegionNeighbor::Obstacle(Vec3::new(0.0, -1.0, 0.0)), extent: 2.0 };
        let k = estimate_kappa(&system, 0, &near, &budget).required_kappa.expect("reachable");
        assert!(k > 0.0 && k < 8.0, "obstacle (0, −1) needs κ > {k}");
        let none = Region { speed_bound: 1.0, neighbor: RegionNeighbor::None, extent: 2.0 };
        assert_eq!(estimate_kappa(&system, 0, &none, &budget).required_kappa, None);
    }
}
