//! A learning agent's observation: only what it senses within R, by the
//! runtime's one sensing rule (`perception::perceive`, at most 64 nearest).
//! Row of agent i (dim = 2 or 3 coordinates per vector):
//! `[p_i, q_i, g_i − p_i, then k slots of (p_j − p_i, q_j − q_i, kind_j)]`,
//! where g_i is its swap target, else the virtual leader when the agent
//! senses it (informed, and within R if range-limited), and the goal slot is
//! zeros when it knows neither;
//! the k nearest sensed bodies by distance (ties by index), kind 1 for an
//! agent, −1 for an obstacle, and a slot of zeros (kind 0) when fewer than
//! k are sensed.

use safeswarm_control::neighbors::Grid;
use safeswarm_control::perception::{Scene, perceive};
use safeswarm_control::{AgentState, Neighbor, Vec3};
use safeswarm_scenario::Scenario;
use safeswarm_scenario::capacity::MAX_NEIGHBORS;

/// The observation's layout: how many sensed bodies each row carries.
#[derive(Debug, Clone, Copy)]
pub struct Observer {
    /// k, the nearest sensed bodies kept (default 8 in `safeswarm.env`).
    pub k: usize,
    /// Position dimension (2 or 3).
    pub dim: usize,
}

impl Observer {
    /// Entries per agent: 3·dim + k·(2·dim + 1).
    #[must_use]
    pub fn obs_dim(&self) -> usize {
        3 * self.dim + self.k * (2 * self.dim + 1)
    }

    /// Every agent's row at states `all` (agents then obstacles), time t [s].
    pub fn observe(&self, sc: &Scenario, all: &[AgentState], grid: &Grid, t: f64, out: &mut [f64]) {
        let (d, w) = (self.dim, self.obs_dim());
        let mut nbs: Vec<Neighbor> = Vec::with_capacity(MAX_NEIGHBORS);
        let leader = sc.leader_signal(sc.leader.map(|l| l.state_at(t)));
        let scene = Scene { states: all, grid, leader, t, capacity: MAX_NEIGHBORS };
        out.fill(0.0);
        for i in 0..sc.system.n_agents() {
            let row = &mut out[i * w..(i + 1) * w];
            let own = all[i];
            put(&mut row[..d], &own.p, d);
            put(&mut row[d..2 * d], &own.q, d);
            let sensed_leader = perceive(&sc.system, i, &scene, &mut nbs).0.leader;
            if let Some(goal) = sc.targets.get(i).copied().flatten().or(sensed_leader.map(|l| l.p)) {
                put(&mut row[2 * d..3 * d], &(goal - own.p), d);
            }
            nbs.sort_by(|a, b| {
                let (da, db) = ((a.state.p - own.p).norm(), (b.state.p - own.p).norm());
                da.total_cmp(&db).then(a.index.cmp(&b.index))
            });
            let n_agents = sc.system.n_agents();
            for (slot, nb) in row[3 * d..].chunks_exact_mut(2 * d + 1).zip(&nbs) {
                put(&mut slot[..d], &(nb.state.p - own.p), d);
                put(&mut slot[d..2 * d], &(nb.state.q - own.q), d);
                slot[2 * d] = if (nb.index as usize) < n_agents { 1.0 } else { -1.0 };
            }
        }
    }
}

fn put(dst: &mut [f64], v: &Vec3, dim: usize) {
    dst.copy_from_slice(&v.as_slice()[..dim]);
}

/// Agent i's goal at time t [m]: its swap target; else the virtual
/// leader's position (flocking, formations); else the origin.
#[must_use]
pub fn goal_of(sc: &Scenario, i: usize, t: f64) -> Vec3 {
    match (sc.targets.get(i).copied().flatten(), sc.leader) {
        (Some(target), _) => target,
        (None, Some(leader)) => leader.state_at(t).p,
        (None, None) => Vec3::zeros(),
    }
}
