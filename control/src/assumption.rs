//! Assumption 1 (16): where agent i is in the boundary set and
//! L_g B_i = 0, the drift alone must satisfy L_f B_i > −κ B_i.
//!
//! Two tools (SPEC §4): a **live check** of each agent's terms every tick,
//! and an **offline estimator** of the smallest κ for which (16) holds over a
//! stated region, with the worst state found as witness.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::math::{AgentState, Vec3};
use crate::safety::safety_terms;
use crate::system::{ControlOutput, Neighbor, System};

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
    /// Positions are drawn from the box |p_k| ≤ `extent` [m].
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

/// Solves b(q_i) = 0 by Newton's method on the agent's velocity, with the
/// Jacobian by central differences. Returns the velocity when it converges.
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
    for _ in 0..40 {
        let (b, bv) = b_of(&q);
        if !(bv > 0.0) {
            return None;
        }
        if b.norm() <= 1e-12 * bv {
            return Some(q);
        }
        let h = 1e-7 * (1.0 + q.norm());
        let mut jac = nalgebra::Matrix3::<f64>::identity();
        for k in 0..dims {
            let mut d = Vec3::zeros();
            d[k] = h;
            let col = (b_of(&(q + d)).0 - b_of(&(q - d)).0) / (2.0 * h);
            jac.set_column(k, &col);
        }
        let step = jac.lu().solve(&b)?;
        q -= step;
        if !q.iter().all(|v| v.is_finite()) {
            return None;
        }
    }
    None
}

/// The required κ at a point, if it lies on L_g B = 0 in the region.
fn evaluate(system: &System, agent: usize, region: &Region, own: AgentState, nb: Option<AgentState>) -> Option<(f64, AgentState)> {
    let n = system.n_agents();
    let neighbor = nb.map(|s| Neighbor { index: if matches!(region.neighbor, RegionNeighbor::Agent) { ((agent + 1) % n.max(2)) as u32 } else { n as u32 }, state: s });
    let list: Vec<Neighbor> = neighbor.into_iter().filter(|x| (x.state.p - own.p).norm() < system.params.sensing_range).collect();
    let q = solve_b_zero(system, agent, own.p, own.q, &list)?;
    if q.norm() > region.speed_bound {
        return None;
    }
    let x = AgentState::new(own.p, q);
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

/// Estimates the smallest κ for which (16) holds for `agent` over `region`:
/// random states, each projected onto L_g B = 0 by Newton on q_i, then a
/// hill climb from the worst one. A numerical estimate, like the paper's
/// (§5.1): it reports the worst state it found, not a proof.
#[must_use]
pub fn estimate_kappa(system: &System, agent: usize, region: &Region, budget: &SearchBudget) -> KappaEstimate {
    let mut rng = ChaCha8Rng::seed_from_u64(budget.seed);
    let dim = system.dim;
    let p = &system.params;
    let mut best: Option<(f64, AgentState, Option<AgentState>)> = None;
    let mut found = 0;
    let draw_neighbor = |rng: &mut ChaCha8Rng, pi: &Vec3| -> Option<AgentState> {
        match region.neighbor {
            RegionNeighbor::None => None,
            RegionNeighbor::Obstacle(o) => Some(AgentState::new(o, Vec3::zeros())),
            RegionNeighbor::Agent => {
                let mut dir = random_in_ball(rng, dim, 1.0);
                if dir.norm() < 1e-9 {
                    dir = Vec3::x();
                }
                let d = rng.random_range(p.r..p.r0);
                Some(AgentState::new(pi + dir.normalize() * d, random_in_ball(rng, dim, region.speed_bound)))
            }
        }
    };
    for _ in 0..budget.starts {
        let pi = match region.neighbor {
            RegionNeighbor::Obstacle(o) => {
                let mut dir = random_in_ball(&mut rng, dim, 1.0);
                if dir.norm() < 1e-9 {
                    dir = Vec3::x();
                }
                o + dir.normalize() * rng.random_range(p.r..p.r0)
            }
            _ => random_in_ball(&mut rng, dim, region.extent),
        };
        let own = AgentState::new(pi, random_in_ball(&mut rng, dim, region.speed_bound));
        let nb = draw_neighbor(&mut rng, &pi);
        if let Some((k, x)) = evaluate(system, agent, region, own, nb) {
            found += 1;
            if best.as_ref().is_none_or(|b| k > b.0) {
                best = Some((k, x, nb));
            }
        }
    }
    if let Some((mut k, mut x, mut nb)) = best {
        let mut step = 0.1 * p.r0;
        for it in 0..budget.refine {
            let cand_x = AgentState::new(x.p + random_in_ball(&mut rng, dim, step), x.q + random_in_ball(&mut rng, dim, step));
            let cand_nb = nb.map(|s| match region.neighbor {
                RegionNeighbor::Agent => AgentState::new(s.p + random_in_ball(&mut rng, dim, step), {
                    let q = s.q + random_in_ball(&mut rng, dim, step);
                    if q.norm() > region.speed_bound { q * (region.speed_bound / q.norm()) } else { q }
                }),
                _ => s,
            });
            if let Some((kc, xc)) = evaluate(system, agent, region, cand_x, cand_nb) {
                found += 1;
                if kc > k {
                    (k, x, nb) = (kc, xc, cand_nb);
                }
            }
            if it % 200 == 199 {
                step *= 0.6;
            }
        }
        KappaEstimate { required_kappa: Some(k), witness: Some(x), witness_neighbor: nb, samples_on_manifold: found }
    } else {
        KappaEstimate { required_kappa: None, witness: None, witness_neighbor: None, samples_on_manifold: 0 }
    }
}
