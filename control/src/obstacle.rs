//! Obstacle motion, owned by the world: static, constant velocity, or a
//! waypoint path at constant speed. Obstacles are indexed after the agents
//! (§2) and carry their velocity q_j into z¹ (docs/design.md §1: moving ones have q_j ≠ 0).

use crate::math::{AgentState, Vec3};

/// How an obstacle moves. Its acceleration is zero except at waypoint
/// corners, where the velocity turns instantaneously.
#[derive(Debug, Clone, PartialEq)]
pub enum ObstacleMotion {
    /// At rest at `p` (the paper's obstacles).
    Static {
        /// Position [m].
        p: Vec3,
    },
    /// p(t) = p0 + v t.
    ConstantVelocity {
        /// Position at t = 0 [m].
        p0: Vec3,
        /// Velocity [m/s].
        v: Vec3,
    },
    /// Along the polyline `points` at `speed` [m/s], from the first point at
    /// t = 0; `looped` returns to the first point and repeats, otherwise the
    /// obstacle stops at the last point.
    Waypoints {
        /// At least two points [m].
        points: Vec<Vec3>,
        /// Speed along the path [m/s] (> 0).
        speed: f64,
        /// Repeat the closed path forever.
        looped: bool,
    },
}

impl ObstacleMotion {
    /// The obstacle's position and velocity at time `t` [s].
    #[must_use]
    pub fn state_at(&self, t: f64) -> AgentState {
        match self {
            ObstacleMotion::Static { p } => AgentState::new(*p, Vec3::zeros()),
            ObstacleMotion::ConstantVelocity { p0, v } => AgentState::new(p0 + v * t, *v),
            ObstacleMotion::Waypoints { points, speed, looped } => waypoint_state(points, *speed, *looped, t),
        }
    }
}

fn waypoint_state(points: &[Vec3], speed: f64, looped: bool, t: f64) -> AgentState {
    let n = points.len();
    if n < 2 {
        return AgentState::new(points.first().copied().unwrap_or_default(), Vec3::zeros());
    }
    let segments = if looped { n } else { n - 1 };
    let seg = |k: usize| (points[k], points[(k + 1) % n]);
    let total: f64 = (0..segments).map(|k| (seg(k).1 - seg(k).0).norm()).sum();
    let mut s = (speed * t).max(0.0);
    if looped && total > 0.0 {
        s %= total;
    } else if s >= total {
        return AgentState::new(points[n - 1], Vec3::zeros());
    }
    for k in 0..segments {
        let (a, b) = seg(k);
        let len = (b - a).norm();
        if s < len && len > 0.0 {
            let dir = (b - a) / len;
            return AgentState::new(a + dir * s, dir * speed);
        }
        s -= len;
    }
    AgentState::new(points[segments % n], Vec3::zeros())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn waypoints_move_at_speed_and_loop() {
        let m = ObstacleMotion::Waypoints {
            points: vec![Vec3::new(0.0, 0.0, 0.0), Vec3::new(2.0, 0.0, 0.0), Vec3::new(2.0, 2.0, 0.0)],
            speed: 1.0,
            looped: true,
        };
        let s = m.state_at(1.0);
        assert!((s.p - Vec3::new(1.0, 0.0, 0.0)).norm() < 1e-12);
        assert!((s.q - Vec3::new(1.0, 0.0, 0.0)).norm() < 1e-12);
        let s = m.state_at(3.0);
        assert!((s.p - Vec3::new(2.0, 1.0, 0.0)).norm() < 1e-12);
        let period = 4.0 + 8f64.sqrt();
        let s = m.state_at(period + 1.0);
        assert!((s.p - Vec3::new(1.0, 0.0, 0.0)).norm() < 1e-9);
    }

    #[test]
    fn open_path_stops_at_the_end() {
        let m = ObstacleMotion::Waypoints {
            points: vec![Vec3::zeros(), Vec3::new(0.0, 1.0, 0.0)],
            speed: 0.5,
            looped: false,
        };
        let s = m.state_at(10.0);
        assert_eq!(s.p, Vec3::new(0.0, 1.0, 0.0));
        assert_eq!(s.q, Vec3::zeros());
    }
}
