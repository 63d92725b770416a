//! A user's own robot model under its own `kind`, with no change to
//! safeswarm: "fading_thrust",
//!
//!     f̂(p, q) = −c q                                  (linear friction, c [1/s])
//!     ĝ(p, q) = g0 (I − β q qᵀ / (1 + ‖q‖²))           (thrust along q fades with speed)
//!
//! C¹ as (2) requires, and ĝ is positive definite for 0 ≤ β < 1 (its
//! eigenvalue along q is g0 (1 − β‖q‖²/(1 + ‖q‖²)) ≥ g0 (1 − β)). This
//! binary registers the kind and then *is* the world: the world starts its
//! agents and monitors as its own executable, so they know the kind too.
//!
//!     cargo run --release --example custom_model -- run examples/custom_model.toml --monitor
//!     cargo run --release --example custom_model -- run examples/custom_model.toml --in-process

use std::process::ExitCode;

use safeswarm_control::dynamics::Dynamics;
use safeswarm_control::{Mat3, Vec3};
use safeswarm_interfaces::scenario::registry::Registry;

/// The model's parameters.
#[derive(Debug, Clone, Copy)]
pub struct FadingThrust {
    /// Friction c [1/s] (≥ 0).
    pub friction: f64,
    /// Thrust gain at rest g0 (> 0).
    pub gain: f64,
    /// Fade β along the velocity, in [0, 1).
    pub fade: f64,
}

impl Dynamics for FadingThrust {
    fn drift(&self, _p: &Vec3, q: &Vec3) -> Vec3 {
        -q * self.friction
    }

    fn gain(&self, _p: &Vec3, q: &Vec3) -> Mat3 {
        (Mat3::identity() - q * q.transpose() * (self.fade / (1.0 + q.norm_squared()))) * self.gain
    }
}

/// The kind's constructor: the fields `friction`, `gain` and `fade`.
fn make(fields: &toml::Table) -> Result<Box<dyn Dynamics + Send + Sync>, String> {
    let get = |name: &str| -> Result<f64, String> {
        match fields.get(name) {
            Some(toml::Value::Float(v)) => Ok(*v),
            Some(toml::Value::Integer(v)) => Ok(*v as f64),
            Some(other) => Err(format!("`{name}` must be a number (got {other})")),
            None => Err(format!("needs `{name}`")),
        }
    };
    if let Some(k) = fields.keys().find(|k| !["friction", "gain", "fade"].contains(&k.as_str())) {
        return Err(format!("unknown field `{k}` (expected friction, gain, fade)"));
    }
    let m = FadingThrust { friction: get("friction")?, gain: get("gain")?, fade: get("fade")? };
    if !(m.friction >= 0.0 && m.friction <= 1e6) {
        return Err(format!("friction must be in [0, 1e6] (got {})", m.friction));
    }
    if !(m.gain > 0.0 && m.gain <= 1e6) {
        return Err(format!("gain must be in (0, 1e6] (got {})", m.gain));
    }
    if !(0.0..1.0).contains(&m.fade) {
        return Err(format!("fade must be in [0, 1) (got {})", m.fade));
    }
    Ok(Box::new(m))
}

fn main() -> ExitCode {
    Registry::new().model("fading_thrust", make).install();
    safeswarm::world::main()
}

#[cfg(test)]
mod tests {
    use safeswarm_control::integrate::derivative;
    use safeswarm_control::{AgentState, Perception};
    use safeswarm_interfaces::Scenario;

    use super::*;

    /// Lemma 1 for the user's model, as for the built-ins: along u = û + δ,
    /// Ḃ_i (finite difference of B along ẋ = col(q, f̂ + ĝ u)) equals
    /// −κ B_i + √(a_i² + γ‖b_i‖⁴) > −κ B_i, over many states of the swap.
    #[test]
    fn lemma_1_holds_for_the_users_model() {
        Registry::new().model("fading_thrust", make).install();
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/custom_model.toml");
        let sc = Scenario::load(&path).expect("the example's scenario loads");
        let system = &sc.system;
        let mut checked = 0;
        for k in 0..400 {
            let s = f64::from(k) / 400.0;
            let own = AgentState::new(Vec3::new(0.2 * s - 0.1, 0.3 - 0.5 * s, 0.0), Vec3::new(0.6 - s, 0.4 * s, 0.0));
            let other = AgentState::new(own.p + Vec3::new(0.45 + 0.3 * s, 0.1, 0.0), Vec3::new(-0.3, 0.2 * s, 0.0));
            let nbs = [safeswarm_control::Neighbor { index: 1, state: other }];
            let out =
                system.control(0, &Perception { own, neighbors: &nbs, leader: None, t: 0.0 }, true).expect("finite");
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
}
