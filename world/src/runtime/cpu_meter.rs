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

/// The world's threads and the agents at one moment.
struct Snapshot {
    world: Vec<(String, Reading)>,
    agents: Vec<Option<Reading>>,
}

fn snapshot(pids: &[Option<u32>]) -> Snapshot {
    // The thread inherits the tick loop's FIFO priority: reading N files
    // there would delay the agents on its CPU.
    // SAFETY: sched_setscheduler on the calling thread with a valid param.
    unsafe {
        let p = libc::sched_param { sched_priority: 0 };
        libc::sched_setscheduler(0, libc::SCHED_OTHER, &raw const p);
    }
    let agents = pids.iter().map(|p| p.and_then(of_process)).collect();
    Snapshot { world: own_threads(), agents }
}

/// Takes the two snapshots of a real-time run of `ticks` ticks: its thread
/// is started before the first tick and waits; at a mark the tick loop
/// only hands it the agents' pids (a channel send, not a thread's start).
pub(crate) struct CpuMeter {
    marks: [u64; 2],
    rate_hz: f64,
    asks: Option<std::sync::mpsc::Sender<Vec<Option<u32>>>>,
    thread: Option<JoinHandle<Vec<Snapshot>>>,
}

impl CpuMeter {
    /// A meter for a run of `ticks` ticks at `rate_hz` (`None`: lockstep,
    /// not metered).
    pub(crate) fn new(ticks: u64, rate_hz: Option<f64>) -> Self {
        let mut m = Self { marks: [ticks / 4, ticks * 3 / 4], rate_hz: 0.0, asks: None, thread: None };
        let Some(rate_hz) = rate_hz.filter(|_| ticks >= MIN_TICKS) else { return m };
        let (tx, rx) = std::sync::mpsc::channel::<Vec<Option<u32>>>();
        let spawned = std::thread::Builder::new()
            .name(METER.into())
            .spawn(move || rx.iter().map(|pids| snapshot(&pids)).collect::<Vec<_>>());
        match spawned {
            Ok(h) => (m.rate_hz, m.asks, m.thread) = (rate_hz, Some(tx), Some(h)),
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
            [a, b, ..] => figures(a, b, self.rate_hz),
            _ => None,
        }
    }
}

/// CPU per tick [µs] of a task read at `a` and then `b`.
fn per_tick_us(a: &Reading, b: &Reading, rate_hz: f64) -> Option<f64> {
    a.share_until(b).map(|share| share / rate_hz * 1e6)
}

fn figures(a: &Snapshot, b: &Snapshot, rate_hz: f64) -> Option<CpuFigures> {
    let world: Vec<ThreadCpu> = b
        .world
        .iter()
        .filter(|(name, _)| name != METER)
        .filter_map(|(name, later)| {
            let (_, earlier) = a.world.iter().find(|(n, _)| n == name)?;
            Some(ThreadCpu { name: name.clone(), us_per_tick: per_tick_us(earlier, later, rate_hz)? })
        })
        .collect();
    let agents: Vec<f64> =
        a.agents.iter().zip(&b.agents).filter_map(|(x, y)| per_tick_us(x.as_ref()?, y.as_ref()?, rate_hz)).collect();
    let window_ns = b.world.first()?.1.at_ns.checked_sub(a.world.first()?.1.at_ns)?;
    let total_us: f64 = world.iter().map(|t| t.us_per_tick).sum::<f64>() + agents.iter().sum::<f64>();
    Some(CpuFigures {
        window_s: window_ns as f64 * 1e-9,
        world,
        agents_measured: agents.len(),
        agent_mean_us: if agents.is_empty() { 0.0 } else { agents.iter().sum::<f64>() / agents.len() as f64 },
        agent_max_us: agents.iter().copied().fold(0.0, f64::max),
        cpus: total_us * 1e-6 * rate_hz,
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
        // a tick), the agents 16 and 24 ms (8 and 12 µs), one agent was
        // restarted (no second reading), the meter itself is left out.
        let a = Snapshot {
            world: vec![("world".into(), r(100, 1_000)), (METER.into(), r(0, 1_000))],
            agents: vec![Some(r(5, 1_000)), Some(r(7, 1_000)), Some(r(1, 1_000))],
        };
        let b = Snapshot {
            world: vec![("world".into(), r(700, 3_000)), (METER.into(), r(9, 3_000))],
            agents: vec![Some(r(21, 3_000)), Some(r(31, 3_000)), None],
        };
        let f = figures(&a, &b, 1000.0).expect("figures");
        assert_eq!(f.world, vec![ThreadCpu { name: "world".into(), us_per_tick: 300.0 }]);
        assert_eq!((f.agents_measured, f.agent_mean_us, f.agent_max_us), (2, 10.0, 12.0));
        assert!((f.window_s - 2.0).abs() < 1e-12);
        assert!((f.cpus - 0.32).abs() < 1e-12, "{}", f.cpus);
    }

    #[test]
    fn lockstep_and_short_runs_are_not_metered() {
        let mut m = CpuMeter::new(1000, None);
        m.at_tick(250, || panic!("lockstep reads nothing"));
        assert!(m.finish().is_none());
        let mut m = CpuMeter::new(4, Some(1000.0));
        m.at_tick(1, || panic!("a short run reads nothing"));
        assert!(m.finish().is_none());
        let mut m = CpuMeter::new(100, Some(1000.0));
        m.at_tick(25, || vec![Some(std::process::id())]);
        assert!(m.finish().is_none(), "a run that ended before its second mark has no figures");
    }

    #[test]
    fn a_metered_run_reads_at_its_marks_only() {
        let mut m = CpuMeter::new(100, Some(1000.0));
        m.at_tick(10, || panic!("not a mark"));
        m.at_tick(25, || vec![Some(std::process::id()), None]);
        m.at_tick(75, || vec![Some(std::process::id()), None]);
        let f = m.finish().expect("two readings");
        assert_eq!(f.agents_measured, 1, "the live pid, not the missing one");
        assert!(f.world.iter().all(|t| t.name != METER));
    }
}
