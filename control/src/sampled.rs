//! The safety mode (`[safety] mode`): the paper's continuous-time δ (21), or
//! the sampled-time δ of docs/design.md §15, which keeps the barrier positive
//! under the zero-order hold of one tick.
//!
//! The sampled δ (docs/design.md §15, eqs. (S1)–(S5)):
//! 1. the closed form (21), its norm bounded by what one tick can follow (S2);
//! 2. accepted if the one-tick prediction under the held u meets the
//!    discrete condition B_i(x_{k+1}) ≥ (1 − κ dt) B_i(x_k) (S1), the
//!    obstacles moved on by the tick; under a delay, at every tick of the
//!    command's hold, from the instant it starts to apply, (S8)–(S10)
//!    (`crate::hold`, docs/design.md §18);
//! 3. else the backup: brake within the constraint, û = −k_b q filtered by
//!    (21) (S3), and under a hold longer than one tick a stop within the
//!    hold (S11), if it meets (S1);
//! 4. else whichever of the candidates stays inside longest and keeps the
//!    predicted B_i largest (S5); among those that leave equally early, the
//!    one whose smallest factor over the hold is largest (S15,
//!    docs/design.md §20).

use crate::barrier::LocalBarrier;
use crate::hold::{Hold, Score};
use crate::math::Vec3;
use crate::perception::Perception;
use crate::safety::{SafetyTerms, safety_terms};
use crate::system::System;

/// η of (S2): the fraction of B_i that the δ-part of one tick may move B_i
/// by, ‖b_i‖ ‖δ_i‖ dt ≤ η B_i (dimensionless, 1/2).
pub const FOLLOW_FRACTION: f64 = 0.5;

/// η_A of the near-Assumption-1 indicator (S6) (dimensionless, 0.05):
/// measured, the paper's swap peaks at 0.045 and the r = 1.8 swap passes
/// 0.05 seventeen ticks before its constraint breaks (docs/design.md §15).
pub const INDICATOR_FRACTION: f64 = 0.05;

/// The scales of δ tried in turn by (S5), from the closed form down to none.
const BACKTRACK: [f64; 5] = [1.0, 0.5, 0.25, 0.125, 0.0];

/// Which δ the agents apply.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SafetyMode {
    /// The paper's δ (21), exactly (the default and the reference).
    #[default]
    Paper,
    /// The sampled-time δ of docs/design.md §15.
    Sampled,
    /// The braking guard of docs/design.md §21: safe for any nominal
    /// controller under the Guarantee's assumptions (the default of a
    /// scenario that names no mode).
    Guarded,
}

impl SafetyMode {
    /// Every mode, in the order the tools list them.
    pub const ALL: [SafetyMode; 3] = [SafetyMode::Paper, SafetyMode::Sampled, SafetyMode::Guarded];

    /// The scenario/command-line name: "paper" or "sampled".
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Paper => "paper",
            Self::Sampled => "sampled",
            Self::Guarded => "guarded",
        }
    }

    /// The mode of a name, if it is one.
    #[must_use]
    pub fn parse(name: &str) -> Option<Self> {
        match name {
            "paper" => Some(Self::Paper),
            "sampled" => Some(Self::Sampled),
            "guarded" => Some(Self::Guarded),
            _ => None,
        }
    }
}

/// The safety mode and what the sampled mode needs to know of the run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SafetyConfig {
    /// The mode (default paper).
    pub mode: SafetyMode,
    /// The tick dt [s] over which u is held (the scenario's, default 0.001).
    pub dt: f64,
    /// k_b of the backup û = −k_b q (S3) [1/s] (the scenario's brake gain, default 2).
    pub brake_gain: f64,
    /// Age of the sample when the command starts to apply [ticks] (S4),
    /// (S8); 0 when sensing and actuation share the tick (default 0). Set
    /// per command by the agent (docs/design.md §18); sampled mode only.
    pub age_ticks: u32,
    /// How long the command stays in force [ticks] (S9); replaces the one
    /// tick of (S1)–(S2) (default 1). Set per command by the agent.
    pub hold_ticks: u32,
    /// The control in force while the sample ages [m/s²]: the agent's
    /// previous command, under which its own state is predicted (S8)
    /// (default 0).
    pub u_in_force: Vec3,
    /// The corner-case escape (docs/design.md §16; default none).
    pub escape: crate::escape::Escape,
    /// The guarded mode's braking deceleration a [m/s²] (docs/design.md
    /// §21; `[safety] brake_accel`, default 5), capped per agent by its u_max.
    pub brake_accel: f64,
}

