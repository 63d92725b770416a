//! The adversarial nominal controllers (docs/falsify.md §2): each is a
//! pure function of the agent's own state, what it senses, the time of
//! its sample and the run's seed, so it is distributed (no agent reads
//! another's command) and deterministic (no shared random state). The
//! configured safety mode filters whatever they return.

use safeswarm_control::nominal::NominalInput;
use safeswarm_control::{AgentState, Neighbor, Vec3};

use super::draw::{direction, mix};
use super::spec::{Adversary, Kind};

/// Salt of the `random` kind's draws.
const SALT_RANDOM: u64 = 0x72616e64;
/// Salt of the `noise` kind's draws.
const SALT_NOISE: u64 = 0x6e6f6973;
/// Salt of the fallback direction of `away` at the goal.
const SALT_AWAY: u64 = 0x61776179;
/// Below this length [m or m/s²] a direction is undefined.
const TINY: f64 = 1e-9;

/// What an agent knows of itself besides its sensing.
#[derive(Debug, Clone, Copy)]
pub struct Agent {
    /// Its index i.
    pub index: usize,
    /// Its goal p_i* [m], if it has one.
    pub target: Option<Vec3>,
    /// The position dimension (2 or 3).
    pub dim: usize,
}

/// What the agent's sample holds: the part of the controller's
/// [`NominalInput`] an adversary reads.
#[derive(Debug, Clone, Copy)]
pub struct View<'a> {
    /// Its own state x_i.
    pub own: &'a AgentState,
    /// What it senses within R (agents have index < `n_agents`).
    pub neighbors: &'a [Neighbor],
    /// N.
    pub n_agents: usize,
    /// The sample's time t [s].
    pub t: f64,
}

impl<'a> View<'a> {
    /// The view of a controller's input.
    #[must_use]
    pub fn of(input: &NominalInput<'a>) -> Self {
        Self { own: input.own, neighbors: input.neighbors, n_agents: input.n_agents, t: input.t }
    }
}

impl Adversary {
    /// û_i [m/s²] of `agent` from its sample; `own()` is the scenario's
    /// own nominal at the same sample (called at most once).
    #[must_use]
    pub fn nominal(&self, agent: &Agent, view: &View<'_>, own: impl FnOnce() -> Vec3) -> Vec3 {
        let draw = |salt: u64| {
            let segment = (view.t / self.hold).floor().max(0.0) as u64;
            direction(mix(&[self.seed, agent.index as u64, segment, salt]), agent.dim)
        };
        match self.kind {
            Kind::Own => own(),
            Kind::Random => draw(SALT_RANDOM) * self.mag,
            Kind::Noise => own() + draw(SALT_NOISE) * self.mag,
            Kind::Away => {
                let away = -goal_direction(agent, view, own);
                let fallback = || direction(mix(&[self.seed, agent.index as u64, SALT_AWAY]), agent.dim);
                unit_or(away, fallback) * self.mag
            }
            Kind::Rush => unit_or(goal_direction(agent, view, own), Vec3::zeros) * self.mag,
            Kind::Chase => {
                let towards = nearest_agent(view).map(|p| p - view.own.p);
                unit_or(towards.unwrap_or_else(|| goal_direction(agent, view, own)), Vec3::zeros) * self.mag
            }
            Kind::BangBang => {
                let g = goal_direction(agent, view, own);
                let signs = g.map(|c| {
                    if c > TINY {
                        1.0
                    } else if c < -TINY {
                        -1.0
                    } else {
                        0.0
                    }
                });
                unit_or(signs, Vec3::zeros) * self.mag
            }
        }
    }
}

/// The way to the agent's goal: p_i* − p_i, or without a goal its own
/// nominal's direction.
fn goal_direction(agent: &Agent, view: &View<'_>, own: impl FnOnce() -> Vec3) -> Vec3 {
    match agent.target {
        Some(goal) => goal - view.own.p,
        None => own(),
    }
}

/// The position of the nearest sensed agent (not an obstacle), if any.
fn nearest_agent(view: &View<'_>) -> Option<Vec3> {
    view.neighbors
        .iter()
        .filter(|n| (n.index as usize) < view.n_agents)
        .map(|n| n.state.p)
        .min_by(|a, b| (a - view.own.p).norm().total_cmp(&(b - view.own.p).norm()))
}

