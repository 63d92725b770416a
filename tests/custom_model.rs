//! Lemma 1 for the user's model of examples/custom_model (the file itself,
//! included below), as docs/design.md checks it for the built-ins.

#[path = "../examples/custom_model/fading_thrust.rs"]
mod fading_thrust;

use safeswarm_control::integrate::derivative;
use safeswarm_control::{AgentState, Perception, Vec3};
use safeswarm_scenario::Scenario;
use safeswarm_scenario::registry::Registry;

/// Lemma 1 for the user's model, as for the built-ins: along u = û + δ,
/// Ḃ_i (finite difference of B along ẋ = col(q, f̂ + ĝ u)) equals
/// −κ B_i + √(a_i² + γ‖b_i‖⁴) > −κ B_i, over many states of the swap.
#[test]
fn lemma_1_holds_for_the_users_model() {
    Registry::new().model("fading_thrust", fading_thrust::make).install();
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/custom_model.toml");
    let sc = Scenario::load(&path).expect("the example's scenario loads");
    let system = &sc.system;
    let mut checked = 0;
    for k in 0..400 {
        let s = f64::from(k) / 400.0;
        let own = AgentState::new(Vec3::new(0.2 * s - 0.1, 0.3 - 0.5 * s, 0.0), Vec3::new(0.6 - s, 0.4 * s, 0.0));
        let other = AgentState::new(own.p + Vec3::new(0.45 + 0.3 * s, 0.1, 0.0), Vec3::new(-0.3, 0.2 * s, 0.0));
        let nbs = [safeswarm_control::Neighbor { index: 1, state: other }];
        let out = system.control(0, &Perception { own, neighbors: &nbs, leader: None, t: 0.0 }, true).expect("finite");
        if out.b == Vec3::zeros() {
            continue;
        }
        let xdot = derivative(&system.agents[0].model, &own, &out.u);
        let h = 1e-6;
        let at = |t: f64| AgentState::new(own.p + xdot.p * t, own.q + xdot.q * t);
        let fd = (system.local_barrier(0, &at(h), &nbs).0.value - system.local_barrier(0, &at(-h), &nbs).0.value)
            / (2.0 * h);
        let p = &system.params;
        let lemma = -p.kappa * out.barrier + (out.a * out.a + p.gamma * out.b.norm_squared().powi(2)).sqrt();
        assert!((fd - lemma).abs() <= 1e-5 * (1.0 + fd.abs().max(lemma.abs())), "state {k}: Ḃ {fd} vs {lemma}");
        assert!(fd > -p.kappa * out.barrier, "(24) fails at state {k}");
        checked += 1;
    }
    assert!(checked > 100, "only {checked} states had b ≠ 0");
}
