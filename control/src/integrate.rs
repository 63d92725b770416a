//! Classic RK4 over one tick with the control held constant (zero-order
//! hold), docs/design.md §11. Agents are decoupled given their controls, so each agent
//! is integrated on its own.

use crate::dynamics::Dynamics;
#[cfg(test)]
use crate::dynamics::Model;
use crate::math::{AgentState, Vec3};

/// ẋ = col(q, f̂(p,q) + ĝ(p,q) u), eq. (2).
#[must_use]
#[inline]
pub fn derivative<D: Dynamics + ?Sized>(model: &D, x: &AgentState, u: &Vec3) -> AgentState {
    AgentState::new(x.q, model.acceleration(&x.p, &x.q, u))
}

/// One RK4 step of length `dt` [s] under the held control `u`, for any
/// [`Dynamics`] (statically dispatched).
#[must_use]
pub fn rk4_step<D: Dynamics + ?Sized>(model: &D, x: &AgentState, u: &Vec3, dt: f64) -> AgentState {
    let add = |a: &AgentState, k: &AgentState, h: f64| AgentState::new(a.p + k.p * h, a.q + k.q * h);
    let k1 = derivative(model, x, u);
    let k2 = derivative(model, &add(x, &k1, dt / 2.0), u);
    let k3 = derivative(model, &add(x, &k2, dt / 2.0), u);
    let k4 = derivative(model, &add(x, &k3, dt), u);
    AgentState::new(
        x.p + (k1.p + (k2.p + k3.p) * 2.0 + k4.p) * (dt / 6.0),
        x.q + (k1.q + (k2.q + k3.q) * 2.0 + k4.q) * (dt / 6.0),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rk4_is_exact_for_the_double_integrator_under_constant_input() {
        let x = AgentState::new(Vec3::new(1.0, 2.0, 0.0), Vec3::new(-0.5, 0.25, 0.0));
        let u = Vec3::new(0.3, -0.2, 0.0);
        let dt = 0.01;
        let y = rk4_step(&Model::DoubleIntegrator, &x, &u, dt);
        let p = x.p + x.q * dt + u * (dt * dt / 2.0);
        assert!((y.p - p).norm() < 1e-15);
        assert!((y.q - (x.q + u * dt)).norm() < 1e-15);
    }
}
