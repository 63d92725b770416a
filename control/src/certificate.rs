//! The global certificate of §4 in log form (docs/design.md §9):
//!
//! ```text
//! H(x) = Π_i ( h_i⁰ Π_{j ∈ V_o, j > i} z_ij¹ ) × Π_{(i,j) ∈ E(0)} z̄_ij¹     (23), (45)
//! d(ln H)/dt = Σ_factors ḟ / f        (each factor's total derivative, both ends moving)
//! Ḣ > −κ N H   ⇔   d(ln H)/dt + κ N > 0                                   (11) with α(τ) = κNτ
//! ```
//!
//! computed from ground truth: every state and the accelerations produced by
//! the controls actually applied. Pairs at d ≥ r0 contribute the constant
//! ln(α ε1) and no rate.

use rayon::prelude::*;

use crate::factor::{self, Factor};
use crate::math::{AgentState, Vec3};
use crate::neighbors::Grid;
use crate::system::System;

/// Which factor of H.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FactorId {
    /// h_i⁰.
    Individual {
        /// Agent i.
        agent: usize,
    },
    /// z_ij¹, j in V_o (j ≥ N is an obstacle).
    Collision {
        /// Agent i.
        i: usize,
        /// Agent or obstacle j.
        j: usize,
    },
    /// z̄_ij¹ for (i, j) ∈ E(0).
    Link {
        /// First index.
        i: usize,
        /// Second index.
        j: usize,
    },
}

/// The certificate at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Certificate {
    /// ln H, or `None` when some factor is ≤ 0 (the state left C_ij).
    pub ln_h: Option<f64>,
    /// d(ln H)/dt, when ln H is defined.
    pub rate: Option<f64>,
    /// d(ln H)/dt + κ N: the certificate holds iff it is > 0.
    pub margin: Option<f64>,
    /// The first factor found ≤ 0, if any.
    pub broken: Option<FactorId>,
    /// Pairs (agent–agent and agent–obstacle) with d < r0.
    pub near_pairs: usize,
}

/// Fewest agents a worker takes at a time in [`certificate_on`].
const MIN_AGENTS_PER_JOB: usize = 32;

/// Scratch space reused across ticks.
#[derive(Debug, Clone)]
pub struct CertificateScratch {
    /// The grid of [`certificate`] (a caller with its own passes it to
    /// [`certificate_in`] instead).
    grid: Grid,
    /// Per agent i, its collision terms (the parallel form).
    terms: Vec<Vec<Term>>,
}

impl CertificateScratch {
    /// Scratch for a system.
    #[must_use]
    pub fn new(system: &System) -> Self {
        Self { grid: Grid::new(system.params.sensing_range, system.dim == 2), terms: Vec::new() }
    }
}

/// One factor f's share of ln H and of its rate (ln f, ḟ / f), or its id
/// when f ≤ 0.
#[derive(Debug, Clone, Copy)]
enum Term {
    Defined { ln: f64, rate: f64 },
    Broken(FactorId),
}

impl Term {
    /// Factor `id` of value f and rate ḟ.
    fn of(id: FactorId, f: &Factor, rate: f64) -> Self {
        if f.value > 0.0 && f.level > 0.0 {
            Term::Defined { ln: f.value.ln(), rate: rate / f.value }
        } else {
            Term::Broken(id)
        }
    }
}

struct Sum {
    ln: f64,
    rate: f64,
    broken: Option<FactorId>,
}

impl Sum {
    fn add(&mut self, id: FactorId, f: &Factor, rate: f64) {
        self.push(Term::of(id, f, rate));
    }

    /// Adds the terms in order (the sums are not associative: the order is
    /// the result's).
    fn push(&mut self, term: Term) {
        match term {
            Term::Defined { ln, rate } => {
                self.ln += ln;
                self.rate += rate;
            }
            Term::Broken(id) => {
                if self.broken.is_none() {
                    self.broken = Some(id);
                }
            }
        }
    }
}

/// Agent i's collision factors z_ij¹ with every j > i within r0, in the
/// grid's order, into `visit`.
fn collisions_of(
    system: &System,
    (states, accelerations): (&[AgentState], &[Vec3]),
    grid: &Grid,
    i: usize,
    mut visit: impl FnMut(Term),
) {
    let p = &system.params;
    let (si, ai) = (&states[i], &accelerations[i]);
    grid.for_each_near(i, p.r0, |j, _| {
        if j <= i {
            return;
        }
        let v = si.q - states[j].q;
        let f = factor::collision(p, &(si.p - states[j].p), &v);
        visit(Term::of(FactorId::Collision { i, j }, &f, factor::pair_rate(&f, &v, &(ai - accelerations[j]))));
    });
}