/// `v` normalised, or `fallback()` when it is too short to have a direction.
fn unit_or(v: Vec3, fallback: impl FnOnce() -> Vec3) -> Vec3 {
    let n = v.norm();
    if n > TINY { v / n } else { fallback() }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::falsify::spec::parse;

    const GOAL: Vec3 = Vec3::new(2.0, 0.0, 0.0);

    /// The swap nominal (43) with k1 = k2 = 1 towards [`GOAL`].
    fn swap(own: &AgentState) -> Vec3 {
        -(own.p - GOAL) - own.q
    }

    fn view<'a>(own: &'a AgentState, neighbors: &'a [Neighbor], t: f64) -> View<'a> {
        View { own, neighbors, n_agents: 3, t }
    }

    const AGENT: Agent = Agent { index: 1, target: Some(GOAL), dim: 2 };

    #[test]
    fn the_same_inputs_give_the_same_command_and_the_magnitude_is_kept() {
        let own = AgentState::new(Vec3::new(0.0, 0.5, 0.0), Vec3::new(0.1, 0.0, 0.0));
        let neighbors = [
            Neighbor { index: 0, state: AgentState::new(Vec3::new(1.0, 1.0, 0.0), Vec3::zeros()) },
            Neighbor { index: 3, state: AgentState::new(Vec3::new(0.0, 0.6, 0.0), Vec3::zeros()) },
        ];
        for kind in Kind::ALL {
            let spec = if kind.has_magnitude() { format!("{}:mag=17:seed=9", kind.name()) } else { "own".into() };
            let a = parse(&spec).unwrap_or_else(|e| panic!("{e}"));
            for t in [0.0, 0.15, 0.35, 3.0] {
                let v = view(&own, &neighbors, t);
                let u = a.nominal(&AGENT, &v, || swap(&own));
                assert_eq!(u, a.nominal(&AGENT, &v, || swap(&own)), "{kind:?} at {t}");
                assert_eq!(u.z, 0.0, "{kind:?}: a 2-D agent's command stays in the plane");
                let push = if kind == Kind::Noise { (u - swap(&own)).norm() } else { u.norm() };
                match kind {
                    Kind::Own => assert_eq!(u, swap(&own)),
                    _ => assert!((push - 17.0).abs() < 1e-9, "{kind:?}: ‖u‖ = {push}"),
                }
            }
        }
    }

    #[test]
    fn each_kind_points_where_it_says() {
        let own = AgentState::new(Vec3::new(0.0, 0.5, 0.0), Vec3::zeros());
        let other = [Neighbor { index: 2, state: AgentState::new(Vec3::new(0.0, 1.5, 0.0), Vec3::zeros()) }];
        let u = |spec: &str| parse(spec).map(|a| a.nominal(&AGENT, &view(&own, &other, 0.0), || swap(&own))).ok();
        let goal = Vec3::new(2.0, -0.5, 0.0).normalize();
        assert!(u("rush:mag=2").is_some_and(|v| (v - goal * 2.0).norm() < 1e-12));
        assert!(u("away:mag=2").is_some_and(|v| (v + goal * 2.0).norm() < 1e-12));
        assert!(u("chase:mag=2").is_some_and(|v| (v - Vec3::new(0.0, 2.0, 0.0)).norm() < 1e-12));
        let bang = Vec3::new(1.0, -1.0, 0.0).normalize() * 2.0;
        assert!(u("bangbang:mag=2").is_some_and(|v| (v - bang).norm() < 1e-12));
    }

    #[test]
    fn a_random_direction_holds_for_its_segment_and_differs_per_agent() {
        let own = AgentState::new(Vec3::zeros(), Vec3::zeros());
        let a = parse("random:mag=1:seed=4:hold=0.2").unwrap_or_else(|e| panic!("{e}"));
        let at = |i: usize, t: f64| a.nominal(&Agent { index: i, ..AGENT }, &view(&own, &[], t), Vec3::zeros);
        assert_eq!(at(0, 0.01), at(0, 0.19));
        assert_ne!(at(0, 0.19), at(0, 0.21));
        assert_ne!(at(0, 0.01), at(1, 0.01));
        let three = a.nominal(&Agent { dim: 3, ..AGENT }, &view(&own, &[], 0.0), Vec3::zeros);
        assert!((three.norm() - 1.0).abs() < 1e-12);
    }
}
