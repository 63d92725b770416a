//! The time a remote tick spends on the link, from the four stamps of each
//! forwarded sample (an NTP exchange, RFC 5905 §8): bridge A sends the
//! sensing sample at t1 (A's clock), bridge B receives it at t2 and forwards
//! the command at t3 (B's clock), bridge A receives it at t4 (A's clock).
//!
//! - link round trip δ = (t4 − t1) − (t3 − t2): both differences are on
//!   one clock each, so δ needs no clock agreement;
//! - clock offset θ = ((t2 − t1) + (t3 − t4)) / 2 (B's clock minus A's),
//!   exact when both ways take as long; the estimate kept is the θ of the
//!   exchange with the smallest δ among the last [`WINDOW`] (the one least
//!   disturbed by queueing);
//! - one-way ages: sensing t2 − θ − t1, command t4 − (t3 − θ).

use safeswarm_host::Latency;
use safeswarm_os::clock::Nanos;
use serde::Serialize;

use crate::wire::{Figures, Stamps};

/// Exchanges the offset estimate is chosen from.
pub const WINDOW: usize = 64;

/// The offset estimate of one link.
#[derive(Debug, Clone, Default)]
pub struct Offset {
    /// Recent (δ, θ) [ns].
    recent: std::collections::VecDeque<(i64, i64)>,
}

impl Offset {
    /// Counts one exchange; returns (δ, θ̂) [ns], θ̂ the current estimate.
    pub fn exchange(&mut self, st: Stamps, t4: u64) -> (i64, i64) {
        let (t1, t2, t3, t4) = (st.t1 as i64, st.t2 as i64, st.t3 as i64, t4 as i64);
        let delta = (t4 - t1) - (t3 - t2);
        let theta = ((t2 - t1) + (t3 - t4)) / 2;
        if self.recent.len() == WINDOW {
            self.recent.pop_front();
        }
        self.recent.push_back((delta, theta));
        let best = self.recent.iter().min_by_key(|(d, _)| *d).map_or(theta, |(_, t)| *t);
        (delta, best)
    }
}

/// Figures of one link as bridge A saw them (written to `--stats`).
#[derive(Debug, Clone, Default)]
pub struct LinkStats {
    /// The world's sensing publish → bridge A's command publish, minus the
    /// time on host B (t3 − t2): what the bridge adds to a remote agent's
    /// round trip, per agent-tick.
    pub added: Latency,
    /// δ: the Zenoh round trip alone (bridge A to bridge A).
    pub link: Latency,
    /// One-way age of a sensing sample at bridge B.
    pub sensing_age: Latency,
    /// One-way age of a command at bridge A.
    pub command_age: Latency,
    /// The latest clock offset estimate (B − A) [ns].
    pub offset_ns: i64,
    /// Commands forwarded.
    pub commands: u64,
    /// Command batches they came in (one per host and tick when every
    /// agent of the host is on time).
    pub batches: u64,
    /// Commands that answered no sensing sample this bridge still knew
    /// (hellos, or a stamp of 0), not timed.
    pub untimed: u64,
    offset: Offset,
}

fn clamp(ns: i64) -> Nanos {
    Nanos(ns.max(0) as u64)
}

impl LinkStats {
    /// Counts one command received at t4 [ns, A's clock].
    pub fn record(&mut self, st: Stamps, t4: u64) {
        self.commands += 1;
        let world_sent = st.sent;
        if st.t1 == 0 || st.t2 == 0 || st.t3 < st.t2 || world_sent == 0 || world_sent > st.t1 || t4 < st.t1 {
            self.untimed += 1;
            return;
        }
        let (delta, theta) = self.offset.exchange(st, t4);
        self.offset_ns = theta;
        let on_b = (st.t3 - st.t2) as i64;
        self.added.record(clamp((t4 - world_sent) as i64 - on_b));
        self.link.record(clamp(delta));
        self.sensing_age.record(clamp(st.t2 as i64 - theta - st.t1 as i64));
        self.command_age.record(clamp(t4 as i64 - (st.t3 as i64 - theta)));
    }

