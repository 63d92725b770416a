//! Faults an agent can be told to commit, for the fault tests of the world
//! (issue 6): `agent --inject nan@K` sends NaN from tick K on, `hang@K`
//! stops answering at tick K (alive, but silent), `mute@K+N` leaves the N
//! ticks K … K + N − 1 unanswered and then answers again (a reply late for
//! N ticks, short of hung if N < 200 in real time: the world holds its
//! last command meanwhile), `exit@K` exits at tick K as if it crashed. `hash@K`, `future@K` and `past@K` send, at tick K only
//! and before the true command, a forged one the world must reject without
//! integrating it: another run's or scenario's hash, tick K + 1000, or tick
//! K − 1; each carries [`FORGED_U`]. `tamper@K` sends, at tick K, the true
//! command with u = [`FORGED_U`] under the true command's MAC (a forger
//! that copied a genuine MAC). `hijack@K` commands u = [`FORGED_U`] from
//! tick K on and ignores the seal of the sensing samples (what an impostor
//! started by hand would do).

use safeswarm_wire::messages::Command;

/// A fault to commit from a tick on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Fault {
    /// Send NaN commands from tick K.
    Nan(u64),
    /// Stop answering at tick K.
    Hang(u64),
    /// Leave ticks `from .. from + ticks` unanswered, then answer again.
    Mute {
        /// The first tick left unanswered.
        from: u64,
        /// How many ticks.
        ticks: u64,
    },
    /// Exit (code 101, like a panic) at tick K.
    Exit(u64),
    /// At tick K, first a command with a foreign scenario hash.
    Hash(u64),
    /// At tick K, first a command for tick K + [`FUTURE_TICKS`].
    Future(u64),
    /// At tick K ≥ 1, first a command for tick K − 1.
    Past(u64),
    /// At tick K, first the true command altered, under its original MAC.
    Tamper(u64),
    /// From tick K on, command [`FORGED_U`].
    Hijack(u64),
}

/// The control a forged command carries [m/s²]: far from anything the
/// scenario's controller commands, so a trajectory that integrated it shows.
pub const FORGED_U: [f64; 3] = [500.0, -500.0, 0.0];

/// How far ahead a `future@K` command is dated [ticks].
pub const FUTURE_TICKS: u64 = 1000;

/// A bad `--inject` value.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "--inject {0:?}: expected nan@TICK, hang@TICK, mute@TICK+TICKS, exit@TICK, hash@TICK, future@TICK, past@TICK (TICK ≥ 1), tamper@TICK or hijack@TICK"
)]
pub struct FaultParseError(pub String);

impl std::str::FromStr for Fault {
    type Err = FaultParseError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let err = || FaultParseError(s.to_owned());
        let (kind, tick) = s.split_once('@').ok_or_else(err)?;
        if kind == "mute" {
            let (from, ticks) = tick.split_once('+').ok_or_else(err)?;
            let (from, ticks) = (from.parse().map_err(|_| err())?, ticks.parse().map_err(|_| err())?);
            return Ok(Self::Mute { from, ticks });
        }
        let tick: u64 = tick.parse().map_err(|_| err())?;
        match kind {
            "nan" => Ok(Self::Nan(tick)),
            "hang" => Ok(Self::Hang(tick)),
            "exit" => Ok(Self::Exit(tick)),
            "hash" => Ok(Self::Hash(tick)),
            "future" => Ok(Self::Future(tick)),
            "past" if tick >= 1 => Ok(Self::Past(tick)),
            "tamper" => Ok(Self::Tamper(tick)),
            "hijack" => Ok(Self::Hijack(tick)),
            _ => Err(err()),
        }
    }
}

impl Fault {
    /// Called before computing tick k: true if the agent must hang now;
    /// exits the process if it must crash now.
    #[must_use]
    pub fn before_compute(self, tick: u64) -> bool {
        match self {
            Self::Hang(k) => tick >= k,
            Self::Exit(k) if tick >= k => std::process::exit(101),
            Self::Exit(_)
            | Self::Mute { .. }
            | Self::Nan(_)
            | Self::Hash(_)
            | Self::Future(_)
            | Self::Past(_)
            | Self::Tamper(_)
            | Self::Hijack(_) => false,
        }
    }

