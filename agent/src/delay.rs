//! The injected compute delay of a stress run (`world stress --delay-us D
//! --jitter-us J`): a fixed part plus jitter from a stated distribution,
//! seeded per agent so a run is reproducible.

use std::time::Duration;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use safeswarm_wire::messages::JitterKind;
use safeswarm_wire::run_info::Injection;

/// Most jitter drawn, as a multiple of the scale J (caps the Pareto tail).
pub const JITTER_CAP: f64 = 100.0;

/// Draws agent i's delay each tick.
#[derive(Debug, Clone)]
pub struct Delay {
    injection: Injection,
    rng: ChaCha8Rng,
}

impl Delay {
    /// Agent `agent`'s delay: its generator is seeded with seed + agent.
    #[must_use]
    pub fn new(injection: Injection, agent: usize) -> Self {
        Self { injection, rng: ChaCha8Rng::seed_from_u64(injection.seed.wrapping_add(agent as u64)) }
    }

    /// Nothing is injected.
    #[must_use]
    pub fn is_zero(&self) -> bool {
        !(self.injection.delay_us > 0.0) && !(self.injection.jitter_us > 0.0)
    }

    /// The next delay [µs]: D + X, X ~ U[0, J] or X ~ Pareto(shape 2, scale
    /// J/2) (mean J, variance unbounded), X ≤ 100 J.
    pub fn next_us(&mut self) -> f64 {
        let j = self.injection.jitter_us.max(0.0);
        let x = if j > 0.0 {
            let u: f64 = self.rng.random();
            match self.injection.jitter {
                JitterKind::Uniform => u * j,
                // Inverse CDF of Pareto(α = 2, x_m = J/2): x_m / sqrt(1 − u).
                JitterKind::Pareto => ((j / 2.0) / (1.0 - u).sqrt()).min(JITTER_CAP * j),
            }
        } else {
            0.0
        };
        self.injection.delay_us.max(0.0) + x
    }

    /// Sleeps the next delay (a sleep, not a spin: the other agents need the
    /// cores).
    pub fn apply(&mut self) {
        if self.is_zero() {
            return;
        }
        std::thread::sleep(Duration::from_secs_f64(self.next_us() * 1e-6));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn draws(kind: JitterKind, seed: u64) -> Vec<f64> {
        let inj = Injection { delay_us: 10.0, jitter_us: 100.0, jitter: kind, seed };
        let mut d = Delay::new(inj, 3);
        (0..20_000).map(|_| d.next_us()).collect()
    }

    #[test]
    fn seeded_and_reproducible() {
        assert_eq!(draws(JitterKind::Pareto, 1), draws(JitterKind::Pareto, 1));
        assert_ne!(draws(JitterKind::Pareto, 1), draws(JitterKind::Pareto, 2));
    }

    #[test]
    fn uniform_lies_in_its_range_with_the_right_mean() {
        let v = draws(JitterKind::Uniform, 5);
        assert!(v.iter().all(|&x| (10.0..=110.0).contains(&x)));
        let mean = v.iter().sum::<f64>() / v.len() as f64;
        assert!((mean - 60.0).abs() < 2.0, "mean {mean}");
    }

    #[test]
    fn pareto_has_mean_j_and_a_heavy_capped_tail() {
        let v = draws(JitterKind::Pareto, 5);
        assert!(v.iter().all(|&x| (10.0 + 50.0 - 1e-9..=10.0 + 100.0 * 100.0).contains(&x)));
        let max = v.iter().copied().fold(0.0, f64::max);
        assert!(max > 10.0 + 1000.0, "tail too light: max {max}");
    }

    #[test]
    fn zero_injects_nothing() {
        let mut d = Delay::new(Injection::default(), 0);
        assert!(d.is_zero());
        assert_eq!(d.next_us(), 0.0);
    }
}
