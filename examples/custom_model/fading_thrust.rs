//! The "fading_thrust" model of examples/custom_model: its dynamics and the
//! constructor the registry calls with the kind's TOML fields. Kept apart
//! from the example's `main` so that tests/custom_model.rs checks Lemma 1
//! for exactly this code.
//!
//!     f̂(p, q) = −c q                                  (linear friction, c [1/s])
//!     ĝ(p, q) = g0 (I − β q qᵀ / (1 + ‖q‖²))           (thrust along q fades with speed)

use safeswarm_control::dynamics::Dynamics;
use safeswarm_control::{Mat3, Vec3};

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
pub fn make(fields: &toml::Table) -> Result<Box<dyn Dynamics + Send + Sync>, String> {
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
