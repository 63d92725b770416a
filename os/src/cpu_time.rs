//! How long processes and threads have run on a CPU, from
//! `/proc/<pid>/schedstat` (its first field: nanoseconds on a CPU, kept by
//! the scheduler, not sampled at the 10 ms tick `/proc/<pid>/stat` counts
//! in). Two snapshots some seconds apart give each process's CPU per tick
//! of a run (`world stress`'s `cpu`, docs/performance.md §8).

use std::path::Path;

use crate::clock::now_ns;

/// Nanoseconds on a CPU of the task whose `/proc` directory is `dir`
/// (`/proc/<pid>` for a whole process, `/proc/<pid>/task/<tid>` for one
/// thread); `None` when it is gone or the kernel keeps no schedstat.
#[must_use]
pub fn on_cpu_ns(dir: &Path) -> Option<u64> {
    let text = std::fs::read_to_string(dir.join("schedstat")).ok()?;
    text.split_whitespace().next()?.parse().ok()
}

/// One process's or thread's CPU time, and when it was read
/// (CLOCK_MONOTONIC [ns]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Reading {
    /// Nanoseconds on a CPU so far.
    pub cpu_ns: u64,
    /// When it was read.
    pub at_ns: u64,
}

impl Reading {
    /// The task's reading now, if it has one.
    #[must_use]
    pub fn of(dir: &Path) -> Option<Self> {
        on_cpu_ns(dir).map(|cpu_ns| Self { cpu_ns, at_ns: now_ns() })
    }

    /// The CPU share between `self` and a `later` reading: CPU time over
    /// wall time (1.0 = one CPU all along); `None` if not later.
    #[must_use]
    pub fn share_until(&self, later: &Self) -> Option<f64> {
        let wall = later.at_ns.checked_sub(self.at_ns).filter(|&w| w > 0)?;
        Some(later.cpu_ns.checked_sub(self.cpu_ns)? as f64 / wall as f64)
    }
}

/// This process's threads by name (`comm`), each with its reading; threads
/// of one name add up into one reading (a thread started without a name
/// carries its process's). A thread that ended between two readings takes
/// its time with it: a sum over threads can only be compared while they
/// live.
#[must_use]
pub fn own_threads() -> Vec<(String, Reading)> {
    let mut out: Vec<(String, Reading)> = Vec::new();
    let Ok(tasks) = std::fs::read_dir("/proc/self/task") else { return out };
    for task in tasks.flatten() {
        let dir = task.path();
        let name = std::fs::read_to_string(dir.join("comm")).unwrap_or_default().trim().to_owned();
        let Some(r) = Reading::of(&dir) else { continue };
        match out.iter_mut().find(|(n, _)| *n == name) {
            Some((_, sum)) => sum.cpu_ns += r.cpu_ns,
            None => out.push((name, r)),
        }
    }
    out
}

/// The reading of process `pid`, every thread of it added up (its own
/// `/proc/<pid>/schedstat` is its main thread's alone), if it runs and
/// has one.
#[must_use]
pub fn of_process(pid: u32) -> Option<Reading> {
    let tasks = std::fs::read_dir(format!("/proc/{pid}/task")).ok()?;
    let mut sum: Option<u64> = None;
    for task in tasks.flatten() {
        if let Some(ns) = on_cpu_ns(&task.path()) {
            sum = Some(sum.unwrap_or(0) + ns);
        }
    }
    sum.map(|cpu_ns| Reading { cpu_ns, at_ns: now_ns() })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_busy_thread_runs_about_its_wall_time_and_a_sleeper_none() {
        let me = of_process(std::process::id()).expect("this process has a schedstat");
        // Fixed work, not a wait: some tens of milliseconds on any CPU.
        let mut x = 1u64;
        for _ in 0..50_000_000u64 {
            x = std::hint::black_box(x ^ (x << 13) ^ (x >> 7));
        }
        let later = of_process(std::process::id()).expect("still here");
        let share = me.share_until(&later).expect("later");
        assert!(share > 0.0, "a busy thread ran: {share}");
        assert!(later.cpu_ns - me.cpu_ns >= 1_000_000, "at least 1 ms of CPU for 50 M steps (any thread)");
        assert_eq!(later.share_until(&me), None, "not later");
        let threads = own_threads();
        assert!(!threads.is_empty(), "this process's threads are listed");
        let child = std::process::Command::new("sleep").arg("0.2").spawn().expect("sleep");
        let a = of_process(child.id()).expect("a sleeping child has one");
        std::thread::sleep(std::time::Duration::from_millis(100));
        let b = of_process(child.id()).expect("still sleeping");
        assert!(a.share_until(&b).expect("later") < 0.5, "a sleeper takes little CPU");
        let mut child = child;
        let _ = child.wait();
    }
}
