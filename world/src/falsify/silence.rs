//! Silences: the late replies of a real-time run (docs/falsify.md §3,
//! "Silences"). A real-time world keeps an agent's last command in force
//! until its next one lands (docs/design.md §20, (S16)); an agent that
//! misses ticks has its command held longer than it was computed for. The
//! falsifier models that: agent i, having answered at tick k, stays silent
//! for the next L ticks with probability [`SILENCE_RATE`], L uniform in
//! [1, longest], drawn from a hash of (seed, i, k) alone, so a run is the
//! same on any thread. Its command of tick k stays in force through the
//! silence, and the world's held-command stages act on it as on an agent
//! process's.

use super::draw::{mix, unit};
use super::source::ticks_of_ms;

/// The chance that an agent falls silent after one of its answers (0.02:
/// with a longest silence of 100 ticks, silences of 50 ticks on average
/// about every 50 answers, half the ticks silent).
pub const SILENCE_RATE: f64 = 0.02;

/// Salt of the silences' draws.
const SALT_SILENCE: u64 = 0x73696c65;

/// The silences of a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Silence {
    /// The longest silence [ticks] (0: every agent answers every tick).
    pub longest_ticks: u64,
    /// The seed of the draws (the adversary's).
    pub seed: u64,
}

impl Silence {
    /// A longest silence of `ms` milliseconds at a tick of `dt` seconds,
    /// [`ticks_of_ms`] ticks.
    #[must_use]
    pub fn of_ms(ms: f64, dt: f64, seed: u64) -> Self {
        Self { longest_ticks: ticks_of_ms(ms, dt), seed }
    }

    /// How many ticks agent i answers none of after answering at tick k
    /// (0: it answers the next).
    #[must_use]
    pub fn after(&self, agent: usize, k: u64) -> u64 {
        if self.longest_ticks == 0 {
            return 0;
        }
        let h = mix(&[self.seed, agent as u64, k, SALT_SILENCE]);
        if unit(h) >= SILENCE_RATE {
            return 0;
        }
        1 + mix(&[h, SALT_SILENCE]) % self.longest_ticks
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn silences_come_at_their_rate_and_last_one_to_the_longest_ticks() {
        assert_eq!(Silence::of_ms(100.0, 0.001, 1).longest_ticks, 100);
        assert_eq!(Silence::of_ms(0.0, 0.001, 1).after(3, 7), 0);
        let s = Silence::of_ms(100.0, 0.001, 5);
        let lengths: Vec<u64> = (0..100_000).map(|k| s.after(2, k)).filter(|&l| l > 0).collect();
        let rate = lengths.len() as f64 / 100_000.0;
        assert!((rate - SILENCE_RATE).abs() < 0.002, "rate {rate}");
        assert!(lengths.iter().all(|l| (1..=100).contains(l)));
        assert!(lengths.contains(&1) && lengths.contains(&100), "both ends are drawn");
        let mean = lengths.iter().sum::<u64>() as f64 / lengths.len() as f64;
        assert!((mean - 50.5).abs() < 3.0, "mean {mean}");
        assert_eq!(s.after(2, 77), Silence::of_ms(100.0, 0.001, 5).after(2, 77), "a pure function");
        assert_ne!(
            (0..1000).map(|k| s.after(1, k)).collect::<Vec<_>>(),
            (0..1000).map(|k| s.after(2, k)).collect::<Vec<_>>()
        );
    }
}