    /// Whether the sample of `tick` is left unanswered (`mute`): the agent
    /// reads it and waits for the next.
    #[must_use]
    pub fn leaves_unanswered(self, tick: u64) -> bool {
        matches!(self, Self::Mute { from, ticks } if tick >= from && tick - from < ticks)
    }

    /// The forged command to send before the true one `c`, at its tick.
    #[must_use]
    pub fn forgery(self, c: &Command) -> Option<Command> {
        let mut f = *c;
        f.u = FORGED_U;
        match self {
            Self::Hash(k) if c.tick == k => f.hash = !c.hash,
            Self::Future(k) if c.tick == k => f.tick = k + FUTURE_TICKS,
            Self::Past(k) if c.tick == k => f.tick = k - 1,
            Self::Tamper(k) if c.tick == k => {}
            _ => return None,
        }
        Some(f)
    }

    /// An impostor (`hijack`) acts on sensing samples the world did not
    /// seal for it.
    #[must_use]
    pub fn ignores_seals(self) -> bool {
        matches!(self, Self::Hijack(_))
    }

    /// Corrupts the command of its tick.
    pub fn corrupt(self, c: &mut Command) {
        match self {
            Self::Nan(k) if c.tick >= k => c.u = [f64::NAN; 3],
            Self::Hijack(k) if c.tick >= k => c.u = FORGED_U,
            _ => {}
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_and_rejects() {
        assert_eq!("nan@5".parse(), Ok(Fault::Nan(5)));
        assert_eq!("hang@0".parse(), Ok(Fault::Hang(0)));
        assert!("nan".parse::<Fault>().is_err());
        assert!("boom@3".parse::<Fault>().is_err());
        assert_eq!("future@7".parse(), Ok(Fault::Future(7)));
        assert!("past@0".parse::<Fault>().is_err(), "there is no tick before 0");
        assert_eq!("tamper@3".parse(), Ok(Fault::Tamper(3)));
        assert_eq!("hijack@0".parse(), Ok(Fault::Hijack(0)));
        assert_eq!("mute@900+190".parse(), Ok(Fault::Mute { from: 900, ticks: 190 }));
        for bad in ["mute@900", "mute@+5", "mute@9+", "mute@9+x"] {
            assert!(bad.parse::<Fault>().is_err(), "{bad}");
        }
    }

    #[test]
    fn a_mute_agent_skips_its_ticks_and_answers_again() {
        let f = Fault::Mute { from: 10, ticks: 3 };
        let skipped: Vec<u64> = (0..20).filter(|&k| f.leaves_unanswered(k)).collect();
        assert_eq!(skipped, [10, 11, 12]);
        assert!((0..20).all(|k| !f.before_compute(k)), "it never hangs");
        assert!(!Fault::Hang(5).leaves_unanswered(7), "hang is another fault");
    }

    #[test]
    fn forgeries_are_sent_at_their_tick_only() {
        let c = Command::empty(7, 0xabc, safeswarm_wire::messages::CommandStatus::Ok);
        let h = Fault::Hash(7).forgery(&c).expect("at tick 7");
        assert!(h.hash != c.hash && h.tick == 7 && h.u == FORGED_U);
        assert_eq!(Fault::Future(7).forgery(&c).map(|f| f.tick), Some(7 + FUTURE_TICKS));
        assert_eq!(Fault::Past(7).forgery(&c).map(|f| (f.tick, f.hash)), Some((6, 0xabc)));
        assert!(Fault::Hash(8).forgery(&c).is_none() && Fault::Nan(7).forgery(&c).is_none());
        assert_eq!(Fault::Tamper(7).forgery(&c).map(|f| (f.tick, f.hash, f.u)), Some((7, 0xabc, FORGED_U)));
        let mut hijacked = c;
        Fault::Hijack(3).corrupt(&mut hijacked);
        assert_eq!(hijacked.u, FORGED_U);
    }
}
