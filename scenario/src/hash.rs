//! [`Scenario::hash`]: a 64-bit FNV-1a hash of a canonical byte encoding of
//! everything that determines a run, so two builds (other compilers, other
//! nalgebra versions) agree on it exactly when they would run the same thing.
//!
//! The encoding, in this order, with no padding:
//! - every `f64` as its IEEE-754 bits (`f64::to_bits`), 8 bytes little-endian;
//! - every count, index and length as a `u64`, 8 bytes little-endian;
//! - every `bool` as one byte (0 or 1);
//! - every enum as a one-byte variant tag (the variant's declaration order,
//!   from 0) followed by its fields;
//! - a user's registered model or nominal (tag 2, 3) as its key: the
//!   length of its UTF-8 text as a `u64`, then the bytes;
//! - every vector as its three components x, y, z; every list prefixed by
//!   its length; an `Option` as a tag 0 (none) or 1 (some) then the value.
//!
//! Fields: the system (dim, the nine barrier parameters ε, ε1, α, r, r0, R,
//! r1, γ, κ, the agents, N_o, the links, the link mode, then the safety
//! mode as a tag and the sample age as a count only when the mode is not
//! "paper" or the age not 0), the initial states,
//! the obstacles, the leader, the targets, duration, dt,
//! runaway_control_norm, the fallback and the brake gain, then, only when
//! some agent has one, the actuator bounds u_max (a list of options). The name, the
//! source path and the agents' programs are left out: they do not change
//! the problem being run. Each struct is
//! destructured without `..`, so a field added later fails to compile here
//! until it is encoded.

use safeswarm_control::constraint::Constraint;
use safeswarm_control::dynamics::{Model, QuadraticDrag};
use safeswarm_control::escape::Escape;
use safeswarm_control::nominal::Nominal;
use safeswarm_control::obstacle::ObstacleMotion;
use safeswarm_control::sampled::{SafetyConfig, SafetyMode};
use safeswarm_control::system::LinkMode;
use safeswarm_control::{AgentSpec, AgentState, BarrierParams, System, Vec3};

use super::file::Fallback;
use crate::scenario::{Leader, Scenario};

/// FNV-1a 64 offset basis.
const FNV_OFFSET: u64 = 0xcbf2_9ce4_8422_2325;
/// FNV-1a 64 prime.
const FNV_PRIME: u64 = 0x0100_0000_01b3;

/// The hash of `scenario`'s canonical encoding (see the module docs).
#[must_use]
pub fn scenario_hash(scenario: &Scenario) -> u64 {
    let mut e = Encoder::default();
    e.scenario(scenario);
    fnv1a(&e.bytes)
}

/// 64-bit FNV-1a over `bytes`.
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(FNV_OFFSET, |h, &b| (h ^ u64::from(b)).wrapping_mul(FNV_PRIME))
}

/// The canonical encoding, built field by field.
#[derive(Default)]
struct Encoder {
    bytes: Vec<u8>,
}

impl Encoder {
    fn real(&mut self, v: f64) {
        self.bytes.extend_from_slice(&v.to_bits().to_le_bytes());
    }

    fn count(&mut self, v: usize) {
        self.bytes.extend_from_slice(&(v as u64).to_le_bytes());
    }

    fn flag(&mut self, v: bool) {
        self.bytes.push(u8::from(v));
    }

    fn tag(&mut self, v: u8) {
        self.bytes.push(v);
    }

    fn vector(&mut self, v: &Vec3) {
        for x in v.iter() {
            self.real(*x);
        }
    }

    fn state(&mut self, x: &AgentState) {
        self.vector(&x.p);
        self.vector(&x.q);
    }

    fn scenario(&mut self, s: &Scenario) {
        let Scenario {
            name: _,
            source: _,
            system,
            initial,
            obstacles,
            leader,
            targets,
            duration,
            dt,
            runaway_control_norm,
            fallback,
            brake_gain,
            agent_bins: _,
            u_max,
        } = s;
        self.system(system);
        self.count(initial.len());
        initial.iter().for_each(|x| self.state(x));
        self.count(obstacles.len());
        obstacles.iter().for_each(|o| self.obstacle(o));
        self.leader(leader.as_ref());
        self.count(targets.len());
        for t in targets {
            self.tag(u8::from(t.is_some()));
            t.iter().for_each(|t| self.vector(t));
        }
        for v in [*duration, *dt, *runaway_control_norm] {
            self.real(v);
        }
        self.fallback(*fallback);
        self.real(*brake_gain);
        self.u_max(u_max);
    }

    /// The actuator bounds only when some agent has one, so every hash of
    /// a scenario without `u_max` stays what it was.
    fn u_max(&mut self, u_max: &[Option<f64>]) {
        if u_max.iter().any(Option::is_some) {
            self.count(u_max.len());
            for u in u_max {
                self.tag(u8::from(u.is_some()));
                u.iter().for_each(|u| self.real(*u));
            }
        }
    }

