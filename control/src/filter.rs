//! The paper's safety filter as one plain function: from an agent's own
//! state, the states it senses within R, its parameters and a nominal û,
//! the control u = û + δ (5) with δ (21), B (20), a (22b) and b (22a), what
//! `world eval` prints. No runtime, no scenario, no indices: a user's own
//! agent program (or a binding from another language) calls it with
//! arrays of f64.

use crate::barrier::LocalBarrier;
use crate::constraint::Constraint;
use crate::dynamics::{Dynamics, Model};
use crate::factor;
use crate::math::{AgentState, Vec3};
use crate::params::BarrierParams;
use crate::safety::safety_terms;

/// B_i (20) without preserved links: h⁰_i × Π z¹ over the sensed states ×
/// (α ε1) for each of the `others` entities not sensed or at d ≥ r0 (whose
/// factor is that constant exactly). Factors multiply in the order given.
#[inline]
pub(crate) fn unlinked_barrier<'a>(
    p: &BarrierParams,
    constraint: &Constraint,
    own: &AgentState,
    sensed: impl Iterator<Item = &'a AgentState>,
    others: usize,
) -> LocalBarrier {
    let mut barrier = LocalBarrier::one();
    barrier.multiply(&factor::individual(p, constraint, &own.p, &own.q), p.eps1);
    // Π_{j ∈ N_i} z¹ × Π_{j ∉ N_i} α ε1: factors with d ≥ r0 equal α ε1
    // exactly, so only the others are multiplied one by one and the rest
    // enter as one power. A link entering or leaving at d = R therefore
    // leaves B_i bit-for-bit unchanged.
    let mut constant = others;
    for s in sensed {
        let f = factor::collision(p, &(own.p - s.p), &(own.q - s.q));
        if !f.is_flat() || f.level < p.eps1 {
            barrier.multiply(&f, p.eps1);
            constant = constant.saturating_sub(1);
        }
    }
    barrier.multiply_constant_power(p.far_factor(), constant);
    barrier
}

/// Everything [`safety_filter`] needs besides the states.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FilterParams {
    /// The barrier parameters (R, r, r0, ε, ε1, α, γ, κ).
    pub barrier: BarrierParams,
    /// The agent's individual constraint c_i (4).
    pub constraint: Constraint,
    /// The agent's model (2).
    pub model: Model,
    /// N + N_o − 1: every other agent and obstacle of the problem, sensed
    /// or not (each one not sensed contributes the constant α ε1 to B).
    pub others: usize,
}

/// What the filter computed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Filtered {
    /// u = û + δ (5) [m/s²].
    pub u: [f64; 3],
    /// δ (21).
    pub delta: [f64; 3],
    /// B (20).
    pub barrier: f64,
    /// a (22b).
    pub a: f64,
    /// b (22a).
    pub b: [f64; 3],
}

/// The safety filter (5), (20)–(22) for one agent: `own` and each entry of
/// `sensed` are `[p_x, p_y, p_z, q_x, q_y, q_z]` (planar: z = 0), `sensed`
/// holds every agent and obstacle within R (nothing else is needed or
/// read), `u_nominal` is û. No preserved links (use `System` for those).
///
/// ```
/// use safeswarm_control::constraint::Constraint;
/// use safeswarm_control::dynamics::Model;
/// use safeswarm_control::filter::{FilterParams, safety_filter};
/// use safeswarm_control::BarrierParams;
///
/// let params = FilterParams {
///     barrier: BarrierParams::default(), // the paper's §5.1: R = 2, r = 0.3, r0 = 1, γ = 0.1, κ = 8
///     constraint: Constraint::Disc { radius: 2.0 },
///     model: Model::DoubleIntegrator,
///     others: 1,
/// };
/// // Two agents 0.8 m apart closing at 0.4 m/s; û pushes on towards the other.
/// let own = [-0.4, 0.0, 0.0, 0.2, 0.0, 0.0];
/// let other = [0.4, 0.0, 0.0, -0.2, 0.0, 0.0];
/// let f = safety_filter(&params, &own, &[other], [1.0, 0.0, 0.0]);
/// assert!(f.barrier > 0.0, "inside the safe set");
/// assert!(f.delta[0] < 0.0 && f.u[0] < 1.0, "δ brakes: u = û + δ pushes less towards the other");
/// // Lemma 1's identity: −bᵀδ = a + √(a² + γ‖b‖⁴).
/// let b2: f64 = f.b.iter().map(|v| v * v).sum();
/// let lhs: f64 = -f.b.iter().zip(f.delta).map(|(b, d)| b * d).sum::<f64>();
/// let rhs = f.a + (f.a * f.a + 0.1 * b2 * b2).sqrt();
/// assert!((lhs - rhs).abs() < 1e-9 * (1.0 + rhs.abs()));
/// // Far from everything δ is exactly zero.
/// let far = safety_filter(&params, &[0.0; 6], &[], [0.2, 0.0, 0.0]);
/// assert_eq!(far.delta, [0.0; 3]);
/// assert_eq!(far.u, [0.2, 0.0, 0.0]);
/// ```
#[must_use]
pub fn safety_filter(params: &FilterParams, own: &[f64; 6], sensed: &[[f64; 6]], u_nominal: [f64; 3]) -> Filtered {
    filter_with(params, &params.model, own, sensed, u_nominal)
}