impl Default for SafetyConfig {
    fn default() -> Self {
        Self {
            mode: SafetyMode::Paper,
            dt: 0.001,
            brake_gain: 2.0,
            age_ticks: 0,
            hold_ticks: 1,
            u_in_force: Vec3::zeros(),
            escape: crate::escape::Escape::None,
            brake_accel: crate::guard::DEFAULT_BRAKE,
        }
    }
}

/// The near-Assumption-1 indicator (S6): a_i > 0, so δ_i is doing real work
/// against the nominal, and the closed form's δ moves B_i over one tick by
/// more than η_A B_i: (a + √(a² + γ‖b‖⁴)) dt > η_A B_i, where
/// a + √(a² + γ‖b‖⁴) = ‖b‖ ‖δ‖ cos∠ ≈ 2a when a² ≫ γ‖b‖⁴, i.e. ‖δ‖ ≈ 2a/‖b‖.
#[must_use]
pub fn near_assumption1(a: f64, b: &Vec3, barrier: f64, gamma: f64, dt: f64) -> bool {
    if !(a > 0.0) || !(barrier > 0.0) {
        return false;
    }
    let b2 = b.norm_squared();
    let push = a + a.hypot(gamma.sqrt() * b2);
    push * dt > INDICATOR_FRACTION * barrier
}

/// δ bounded by (S2): ‖δ‖ ≤ min(η B / (‖b‖ dt), η κ ℓ / dt), where ℓ [m]
/// is the gap to the nearest sensed neighbour (d − r), ∞ when none is
/// within r0: one tick may change the velocity by at most η κ ℓ, what
/// closes a fraction η of the gap within the barrier's time constant 1/κ.
fn bounded(delta: Vec3, b: &Vec3, barrier: f64, dt: f64, gap: f64, kappa: f64) -> Vec3 {
    let bn = b.norm();
    let by_barrier = if bn > 0.0 && barrier > 0.0 { FOLLOW_FRACTION * barrier / (bn * dt) } else { f64::INFINITY };
    let cap = by_barrier.min(FOLLOW_FRACTION * kappa * gap.max(0.0) / dt);
    let norm = delta.norm();
    if norm > cap { delta * (cap / norm) } else { delta }
}

/// δ_i of agent i of `system` in its configured mode; the paper's is
/// `terms.delta` exactly.
#[inline]
pub(crate) fn mode_delta(
    system: &System,
    i: usize,
    perception: &Perception<'_>,
    u_nominal: &Vec3,
    barrier: &LocalBarrier,
    terms: &SafetyTerms,
) -> Vec3 {
    match system.safety.mode {
        SafetyMode::Paper => terms.delta,
        SafetyMode::Sampled => sampled_delta(system, i, perception, u_nominal, barrier, terms),
        // (G10): the sampled filter proposes; the guard disposes, once,
        // on the final û + δ (`System::applied`).
        SafetyMode::Guarded => sampled_delta(system, i, perception, u_nominal, barrier, terms),
    }
}

