//! The commands of a recording as the source of a run: each agent's u and
//! û per tick as recorded, applied through the truth's integration
//! (docs/runtime.md §23). What the agents sensed and how late they were do
//! not matter: the commands are what the world applied.

use safeswarm_control::{Perception, Vec3};
use safeswarm_verify::Ledger;
use serde_json::Value;

use super::read::{self, Message};
use crate::drive::{Collected, Controls, Source, Tick};
use crate::inprocess::InProcessError;

/// Every agent's applied u and nominal û, per tick from 0.
pub(super) struct Commands {
    /// `ticks[k][i]` = (u, û) of agent i at tick k.
    ticks: Vec<Vec<(Vec3, Vec3)>>,
}

impl Commands {
    /// Reads the `/agents` messages of `bytes` up to tick `until`: every
    /// tick from 0 must have one message per agent of `n`.
    ///
    /// # Errors
    /// A message cannot be read, names an agent outside 0..n or a tick out
    /// of order, or a vector is not `dim` numbers.
    pub(super) fn read(bytes: &[u8], n: usize, dim: usize, until: u64) -> Result<Self, String> {
        let mut ticks: Vec<Vec<(Vec3, Vec3)>> = Vec::new();
        for m in read::topic(bytes, "/agents", until)? {
            let m = m?;
            let agent = m.fields.get("agent").and_then(Value::as_u64).map_or(usize::MAX, |a| a as usize);
            let open = ticks.last().is_some_and(|t| t.len() < n);
            let tick = if open { ticks.len() - 1 } else { ticks.len() };
            let expected = ticks.get(tick).map_or(0, Vec::len);
            if usize::try_from(m.tick).ok() != Some(tick) || agent != expected {
                return Err(format!(
                    "/agents: tick {} agent {agent}: expected tick {tick} agent {expected} (one message per agent \
                     of 0..{n} per tick, in order)",
                    m.tick
                ));
            }
            if expected == 0 {
                ticks.push(Vec::with_capacity(n));
            }
            let u = (vector(&m, "u", dim)?, vector(&m, "u_nominal", dim)?);
            ticks[tick].push(u);
        }
        if ticks.last().is_some_and(|t| t.len() < n) {
            ticks.pop();
        }
        Ok(Self { ticks })
    }

    /// The last tick with every agent's command.
    pub(super) fn last_tick(&self) -> Option<u64> {
        self.ticks.len().checked_sub(1).map(|k| k as u64)
    }
}

fn vector(m: &Message, key: &str, dim: usize) -> Result<Vec3, String> {
    let v = m.fields.get(key).and_then(Value::as_array);
    let xs: Option<Vec<f64>> = v.map(|v| v.iter().map(Value::as_f64).collect()).unwrap_or(None);
    match xs {
        Some(xs) if xs.len() == dim => Ok(Vec3::from_fn(|d, _| xs.get(d).copied().unwrap_or(0.0))),
        _ => Err(format!("/agents: tick {} agent's `{key}` is not {dim} numbers", m.tick)),
    }
}

impl Source for Commands {
    type Error = InProcessError;

    fn begin(&mut self, _k: u64) -> Result<(), Self::Error> {
        Ok(())
    }

    /// No agent senses: its command is the recorded one.
    fn senses(&self, _i: usize) -> bool {
        false
    }

    fn sensed(&mut self, _: Tick<'_>, _: usize, _: &Perception<'_>, _: &mut Controls) -> Result<(), String> {
        Ok(())
    }

    /// Tick k's recorded commands; the recording's last tick is the last.
    fn collect(&mut self, tick: Tick<'_>, _: &mut Ledger, controls: &mut Controls) -> Result<Collected, Self::Error> {
        let Some(recorded) = self.ticks.get(tick.k as usize) else {
            return Ok(Collected::Last);
        };
        for (i, (u, un)) in recorded.iter().enumerate() {
            controls.u[i] = *u;
            controls.nominal[i] = *un;
        }
        Ok(if Some(tick.k) == self.last_tick() { Collected::Last } else { Collected::Go })
    }

    /// The recorded commands already passed the world's actuator stage.
    fn actuator_guard(&self) -> bool {
        false
    }
}