/// Evaluates H's log, its rate and the margin. `states` holds the agents then
/// the obstacles (V_o order); `accelerations` the q̇ of each (zero for
/// obstacles moving at constant velocity).
#[must_use]
pub fn certificate(
    system: &System,
    states: &[AgentState],
    accelerations: &[Vec3],
    scratch: &mut CertificateScratch,
) -> Certificate {
    scratch.grid.rebuild(states.iter().map(|s| s.p));
    let CertificateScratch { grid, terms } = scratch;
    certificate_by(system, (states, accelerations), (grid, terms), None)
}

/// [`certificate`] over `grid`, a grid of `states` (V_o order, cell side R,
/// as [`CertificateScratch::new`] makes: the pairs are summed in its visit
/// order, and the sums are not associative) the caller already built and
/// may have tabulated, with the pair factors of the agents computed
/// on `pool` if given and summed in agent order: the same bits as
/// [`certificate`].
#[must_use]
pub fn certificate_in(
    pool: Option<&rayon::ThreadPool>,
    system: &System,
    (states, accelerations): (&[AgentState], &[Vec3]),
    grid: &Grid,
    scratch: &mut CertificateScratch,
) -> Certificate {
    debug_assert_eq!(grid.points().len(), states.len());
    certificate_by(system, (states, accelerations), (grid, &mut scratch.terms), pool)
}

/// Every collision term of every agent into `sum`, on `pool` if given;
/// returns how many there were (the pairs with d < r0).
fn collisions(
    system: &System,
    truth: (&[AgentState], &[Vec3]),
    (grid, terms): (&Grid, &mut Vec<Vec<Term>>),
    pool: Option<&rayon::ThreadPool>,
    sum: &mut Sum,
) -> usize {
    let n = system.n_agents();
    let mut near = 0usize;
    let Some(pool) = pool else {
        for i in 0..n {
            collisions_of(system, truth, grid, i, |t| {
                near += 1;
                sum.push(t);
            });
        }
        return near;
    };
    terms.resize_with(n, Vec::new);
    pool.install(|| {
        terms.par_iter_mut().enumerate().with_min_len(MIN_AGENTS_PER_JOB).for_each(|(i, terms)| {
            terms.clear();
            collisions_of(system, truth, grid, i, |t| terms.push(t));
        });
    });
    for terms in &terms[..n] {
        near += terms.len();
        terms.iter().for_each(|t| sum.push(*t));
    }
    near
}

/// The certificate over `grid` (built over `states`), its pair factors on
/// `pool` if given.
fn certificate_by(
    system: &System,
    (states, accelerations): (&[AgentState], &[Vec3]),
    grid: (&Grid, &mut Vec<Vec<Term>>),
    pool: Option<&rayon::ThreadPool>,
) -> Certificate {
    let p = &system.params;
    let n = system.n_agents();
    let total = n + system.n_obstacles;
    debug_assert_eq!(states.len(), total);
    let mut sum = Sum { ln: 0.0, rate: 0.0, broken: None };
    for i in 0..n {
        let f = system.individual_factor(i, &states[i]);
        sum.add(FactorId::Individual { agent: i }, &f, f.d_dp.dot(&states[i].q) + f.d_dq.dot(&accelerations[i]));
    }
    let near = collisions(system, (states, accelerations), grid, pool, &mut sum);
    let pairs = n * n.saturating_sub(1) / 2 + n * system.n_obstacles;
    let far = pairs - near;
    if far > 0 {
        sum.ln += (far as f64) * p.far_factor().ln();
    }
    for &(i, j) in &system.links {
        if i >= total || j >= total {
            continue;
        }
        let v = states[i].q - states[j].q;
        let f = factor::link(p, &(states[i].p - states[j].p), &v);
        sum.add(FactorId::Link { i, j }, &f, factor::pair_rate(&f, &v, &(accelerations[i] - accelerations[j])));
    }
    let kn = p.kappa * n as f64;
    match sum.broken {
        None => Certificate {
            ln_h: Some(sum.ln),
            rate: Some(sum.rate),
            margin: Some(sum.rate + kn),
            broken: None,
            near_pairs: near,
        },
        Some(id) => Certificate { ln_h: None, rate: None, margin: None, broken: Some(id), near_pairs: near },
    }
}

/// The sampled-time form of (11): ln H(t+dt) − ln H(t) + κ N dt, which must
/// stay ≥ 0. `None` when either value is undefined.
#[must_use]
pub fn discrete_margin(
    ln_h_before: Option<f64>,
    ln_h_after: Option<f64>,
    kappa: f64,
    n_agents: usize,
    dt: f64,
) -> Option<f64> {
    Some(ln_h_after? - ln_h_before? + kappa * n_agents as f64 * dt)
}
