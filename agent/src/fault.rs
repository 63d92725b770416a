//! Faults an agent can be told to commit, for the fault tests of the world
//! (issue 6): `agent --inject nan@K` sends NaN from tick K on, `hang@K`
//! stops answering at tick K (alive, but silent), `exit@K` exits at tick K
//! as if it crashed.

use safeswarm_interfaces::messages::Command;

/// A fault to commit from a tick on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Fault {
    /// Send NaN commands from tick K.
    Nan(u64),
    /// Stop answering at tick K.
    Hang(u64),
    /// Exit (code 101, like a panic) at tick K.
    Exit(u64),
}

/// A bad `--inject` value.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("--inject {0:?}: expected nan@TICK, hang@TICK or exit@TICK")]
pub struct FaultParseError(pub String);

impl std::str::FromStr for Fault {
    type Err = FaultParseError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let err = || FaultParseError(s.to_owned());
        let (kind, tick) = s.split_once('@').ok_or_else(err)?;
        let tick: u64 = tick.parse().map_err(|_| err())?;
        match kind {
            "nan" => Ok(Self::Nan(tick)),
            "hang" => Ok(Self::Hang(tick)),
            "exit" => Ok(Self::Exit(tick)),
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
            Self::Exit(_) | Self::Nan(_) => false,
        }
    }

    /// Corrupts the command of its tick.
    pub fn corrupt(self, c: &mut Command) {
        if let Self::Nan(k) = self
            && c.tick >= k
        {
            c.u = [f64::NAN; 3];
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
    }
}
