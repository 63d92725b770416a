//! The backup of the guarded mode (docs/design.md §21): brake along the
//! velocity at a_i [m/s²] under the zero-order hold of one tick dt [s], and
//! what it sweeps. Every quantity is of the double integrator q̇ = u (41),
//! for which a constant u over a tick is integrated exactly.

use crate::math::Vec3;

/// The braking command (G1): u_b = −q̂ min(a, ‖q‖/dt). A tick of it either
/// slows the agent by a dt along its line of motion or, when ‖q‖ < a dt,
/// stops it exactly at the tick's end; at rest it is 0.
#[must_use]
pub fn brake(q: &Vec3, a: f64, dt: f64) -> Vec3 {
    let v = q.norm();
    if v == 0.0 {
        return Vec3::zeros();
    }
    -q * (a.min(v / dt) / v)
}

/// The distance S(v) [m] the backup (G1) travels from speed v [m/s] to rest,
/// tick by tick (G2): with v = m a dt + ρ, 0 ≤ ρ < a dt,
/// S = m v dt − a dt² m² / 2 + ρ dt / 2.
/// It is the continuous v²/(2a) plus ρ(a dt − ρ)/(2a) ≤ a dt²/8, and one
/// braking tick leaves exactly the rest of it: S(v − a dt) = S(v) − (v dt − a dt²/2).
#[must_use]
pub fn stop_distance(v: f64, a: f64, dt: f64) -> f64 {
    let step = a * dt;
    let m = (v / step).floor();
    let rho = (v - m * step).clamp(0.0, step);
    m * v * dt - 0.5 * step * dt * m * m + 0.5 * rho * dt
}

/// The reach M(v) [m] of the constraint's look-ahead point p + q·(1 s)
/// along the backup (G3): the point moves along q̂ by σ + v·(1 s), whose
/// largest value over the braking is v (1 s) when v ≤ a·(1 s), else
/// (v² + a²·(1 s)²)/(2a), reached when the speed has fallen to a·(1 s).
#[must_use]
pub fn look_ahead(v: f64, a: f64) -> f64 {
    if v <= a { v } else { (v * v + a * a) / (2.0 * a) }
}

/// The end of the stopping segment (G2): p + q̂ S(‖q‖).
#[must_use]
pub fn stop_point(p: &Vec3, q: &Vec3, a: f64, dt: f64) -> Vec3 {
    along(p, q, stop_distance(q.norm(), a, dt))
}

/// The far end of the look-ahead segment (G3): p + q̂ M(‖q‖).
#[must_use]
pub fn look_point(p: &Vec3, q: &Vec3, a: f64) -> Vec3 {
    along(p, q, look_ahead(q.norm(), a))
}

/// p moved by `length` [m] along q̂ (p itself at rest).
fn along(p: &Vec3, q: &Vec3, length: f64) -> Vec3 {
    let v = q.norm();
    if v == 0.0 { *p } else { p + q * (length / v) }
}

/// The largest speed v [m/s] with S(v) ≤ `length`: S(v) ≥ v²/(2a), so
/// √(2 a length) bounds it from above (G4).
#[must_use]
pub fn speed_bound(length: f64, a: f64) -> f64 {
    (2.0 * a * length.max(0.0)).sqrt()
}

/// One tick of q̇ = u from (p, q) under a held u, exactly:
/// p' = p + q dt + u dt²/2, q' = q + u dt.
#[must_use]
pub fn step(p: &Vec3, q: &Vec3, u: &Vec3, dt: f64) -> (Vec3, Vec3) {
    (p + q * dt + u * (0.5 * dt * dt), q + u * dt)
}
