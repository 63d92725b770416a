//! A real-time run's CPU per tick, process by process: at a quarter and at
//! three quarters of the run a thread of its own (not real-time, so it
//! takes only idle CPU) reads how long each of the world's threads and each
//! agent process has run on a CPU ([`safeswarm_os::cpu_time`]); the
//! differences over the ticks between give `world stress`'s `cpu`
//! (docs/performance.md §8): whether the tick fits the host, and where the
//! CPU goes.

use std::thread::JoinHandle;

use safeswarm_os::cpu_time::{Reading, of_process, own_threads};
use serde::Serialize;

/// The meter's own thread's name (left out of the figures).
const METER: &str = "cpu-meter";

/// Runs shorter than this many ticks are not metered.
const MIN_TICKS: u64 = 8;

/// One of the world's threads (by name): its CPU per tick [µs].
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct ThreadCpu {
    /// The thread's name (`world`: the tick loop; `verifier`).
    pub name: String,
    /// Its CPU time per tick [µs].
    pub us_per_tick: f64,
}

/// The run's CPU per tick between the two readings.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct CpuFigures {
    /// Wall time between the readings [s].
    pub window_s: f64,
    /// The world's threads.
    pub world: Vec<ThreadCpu>,
    /// Agent processes read twice (an agent restarted between is not).
    pub agents_measured: usize,
    /// An agent's CPU per tick, the mean over the agents read [µs].
    pub agent_mean_us: f64,
    /// The largest agent's [µs].
    pub agent_max_us: f64,
    /// Every process of the run together, in CPUs (1.0 = one CPU busy all
    /// along).
    pub cpus: f64,
    /// CPUs this process may run on.
    pub available_cpus: usize,
}

/// The world's threads and the agents (each with the pid read) at one
/// moment.
struct Snapshot {
    world: Vec<(String, Reading)>,
    agents: Vec<Option<(u32, Reading)>>,
}

fn snapshot(pids: &[Option<u32>]) -> Snapshot {
    let agents = pids.iter().map(|p| p.and_then(|pid| of_process(pid).map(|r| (pid, r)))).collect();
    Snapshot { world: own_threads(), agents }
}

/// Takes the two snapshots of a real-time run of `ticks` ticks: its thread
/// is started before the first tick and waits; at a mark the tick loop
/// only hands it the agents' pids (a channel send, not a thread's start).
pub(crate) struct CpuMeter {
    marks: [u64; 2],
    asks: Option<std::sync::mpsc::Sender<Vec<Option<u32>>>>,
    thread: Option<JoinHandle<Vec<Snapshot>>>,
}

impl CpuMeter {
    /// A meter for a run of `ticks` ticks, if `realtime` (lockstep is not
    /// metered).
    pub(crate) fn new(ticks: u64, realtime: bool) -> Self {
        let mut m = Self { marks: [ticks / 4, ticks * 3 / 4], asks: None, thread: None };
        if !realtime || ticks < MIN_TICKS {
            return m;
        }
        let (tx, rx) = std::sync::mpsc::channel::<Vec<Option<u32>>>();
        let spawned = std::thread::Builder::new().name(METER.into()).spawn(move || {
            // Started by the tick loop: off its FIFO priority and its CPU
            // first, so reading N files delays no real-time process.
            let _ = safeswarm_os::rt::leave_real_time();
            rx.iter().map(|pids| snapshot(&pids)).collect::<Vec<_>>()
        });
        match spawned {
            Ok(h) => (m.asks, m.thread) = (Some(tx), Some(h)),
            Err(e) => eprintln!("world: warning: no thread for the CPU meter ({e}): no `cpu` figures"),
        }
        m
    }

    /// At tick `k`: if `k` is a mark, the agents' `pids` are read.
    pub(crate) fn at_tick(&mut self, k: u64, pids: impl FnOnce() -> Vec<Option<u32>>) {
        if let Some(tx) = self.asks.as_ref().filter(|_| self.marks.contains(&k)) {
            let _ = tx.send(pids());
        }
    }

    /// The figures, once both readings are in.
    pub(crate) fn finish(&mut self) -> Option<CpuFigures> {
        drop(self.asks.take());
        let taken = self.thread.take()?.join().ok()?;
        match taken.as_slice() {
            [a, b, ..] => figures(a, b, self.marks[1] - self.marks[0]),
            _ => None,
        }
    }
}

/// CPU per tick [µs] of a task read at `a` and then `b`, `ticks` ticks
/// between the two marks (ticks run, not periods: a late loop that skips
/// periods spends its CPU on fewer ticks).
fn per_tick_us(a: &Reading, b: &Reading, ticks: u64) -> Option<f64> {
    let cpu = b.cpu_ns.checked_sub(a.cpu_ns)?;
    (ticks > 0 && b.at_ns > a.at_ns).then(|| cpu as f64 / ticks as f64 * 1e-3)
}

