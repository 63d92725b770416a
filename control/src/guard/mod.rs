//! The guarded safety mode (docs/design.md §21): a braking backup, a cell
//! of half-spaces per agent and tick, and the rule that keeps every agent's
//! next stopping segment inside its cell. Safe for any requested command
//! under the assumptions of the Guarantee (docs/design.md §21): double
//! integrators, static obstacles, the braking deceleration a_i within the
//! actuator bound, and a start inside the invariant set (G8).

pub mod braking;
pub mod cell;
mod choose;
pub mod geometry;
pub mod invariant;
pub mod plain;

use crate::math::{AgentState, Vec3};
use crate::perception::Neighbor;
use crate::system::System;
use cell::Limits;
use choose::Check;

/// The braking deceleration a_i of the backup when neither `[safety]
/// brake_accel` nor the agent's `u_max` sets one [m/s²] (default 5).
pub const DEFAULT_BRAKE: f64 = 5.0;

/// The separation kept beyond r [m] (1 µm): the invariant keeps every pair's
/// stopping segments r + 1 µm apart, far above the rounding of a tick.
pub const GAP_MARGIN: f64 = 1e-6;

/// How far inside the constraint set the look-ahead segment stays [m] (1 µm).
pub const CONSTRAINT_MARGIN: f64 = 1e-6;

impl System {
    /// The guard's view of agent i (docs/design.md §21): a_i = min(brake
    /// accel, u_max,i) and ℓ_i = (R − r_g)/2 − v̄_i dt with v̄_i = √(a_i (R − r_g)) (G4).
    #[must_use]
    pub fn guard_limits(&self, i: usize) -> Limits {
        let u_max = self.u_max.get(i).copied().flatten();
        let brake = u_max.map_or(self.safety.brake_accel, |m| m.min(self.safety.brake_accel));
        let half = 0.5 * (self.params.sensing_range - self.guard_gap());
        let reach = half - braking::speed_bound(half, brake) * self.safety.dt;
        Limits { brake, reach, u_max }
    }

    /// r_g = r + 1 µm: the separation the invariant keeps [m].
    #[must_use]
    pub fn guard_gap(&self) -> f64 {
        self.params.r + GAP_MARGIN
    }

    /// The guarded command (G9) of agent i at `own` among `neighbors` (every
    /// agent and obstacle within R) for the requested `u`: `u` itself (clipped
    /// to u_max,i) when admissible, else the best of its slide along the
    /// blocking planes and its turns, else the admissible point nearest to it
    /// on the line to the brake u_b (G1), else u_b, which is admissible inside
    /// the invariant set.
    #[must_use]
    pub fn guarded(&self, i: usize, own: &AgentState, neighbors: &[Neighbor], u: &Vec3) -> Vec3 {
        let dt = self.safety.dt;
        let me = self.guard_limits(i);
        let limits = (me.brake, |j| self.guard_limits(j));
        let cell = cell::cell(own, neighbors, limits, self.n_agents(), (self.guard_gap(), dt));
        let check = Check { own, cell: &cell, constraint: &self.agents[i].constraint, limits: me, dt };
        let requested = me.u_max.map_or(*u, |m| crate::saturation::clip(u, m));
        if check.admissible(&requested) {
            return requested;
        }
        let brake = braking::brake(&own.q, me.brake, dt);
        let slid = check.slide(&requested);
        if let Some(best) = check.best_turn(&requested, slid) {
            return best;
        }
        check.toward_brake(&slid.unwrap_or(requested), &brake)
    }
}

#[cfg(test)]
mod tests;