    fn system(&mut self, s: &System) {
        let System { dim, params, agents, n_obstacles, links, link_mode, safety, .. } = s;
        self.count(*dim);
        self.params(params);
        self.count(agents.len());
        agents.iter().for_each(|a| self.agent(a));
        self.count(*n_obstacles);
        self.count(links.len());
        for &(i, j) in links {
            self.count(i);
            self.count(j);
        }
        self.tag(match link_mode {
            LinkMode::Directed => 0,
            LinkMode::Undirected => 1,
        });
        self.safety(safety);
    }

    /// The safety config only when it is not the paper's default, so every
    /// paper-mode hash stays what it was; dt and the brake gain are encoded
    /// with the scenario.
    fn safety(&mut self, s: &SafetyConfig) {
        // The hold and the control in force are the agent's per-command
        // estimates (docs/design.md §18), never part of a scenario.
        let SafetyConfig { mode, dt: _, brake_gain: _, age_ticks, hold_ticks: _, u_in_force: _, escape, brake_accel } =
            *s;
        if mode != SafetyMode::Paper || age_ticks != 0 {
            self.tag(match mode {
                SafetyMode::Paper => 0,
                SafetyMode::Sampled => 1,
                // 2 is the escape's marker below.
                SafetyMode::Guarded => 3,
            });
            self.count(age_ticks as usize);
        }
        if mode == SafetyMode::Guarded {
            self.real(brake_accel);
        }
        if escape != Escape::None {
            // A marker no mode tag uses, so (paper, escape) ≠ (sampled, …).
            self.tag(2);
            self.tag(match escape {
                Escape::None => 0,
                Escape::RightHand => 1,
            });
        }
    }

    fn params(&mut self, p: &BarrierParams) {
        let BarrierParams { eps, eps1, alpha, r, r0, sensing_range, r1, gamma, kappa } = *p;
        for v in [eps, eps1, alpha, r, r0, sensing_range, r1, gamma, kappa] {
            self.real(v);
        }
    }

    fn agent(&mut self, a: &AgentSpec) {
        let AgentSpec { model, constraint, nominal, offset, informed } = a;
        self.model(model);
        self.constraint(constraint);
        self.nominal(nominal);
        self.vector(offset);
        self.flag(*informed);
    }

    fn model(&mut self, m: &Model) {
        match m {
            Model::DoubleIntegrator => self.tag(0),
            Model::QuadraticDrag(QuadraticDrag { drag, gain, gain_fade }) => {
                self.tag(1);
                [*drag, *gain, *gain_fade].into_iter().for_each(|v| self.real(v));
            }
            Model::Custom(c) => {
                self.tag(2);
                self.text(c.key);
            }
        }
    }

    /// A string: its length, then its UTF-8 bytes.
    fn text(&mut self, s: &str) {
        self.count(s.len());
        self.bytes.extend_from_slice(s.as_bytes());
    }

    fn constraint(&mut self, c: &Constraint) {
        match c {
            Constraint::Disc { radius } => {
                self.tag(0);
                self.real(*radius);
            }
            Constraint::HalfPlane { normal, offset } => {
                self.tag(1);
                self.vector(normal);
                self.real(*offset);
            }
            Constraint::None => self.tag(2),
        }
    }

    fn nominal(&mut self, n: &Nominal) {
        match n {
            Nominal::Swap { k1, k2, target } => {
                self.tag(0);
                self.real(*k1);
                self.real(*k2);
                self.vector(target);
            }
            Nominal::Flocking { consensus_gain, leader_gain } => {
                self.tag(1);
                self.real(*consensus_gain);
                self.real(*leader_gain);
            }
            Nominal::Formation { kp, kv, kd } => {
                self.tag(2);
                [*kp, *kv, *kd].into_iter().for_each(|v| self.real(v));
            }
            Nominal::Custom(c) => {
                self.tag(3);
                self.text(c.key);
            }
        }
    }

    fn obstacle(&mut self, o: &ObstacleMotion) {
        match o {
            ObstacleMotion::Static { p } => {
                self.tag(0);
                self.vector(p);
            }
            ObstacleMotion::ConstantVelocity { p0, v } => {
                self.tag(1);
                self.vector(p0);
                self.vector(v);
            }
            ObstacleMotion::Waypoints { points, speed, looped } => {
                self.tag(2);
                self.count(points.len());
                points.iter().for_each(|p| self.vector(p));
                self.real(*speed);
                self.flag(*looped);
            }
        }
    }

    fn leader(&mut self, l: Option<&Leader>) {
        self.tag(u8::from(l.is_some()));
        if let Some(Leader { initial, range_limited }) = l {
            self.state(initial);
            self.flag(*range_limited);
        }
    }

    fn fallback(&mut self, f: Fallback) {
        self.tag(match f {
            Fallback::Takeover => 0,
            Fallback::Safe => 1,
            Fallback::Brake => 2,
            Fallback::Hold => 3,
            Fallback::Stop => 4,
        });
    }
}