/// [`safety_filter`] for any model `D` (statically dispatched), ignoring
/// `params.model`.
#[must_use]
pub fn filter_with<D: Dynamics + ?Sized>(
    params: &FilterParams,
    model: &D,
    own: &[f64; 6],
    sensed: &[[f64; 6]],
    u_nominal: [f64; 3],
) -> Filtered {
    let state = |x: &[f64; 6]| AgentState::new(Vec3::new(x[0], x[1], x[2]), Vec3::new(x[3], x[4], x[5]));
    let own = state(own);
    let states: Vec<AgentState> = sensed.iter().map(state).collect();
    let p = &params.barrier;
    let barrier = unlinked_barrier(p, &params.constraint, &own, states.iter(), params.others);
    let u_hat = Vec3::from(u_nominal);
    let terms = safety_terms(&barrier, model, &own.p, &own.q, &u_hat, p.kappa, p.gamma);
    Filtered {
        u: (u_hat + terms.delta).into(),
        delta: terms.delta.into(),
        barrier: barrier.value,
        a: terms.a,
        b: terms.b.into(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nominal::Nominal;
    use crate::system::LinkMode;
    use crate::{AgentSpec, Neighbor, Perception, System};

    /// The plain filter is the agent's own control law, to the bit.
    #[test]
    fn the_plain_filter_equals_the_systems_control() {
        let model = Model::QuadraticDrag(crate::dynamics::QuadraticDrag::default());
        let spec = AgentSpec {
            model,
            constraint: Constraint::Disc { radius: 2.0 },
            nominal: Nominal::Swap { k1: 1.0, k2: 1.0, target: Vec3::new(1.0, 0.2, 0.0) },
            offset: Vec3::zeros(),
            informed: false,
        };
        let system = System::new(2, BarrierParams::default(), vec![spec; 3], 1, vec![], LinkMode::Directed);
        let own = AgentState::new(Vec3::new(-0.3, 0.05, 0.0), Vec3::new(0.5, 0.1, 0.0));
        let nbs = [
            Neighbor { index: 1, state: AgentState::new(Vec3::new(0.3, 0.0, 0.0), Vec3::new(-0.4, 0.0, 0.0)) },
            Neighbor { index: 3, state: AgentState::new(Vec3::new(-0.3, 0.7, 0.0), Vec3::zeros()) },
        ];
        let out = system.control(0, &Perception { own, neighbors: &nbs, leader: None, t: 0.0 }, true).expect("finite");
        let params = FilterParams { barrier: system.params, constraint: spec.constraint, model, others: 3 };
        let row = |s: &AgentState| [s.p.x, s.p.y, s.p.z, s.q.x, s.q.y, s.q.z];
        let sensed: Vec<[f64; 6]> = nbs.iter().map(|n| row(&n.state)).collect();
        let f = safety_filter(&params, &row(&own), &sensed, out.u_nominal.into());
        assert!(out.delta != Vec3::zeros(), "the setting is one where δ acts");
        assert_eq!(f.u, <[f64; 3]>::from(out.u));
        assert_eq!(f.delta, <[f64; 3]>::from(out.delta));
        assert_eq!((f.barrier, f.a), (out.barrier, out.a));
        assert_eq!(f.b, <[f64; 3]>::from(out.b));
    }
}