/// The sampled δ (S1)–(S5), over the command's hold (S9)–(S11),
/// returned as u − û.
fn sampled_delta(
    system: &System,
    i: usize,
    perception: &Perception<'_>,
    u_nominal: &Vec3,
    barrier: &LocalBarrier,
    terms: &SafetyTerms,
) -> Vec3 {
    let cfg = &system.safety;
    let (p, own) = (&system.params, &perception.own);
    let model = &system.agents[i].model;
    let hold = Hold::new(system, perception.neighbors);
    let target = hold.target(barrier.value);
    let score = |u: &Vec3| hold.score(system, i, own, u);
    // (S13): B_i above its all-clear level 1, the nominal alone meeting
    // (16) (a_i ≤ 0) and (S1) over the hold: no δ. The closed form's
    // γ-part is small there, but it grows as ‖b_i‖³ with B_i, and each
    // kick raises B_i: it feeds itself (docs/design.md §19).
    if barrier.value > 4.0 && terms.a <= 0.0 && score(u_nominal).value >= target {
        return Vec3::zeros();
    }
    let gap =
        hold.steps[0].iter().map(|nb| (own.p - nb.state.p).norm()).filter(|d| *d < p.r0).fold(f64::INFINITY, f64::min)
            - p.r;
    let span = hold.span(cfg.dt);
    let filtered = |base: Vec3| {
        let t = safety_terms(barrier, model, &own.p, &own.q, &base, p.kappa, p.gamma);
        (base, bounded(t.delta, &t.b, barrier.value, span, gap, p.kappa))
    };
    let first = bounded(terms.delta, &terms.b, barrier.value, span, gap, p.kappa);
    let mut families = vec![(*u_nominal, first), filtered(-cfg.brake_gain * own.q)];
    // (S11): to rest at the end of the hold, but no faster than the
    // barrier's time constant 1/κ.
    let stop_gain = (1.0 / span).min(p.kappa);
    if hold.is_long() && stop_gain > cfg.brake_gain {
        families.push(filtered(-stop_gain * own.q));
    }
    // (S5): the closed form, then the backups, each with δ scaled back
    // by halves to zero; the first that meets (S1), else the best.
    let mut best = (Score::NONE, *u_nominal + first);
    for (base, d) in families {
        for s in BACKTRACK {
            let u = base + d * s;
            let v = score(&u);
            if v.value >= target {
                return u - u_nominal;
            }
            if v > best.0 {
                best = (v, u);
            }
        }
    }
    best.1 - u_nominal
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_indicator_needs_a_positive_and_a_push_beyond_one_tick() {
        let b = Vec3::new(1e-3, 0.0, 0.0);
        // a > 0, 2a dt = 2·10 · 1e-3 = 0.02 > η_A B = 0.0005: flagged.
        assert!(near_assumption1(10.0, &b, 0.01, 0.1, 1e-3));
        // The same with a ≤ 0 is the ordinary regime.
        assert!(!near_assumption1(-10.0, &b, 0.01, 0.1, 1e-3));
        // A small push against a large barrier is followable.
        assert!(!near_assumption1(10.0, &b, 1.0, 0.1, 1e-3));
    }

    #[test]
    fn bounded_caps_the_norm_only_beyond_the_bound() {
        let b = Vec3::new(0.0, 2.0, 0.0);
        let d = Vec3::new(0.0, -1e6, 0.0);
        let capped = bounded(d, &b, 0.1, 1e-3, f64::INFINITY, 8.0);
        assert!((capped.norm() - FOLLOW_FRACTION * 0.1 / (2.0 * 1e-3)).abs() < 1e-9);
        // A 1 mm gap caps it harder: η κ ℓ / dt = 0.5 · 8 · 0.001 / 1e-3 = 4 < 25.
        assert!((bounded(d, &b, 0.1, 1e-3, 1e-3, 8.0).norm() - 4.0).abs() < 1e-9);
        let small = Vec3::new(0.0, -1.0, 0.0);
        assert_eq!(bounded(small, &b, 0.1, 1e-3, f64::INFINITY, 8.0), small);
    }

    /// (S13): far above the all-clear level (B_i > 4, the nominal meeting
    /// (16) and (S1)) sampled mode adds no δ where the paper's γ-part does;
    /// at a small B_i it keeps the closed form.
    #[test]
    fn no_delta_far_above_the_all_clear_level() {
        use crate::constraint::Constraint;
        use crate::dynamics::Model;
        use crate::math::AgentState;
        use crate::nominal::Nominal;
        use crate::params::BarrierParams;
        use crate::perception::{Neighbor, Perception};
        use crate::system::{AgentSpec, LinkMode};
        let spec = AgentSpec {
            model: Model::DoubleIntegrator,
            constraint: Constraint::Disc { radius: 10.0 },
            nominal: Nominal::Swap { k1: 0.01, k2: 0.2, target: Vec3::zeros() },
            offset: Vec3::zeros(),
            informed: false,
        };
        let mut system = System::new(2, BarrierParams::default(), vec![spec; 2], 0, vec![], LinkMode::Directed);
        system.safety = SafetyConfig { mode: SafetyMode::Sampled, ..SafetyConfig::default() };
        let mut paper = system.clone();
        paper.safety.mode = SafetyMode::Paper;
        let at = |gap: f64, speed: f64| {
            let own = AgentState::new(Vec3::zeros(), Vec3::new(-speed, 0.0, 0.0));
            let nb =
                [Neighbor { index: 1, state: AgentState::new(Vec3::new(gap, 0.0, 0.0), Vec3::new(speed, 0.0, 0.0)) }];
            let p = Perception { own, neighbors: &nb, leader: None, t: 0.0 };
            (system.control(0, &p, true).expect("finite"), paper.control(0, &p, true).expect("finite"))
        };
        // Separating fast inside r0: B_i far above 1, a_i < 0.
        let (s, p) = at(0.5, 3.0);
        assert!(s.barrier > 4.0 && s.a <= 0.0, "B {} a {}", s.barrier, s.a);
        assert!(p.delta.norm() > 0.0, "the paper's γ-part is not zero");
        assert_eq!(s.delta, Vec3::zeros());
        // Closing slowly: B_i below 1, the closed form (bounded) as before.
        let (s, p) = at(0.5, -0.1);
        assert!(s.barrier < 1.0, "B {}", s.barrier);
        assert_eq!(s.delta, p.delta);
    }

    #[test]
    fn modes_round_trip_their_names() {
        for m in SafetyMode::ALL {
            assert_eq!(SafetyMode::parse(m.name()), Some(m));
        }
        assert_eq!(SafetyMode::parse("continuous"), None);
    }
}
