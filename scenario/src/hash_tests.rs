//! [`Scenario::hash`]: pinned for one scenario (stable across runs and
//! builds), changed by every field that determines the run, unchanged by
//! the name and the source path.

use std::path::{Path, PathBuf};

use safeswarm_control::constraint::Constraint;
use safeswarm_control::dynamics::{Model, QuadraticDrag};
use safeswarm_control::nominal::Nominal;
use safeswarm_control::obstacle::ObstacleMotion;
use safeswarm_control::sampled::SafetyMode;
use safeswarm_control::system::LinkMode;
use safeswarm_control::{AgentState, Vec3};

use super::{Fallback, Leader, Scenario};

/// The two-agent scenario the validation tests mutate.
use super::tests::BASE;

/// [`BASE`] in the paper's mode, whose hash is pinned: BASE names no
/// mode, so it loads guarded (docs/design.md §21), which the mutations
/// below cover as one more mode.
fn base() -> Scenario {
    let mut s = Scenario::from_toml(Path::new("case.toml"), BASE).expect("valid");
    s.system.safety.mode = SafetyMode::Paper;
    s
}

/// [`BASE`]'s hash. An independent implementation of the layout documented
/// in [`super::hash`] (written from the docs, not from this code) gives the
/// same value; a change here is a change of the wire contract.
const BASE_HASH: u64 = 0x6f7f_57a8_4e65_6702;

#[test]
fn the_hash_is_pinned() {
    assert_eq!(base().hash(), BASE_HASH, "got {:#018x}", base().hash());
}

#[test]
fn name_and_source_do_not_change_the_hash() {
    let mut s = base();
    s.name = "other".into();
    s.source = PathBuf::from("elsewhere/other.toml");
    assert_eq!(s.hash(), BASE_HASH);
}

type Mutation = (&'static str, fn(&mut Scenario));

/// One mutation per encoded field (and per enum variant).
const MUTATIONS: &[Mutation] = &[
    ("dim", |s| s.system.dim = 3),
    ("eps", |s| s.system.params.eps = 1.5),
    ("eps1", |s| s.system.params.eps1 = 1.5),
    ("alpha", |s| s.system.params.alpha = 1.5),
    ("r", |s| s.system.params.r = 0.25),
    ("r0", |s| s.system.params.r0 = 1.1),
    ("R", |s| s.system.params.sensing_range = 2.1),
    ("r1", |s| s.system.params.r1 = 2.4),
    ("gamma", |s| s.system.params.gamma = 0.2),
    ("kappa", |s| s.system.params.kappa = 7.0),
    ("agent removed", |s| {
        s.system.agents.pop();
    }),
    ("model", |s| s.system.agents[0].model = Model::QuadraticDrag(QuadraticDrag::default())),
    ("drag", |s| {
        s.system.agents[0].model = Model::QuadraticDrag(QuadraticDrag { drag: 0.3, ..QuadraticDrag::default() });
    }),
    ("constraint radius", |s| s.system.agents[0].constraint = Constraint::Disc { radius: 3.5 }),
    ("half plane", |s| {
        s.system.agents[0].constraint = Constraint::HalfPlane { normal: Vec3::x(), offset: 3.0 };
    }),
    ("no constraint", |s| s.system.agents[0].constraint = Constraint::None),
    ("swap target", |s| {
        s.system.agents[0].nominal = Nominal::Swap { k1: 1.0, k2: 1.0, target: Vec3::new(1.0, 0.1, 0.0) };
    }),
    ("flocking", |s| s.system.agents[0].nominal = Nominal::Flocking { consensus_gain: 1.0, leader_gain: 1.0 }),
    ("formation", |s| s.system.agents[0].nominal = Nominal::Formation { kp: 1.0, kv: 1.0, kd: 1.0 }),
    ("offset", |s| s.system.agents[1].offset = Vec3::new(0.0, 0.5, 0.0)),
    ("informed", |s| s.system.agents[1].informed = true),
    ("obstacle count", |s| s.system.n_obstacles = 2),
    ("link", |s| s.system.links.push((0, 1))),
    ("link mode", |s| s.system.link_mode = LinkMode::Undirected),
    ("initial p", |s| s.initial[0].p.x = -1.01),
    ("initial q", |s| s.initial[1].q.y = 0.01),
    ("obstacle p", |s| s.obstacles[0] = ObstacleMotion::Static { p: Vec3::new(0.0, 1.6, 0.0) }),
    ("moving obstacle", |s| {
        s.obstacles[0] = ObstacleMotion::ConstantVelocity { p0: Vec3::new(0.0, 1.5, 0.0), v: Vec3::zeros() };
    }),
    ("waypoints", |s| {
        let points = vec![Vec3::new(0.0, 1.5, 0.0), Vec3::new(1.0, 1.5, 0.0)];
        s.obstacles[0] = ObstacleMotion::Waypoints { points, speed: 1.0, looped: false };
    }),
    ("leader", |s| s.leader = Some(Leader { initial: AgentState::default(), range_limited: false })),
    ("leader range", |s| s.leader = Some(Leader { initial: AgentState::default(), range_limited: true })),
    ("target", |s| s.targets[0] = Some(Vec3::new(1.0, 0.0, 0.1))),
    ("no target", |s| s.targets[0] = None),
    ("duration", |s| s.duration = 2.0),
    ("dt", |s| s.dt = 0.002),
    ("runaway", |s| s.runaway_control_norm = 1e5),
    ("fallback safe", |s| s.fallback = Fallback::Safe),
    ("fallback brake", |s| s.fallback = Fallback::Brake),
    ("fallback hold", |s| s.fallback = Fallback::Hold),
    ("fallback stop", |s| s.fallback = Fallback::Stop),
    ("brake gain", |s| s.brake_gain = 3.0),
    ("safety mode sampled", |s| s.system.safety.mode = SafetyMode::Sampled),
    ("safety mode guarded", |s| s.system.safety.mode = SafetyMode::Guarded),
    ("guarded brake accel", |s| {
        s.system.safety.mode = SafetyMode::Guarded;
        s.system.safety.brake_accel = 4.0;
    }),
    ("escape right-hand", |s| s.system.safety.escape = safeswarm_control::escape::Escape::RightHand),
    ("sample age", |s| s.system.safety.age_ticks = 3),
    ("u_max agent 0", |s| s.u_max[0] = Some(5.0)),
    ("u_max agent 0 other value", |s| s.u_max[0] = Some(6.0)),
];

#[test]
fn every_field_changes_the_hash() {
    let mut seen = vec![("base", BASE_HASH)];
    for (what, mutate) in MUTATIONS {
        let mut s = base();
        mutate(&mut s);
        let h = s.hash();
        if let Some((other, _)) = seen.iter().find(|(_, seen)| *seen == h) {
            panic!("mutating {what} gives the same hash as {other} ({h:#018x})");
        }
        seen.push((what, h));
    }
}
