//! The registry: a registered kind loads as the user's model or controller
//! (built once per configuration), its constructor's refusal is a problem
//! naming the field, and its key enters the hash.

use std::path::Path;

use safeswarm_control::dynamics::{Dynamics, Model};
use safeswarm_control::nominal::{Nominal, NominalController, NominalInput};
use safeswarm_control::{Mat3, Vec3};

use super::registry::Registry;
use super::tests::BASE;
use super::{LoadError, Scenario};

/// ṗ = q, q̇ = g u: a double integrator with gain `g` (> 0).
struct Scaled(f64);

impl Dynamics for Scaled {
    fn drift(&self, _p: &Vec3, _q: &Vec3) -> Vec3 {
        Vec3::zeros()
    }
    fn gain(&self, _p: &Vec3, _q: &Vec3) -> Mat3 {
        Mat3::identity() * self.0
    }
}

fn scaled(fields: &toml::Table) -> Result<Box<dyn Dynamics + Send + Sync>, String> {
    match fields.get("g").and_then(toml::Value::as_float) {
        Some(g) if g > 0.0 => Ok(Box::new(Scaled(g))),
        other => Err(format!("needs g > 0 (got {other:?})")),
    }
}

/// û = −q: brake.
struct Brake;

impl NominalController for Brake {
    fn nominal(&self, input: &NominalInput<'_>) -> Vec3 {
        -input.own.q
    }
}

fn brake(_: &toml::Table) -> Result<Box<dyn NominalController + Send + Sync>, String> {
    Ok(Box::new(Brake))
}

fn load(text: &str) -> Result<Scenario, LoadError> {
    Registry::new().model("test_scaled", scaled).nominal("test_brake", brake).install();
    Scenario::from_toml(Path::new("case.toml"), text)
}

#[test]
fn a_registered_kind_loads_once_per_configuration_and_enters_the_hash() {
    let text = BASE.replace(r#"{ model = "double_integrator" }"#, r#"{ model = "test_scaled", g = 2.0 }"#);
    let text = text.replace(r#"{ kind = "swap", k1 = 1.0, k2 = 1.0 }"#, r#"{ kind = "test_brake" }"#);
    let (a, b) = (load(&text).expect("loads"), load(&text).expect("loads again"));
    let (Model::Custom(ma), Model::Custom(mb)) = (a.system.agents[0].model, b.system.agents[0].model) else {
        panic!("the user's model")
    };
    assert!(std::ptr::eq(ma.key, mb.key), "built once: the same key and model");
    assert_eq!(ma.dynamics.gain(&Vec3::zeros(), &Vec3::zeros()), Mat3::identity() * 2.0);
    assert!(matches!(a.system.agents[1].nominal, Nominal::Custom(_)));
    let other = load(&text.replace("g = 2.0", "g = 3.0")).expect("loads");
    assert_ne!(a.hash(), other.hash(), "the fields enter the hash");
    assert_eq!(a.hash(), b.hash());
}

#[test]
fn a_refused_configuration_names_the_field_and_the_rule() {
    let text = BASE.replace(r#"{ model = "double_integrator" }"#, r#"{ model = "test_scaled", g = -1.0 }"#);
    let e = load(&text).expect_err("refused").to_string();
    assert!(e.contains("case.toml") && e.contains("defaults.dynamics") && e.contains("needs g > 0"), "{e}");
    let text = BASE.replace(r#"{ model = "double_integrator" }"#, r#"{ model = "test_nothing" }"#);
    let e = load(&text).expect_err("unknown").to_string();
    assert!(e.contains("unknown variant `test_nothing`") && e.contains("`test_scaled`"), "{e}");
}