    /// The report of these figures, with the raw floor bridge B measured.
    #[must_use]
    pub fn report(&self, floor: Option<crate::wire::Floor>, refused: crate::refused::Counts) -> Report {
        let ratio = floor.as_ref().filter(|f| f.round_trip.p50 > 0.0 && f.round_trip.p99 > 0.0).map(|f| {
            let l = self.link.percentiles();
            [l.p50 / f.round_trip.p50, l.p99 / f.round_trip.p99]
        });
        Report {
            added_round_trip: self.added.percentiles().into(),
            link_round_trip: self.link.percentiles().into(),
            sensing_age: self.sensing_age.percentiles().into(),
            command_age: self.command_age.percentiles().into(),
            clock_offset_us: self.offset_ns as f64 / 1e3,
            commands: self.commands,
            batches: self.batches,
            untimed: self.untimed,
            floor,
            link_to_floor: ratio,
            refused,
        }
    }
}

/// The bridge stage of a run [µs] (the summary's `bridge`).
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    /// What the bridge adds to a remote agent's round trip, per agent-tick.
    pub added_round_trip: Figures,
    /// The Zenoh round trip alone.
    pub link_round_trip: Figures,
    /// One-way age of a sensing sample (A → B).
    pub sensing_age: Figures,
    /// One-way age of a command (B → A).
    pub command_age: Figures,
    /// Clock offset estimate, host B minus host A [µs].
    pub clock_offset_us: f64,
    /// Commands forwarded to the world.
    pub commands: u64,
    /// Command batches they came in.
    pub batches: u64,
    /// Of those, not timed (hellos).
    pub untimed: u64,
    /// The raw Zenoh ping-pong floor of the same link.
    pub floor: Option<crate::wire::Floor>,
    /// Link round trip over the floor's (p50, p99).
    pub link_to_floor: Option<[f64; 2]>,
    /// What host A's bridge refused on the link.
    pub refused: crate::refused::Counts,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn offset_and_round_trip_come_out_of_the_four_stamps() {
        // B's clock is 1 000 000 ns ahead; 30 µs out, 50 µs back, 200 µs on B.
        let mut o = Offset::default();
        let (t1, skew) = (10_000_000u64, 1_000_000u64);
        let st = Stamps { sent: t1, t1, t2: t1 + 30_000 + skew, t3: t1 + 230_000 + skew };
        let t4 = t1 + 280_000;
        let (delta, theta) = o.exchange(st, t4);
        assert_eq!(delta, 80_000);
        assert_eq!(theta, 1_000_000 - 10_000, "asymmetry shows as half its difference");
    }

    #[test]
    fn the_least_queued_exchange_sets_the_offset() {
        let mut o = Offset::default();
        let t1 = 1_000_000u64;
        // A symmetric fast exchange (θ exact = 500), then a slow skewed one.
        o.exchange(Stamps { sent: t1, t1, t2: t1 + 10_500, t3: t1 + 20_500 }, t1 + 30_000);
        let (_, theta) = o.exchange(Stamps { sent: t1, t1, t2: t1 + 900_500, t3: t1 + 910_500 }, t1 + 920_000);
        assert_eq!(theta, 500);
    }

    #[test]
    fn a_hello_is_counted_but_not_timed() {
        let mut s = LinkStats::default();
        s.record(Stamps::default(), 5);
        s.record(Stamps { sent: 90, t1: 100, t2: 150, t3: 170 }, 200);
        assert_eq!((s.commands, s.untimed, s.added.len()), (2, 1, 1));
        // world 90 → back 200 = 110 ns, of which 20 ns on B.
        assert_eq!(s.added.quantile(1.0), Nanos(90));
    }
}