fn figures(a: &Snapshot, b: &Snapshot, ticks: u64) -> Option<CpuFigures> {
    let world: Vec<ThreadCpu> = b
        .world
        .iter()
        .filter(|(name, _)| name != METER)
        .filter_map(|(name, later)| {
            let (_, earlier) = a.world.iter().find(|(n, _)| n == name)?;
            Some(ThreadCpu { name: name.clone(), us_per_tick: per_tick_us(earlier, later, ticks)? })
        })
        .collect();
    // The same process both times: an agent restarted in between has a new pid.
    let agents: Vec<f64> = a
        .agents
        .iter()
        .zip(&b.agents)
        .filter_map(|(x, y)| match (x, y) {
            (Some((p, x)), Some((q, y))) if p == q => per_tick_us(x, y, ticks),
            _ => None,
        })
        .collect();
    let window_ns = b.world.first()?.1.at_ns.checked_sub(a.world.first()?.1.at_ns).filter(|&w| w > 0)?;
    let total_us: f64 = world.iter().map(|t| t.us_per_tick).sum::<f64>() + agents.iter().sum::<f64>();
    let window_s = window_ns as f64 * 1e-9;
    Some(CpuFigures {
        window_s,
        world,
        agents_measured: agents.len(),
        agent_mean_us: if agents.is_empty() { 0.0 } else { agents.iter().sum::<f64>() / agents.len() as f64 },
        agent_max_us: agents.iter().copied().fold(0.0, f64::max),
        cpus: total_us * 1e-6 * ticks as f64 / window_s,
        available_cpus: safeswarm_os::rt::available_cpus().len(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn r(cpu_ms: u64, at_ms: u64) -> Reading {
        Reading { cpu_ns: cpu_ms * 1_000_000, at_ns: at_ms * 1_000_000 }
    }

    #[test]
    fn figures_are_cpu_over_ticks_per_process() {
        // 1 kHz, 2 s apart: 2 000 ticks. The tick thread ran 600 ms (300 µs
        // a tick), the agents 16 and 24 ms (8 and 12 µs); one agent is gone
        // (no second reading) and one was restarted (another pid): neither
        // counts; the meter itself is left out.
        let a = Snapshot {
            world: vec![("world".into(), r(100, 1_000)), (METER.into(), r(0, 1_000))],
            agents: vec![
                Some((10, r(5, 1_000))),
                Some((11, r(7, 1_000))),
                Some((12, r(1, 1_000))),
                Some((13, r(1, 1_000))),
            ],
        };
        let b = Snapshot {
            world: vec![("world".into(), r(700, 3_000)), (METER.into(), r(9, 3_000))],
            agents: vec![Some((10, r(21, 3_000))), Some((11, r(31, 3_000))), None, Some((14, r(90, 3_000)))],
        };
        let f = figures(&a, &b, 2_000).expect("figures");
        assert_eq!(f.world, vec![ThreadCpu { name: "world".into(), us_per_tick: 300.0 }]);
        assert_eq!((f.agents_measured, f.agent_mean_us, f.agent_max_us), (2, 10.0, 12.0));
        assert!((f.window_s - 2.0).abs() < 1e-12);
        assert!((f.cpus - 0.32).abs() < 1e-12, "{}", f.cpus);
        let late = figures(&a, &b, 1_000).expect("figures");
        assert_eq!(late.world[0].us_per_tick, 600.0, "half the ticks in the same time: twice the CPU a tick");
        assert!((late.cpus - 0.32).abs() < 1e-12, "the same CPUs: {}", late.cpus);
    }

    #[test]
    fn lockstep_and_short_runs_are_not_metered() {
        let mut m = CpuMeter::new(1000, false);
        m.at_tick(250, || panic!("lockstep reads nothing"));
        assert!(m.finish().is_none());
        let mut m = CpuMeter::new(4, true);
        m.at_tick(1, || panic!("a short run reads nothing"));
        assert!(m.finish().is_none());
        let mut m = CpuMeter::new(100, true);
        m.at_tick(25, || vec![Some(std::process::id())]);
        assert!(m.finish().is_none(), "a run that ended before its second mark has no figures");
    }

    #[test]
    fn a_metered_run_reads_at_its_marks_only() {
        let mut m = CpuMeter::new(100, true);
        m.at_tick(10, || panic!("not a mark"));
        m.at_tick(25, || vec![Some(std::process::id()), None]);
        m.at_tick(75, || vec![Some(std::process::id()), None]);
        let f = m.finish().expect("two readings");
        assert_eq!(f.agents_measured, 1, "the live pid, not the missing one");
        assert!(f.world.iter().all(|t| t.name != METER));
    }
}
