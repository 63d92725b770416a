//! Real-time scheduling for `world stress --rt`: `SCHED_FIFO`, locked memory
//! and CPU affinity. Each is asked for, and what the OS granted is read back
//! from the kernel (never assumed), so a report can say it.

use serde::Serialize;

/// `SCHED_FIFO` priority of the world (its loop keeps the clock).
pub const WORLD_PRIORITY: i32 = 20;
/// `SCHED_FIFO` priority of an agent: below the world's, so the world's
/// deadline handling preempts agent compute.
pub const AGENT_PRIORITY: i32 = 10;
/// `SCHED_FIFO` priority of a host's bridge (`safeswarm-bridge serve` and
/// `join`, docs/runtime.md §19): between the agents' and the world's. It
/// carries every remote agent's tick, so it preempts agent compute, but
/// never the world's clock.
pub const BRIDGE_PRIORITY: i32 = 15;

/// What one process asked for and what it got.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize)]
pub struct Grant {
    /// The scheduling policy in force: `"SCHED_FIFO"`, `"SCHED_OTHER"`, ….
    pub policy: String,
    /// Its static priority (0 for the normal policies).
    pub priority: i32,
    /// The CPUs the process may run on.
    pub cpus: Vec<usize>,
    /// Locked memory [KiB] (`VmLck` of `/proc/PID/status`).
    pub locked_kib: u64,
    /// The process's own program mapped with 2 MiB pages [KiB]
    /// (`FilePmdMapped` of its mappings in `/proc/PID/smaps`): its code once
    /// it is on huge pages ([`crate::huge_text`]).
    pub huge_code_kib: u64,
    /// Why the code is not on huge pages (`None`: it is, or nothing was
    /// asked); apart from `refused`, so that a host that cannot says so
    /// once, in the world's warning, not once per agent.
    pub huge_code_refused: Option<String>,
    /// What was asked for and refused, one line each (empty: all granted).
    pub refused: Vec<String>,
}

/// CPUs as "0, 2, 5".
fn cpu_list(cpus: &[usize]) -> String {
    cpus.iter().map(ToString::to_string).collect::<Vec<_>>().join(", ")
}

/// Asks, for the calling process, for `SCHED_FIFO` at `priority`, its
/// memory locked (`mlockall(MCL_CURRENT | MCL_FUTURE)`; `MCL_CURRENT` alone
/// under a finite lock limit without `CAP_IPC_LOCK`, so that iceoryx2's later
/// mappings cannot fail on it), and the CPUs `cpus` (none: unchanged).
/// Refusals are collected, not fatal.
#[must_use]
pub fn request(priority: i32, cpus: &[usize]) -> Grant {
    let mut refused = Vec::new();
    let errno = || std::io::Error::last_os_error();
    let _ = available_cpus(); // remember the CPUs we had before pinning
    let (valid, invalid): (Vec<usize>, Vec<usize>) = cpus.iter().partition(|&&c| c < libc::CPU_SETSIZE as usize);
    if !invalid.is_empty() {
        refused.push(format!("CPUs {}: beyond the {} a CPU set holds", cpu_list(&invalid), libc::CPU_SETSIZE));
    }
    if !valid.is_empty()
        && let Err(e) = pin_calling_thread(&valid)
    {
        refused.push(format!("CPU affinity {}: {e}", cpu_list(&valid)));
    }
    // After the pinning (the world reads each agent's CPUs soon after its
    // hello: the collapse must not widen that window), before the memory
    // is locked (a locked range is not collapsed).
    let huge_code_refused =
        crate::huge_text::map_code_on_huge_pages().err().map(|e| format!("code on 2 MiB pages: {e}"));
    // Future mappings (iceoryx2's shared memory, made later) are locked too
    // only when the lock limit cannot make them fail.
    let mut limit = libc::rlimit { rlim_cur: 0, rlim_max: 0 };
    // SAFETY: `limit` is a valid, writable rlimit.
    let unlimited = (unsafe { libc::getrlimit(libc::RLIMIT_MEMLOCK, &raw mut limit) } == 0
        && limit.rlim_cur == libc::RLIM_INFINITY)
        || has_capability(CAP_IPC_LOCK);
    let flags = if unlimited { libc::MCL_CURRENT | libc::MCL_FUTURE } else { libc::MCL_CURRENT };
    // SAFETY: mlockall takes flags only.
    if unsafe { libc::mlockall(flags) } != 0 {
        refused.push(format!("locked memory (mlockall): {} (see `ulimit -l`)", errno()));
    } else if !unlimited {
        refused.push(format!(
            "locking future mappings: the lock limit is {} KiB (`ulimit -l`); only current memory is locked",
            limit.rlim_cur / 1024
        ));
    }
    let param = libc::sched_param { sched_priority: priority };
    // SAFETY: pid 0 is the calling process; `param` is a valid sched_param.
    if unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &raw const param) } != 0 {
        refused.push(format!("SCHED_FIFO priority {priority}: {} (needs CAP_SYS_NICE or `ulimit -r`)", errno()));
    }
    let mut g = inspect(std::process::id());
    (g.refused, g.huge_code_refused) = (refused, huge_code_refused);
    g
}

/// The calling thread leaves real time: the normal policy (`SCHED_OTHER`)
/// on every CPU the process could use when it first asked
/// ([`available_cpus`]), for work that must never delay a real-time process
/// (the verifier beside the world's tick loop). A thread that is not
/// real-time (`SCHED_FIFO` or `SCHED_RR`) is left as it is. Returns what
/// was refused.
#[must_use]
pub fn leave_real_time() -> Vec<String> {
    let mut refused = Vec::new();
    // SAFETY: pid 0 is the calling thread; returns a policy or -1.
    let policy = unsafe { libc::sched_getscheduler(0) } & !libc::SCHED_RESET_ON_FORK;
    if policy != libc::SCHED_FIFO && policy != libc::SCHED_RR {
        return refused;
    }
    let param = libc::sched_param { sched_priority: 0 };
    // SAFETY: pid 0 is the calling thread; `param` is a valid sched_param.
    if unsafe { libc::sched_setscheduler(0, libc::SCHED_OTHER, &raw const param) } != 0 {
        refused.push(format!("SCHED_OTHER: {}", std::io::Error::last_os_error()));
    }
    if let Err(e) = pin_calling_thread(&available_cpus()) {
        refused.push(format!("CPU affinity {}: {e}", cpu_list(&available_cpus())));
    }
    refused
}

/// Lets the calling thread run on `cpus` only (those below `CPU_SETSIZE`).
fn pin_calling_thread(cpus: &[usize]) -> std::io::Result<()> {
    // SAFETY: cpu_set_t is plain data; all-zero is the empty set.
    let mut set: libc::cpu_set_t = unsafe { std::mem::zeroed() };
    for &c in cpus.iter().filter(|&&c| c < libc::CPU_SETSIZE as usize) {
        // SAFETY: `set` is a valid cpu_set_t and c < CPU_SETSIZE.
        unsafe { libc::CPU_SET(c, &mut set) };
    }
    // SAFETY: pid 0 is the calling thread; `set` is valid for its size.
    if unsafe { libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &raw const set) } == 0 {
        Ok(())
    } else {
        Err(std::io::Error::last_os_error())
    }
}

/// What process `pid` holds now: policy, priority, CPUs and locked memory.
/// Fields the kernel will not tell stay at their defaults.
#[must_use]
pub fn inspect(pid: u32) -> Grant {
    let pid_t = pid as libc::pid_t;
    // SAFETY: sched_getscheduler takes a pid and returns a policy or -1.
    let policy = unsafe { libc::sched_getscheduler(pid_t) };
    let mut param = libc::sched_param { sched_priority: 0 };
    // SAFETY: `param` is a valid, writable sched_param.
    let priority = if unsafe { libc::sched_getparam(pid_t, &raw mut param) } == 0 { param.sched_priority } else { 0 };
    // SAFETY: cpu_set_t is plain data, written by sched_getaffinity.
    let mut set: libc::cpu_set_t = unsafe { std::mem::zeroed() };
    // SAFETY: `set` is valid and writable for its size.
    let cpus = if unsafe { libc::sched_getaffinity(pid_t, std::mem::size_of::<libc::cpu_set_t>(), &raw mut set) } == 0 {
        // SAFETY: `set` was filled by the kernel; CPU_ISSET only reads it.
        (0..libc::CPU_SETSIZE as usize).filter(|&c| unsafe { libc::CPU_ISSET(c, &set) }).collect()
    } else {
        Vec::new()
    };
    Grant {
        policy: policy_name(policy).into(),
        priority,
        cpus,
        locked_kib: status_kib(&format!("/proc/{pid}/status"), "VmLck:"),
        huge_code_kib: crate::huge_text::code_on_huge_pages_kib(pid),
        huge_code_refused: None,
        refused: Vec::new(),
    }
}

/// `CAP_IPC_LOCK`: locking memory beyond the limit.
const CAP_IPC_LOCK: u32 = 14;

/// Whether the calling process holds capability `cap` (in `CapEff`).
fn has_capability(cap: u32) -> bool {
    std::fs::read_to_string("/proc/self/status").ok().is_some_and(|s| {
        s.lines()
            .find_map(|l| l.strip_prefix("CapEff:"))
            .and_then(|v| u64::from_str_radix(v.trim(), 16).ok())
            .is_some_and(|mask| mask & (1 << cap) != 0)
    })
}

fn policy_name(policy: i32) -> &'static str {
    match policy & !libc::SCHED_RESET_ON_FORK {
        libc::SCHED_OTHER => "SCHED_OTHER",
        libc::SCHED_FIFO => "SCHED_FIFO",
        libc::SCHED_RR => "SCHED_RR",
        libc::SCHED_BATCH => "SCHED_BATCH",
        libc::SCHED_IDLE => "SCHED_IDLE",
        -1 => "unknown (process gone?)",
        _ => "other",
    }
}

/// The `field` line of `/proc` file `path` in kB (0: not there).
fn status_kib(path: &str, field: &str) -> u64 {
    std::fs::read_to_string(path)
        .ok()
        .and_then(|s| {
            s.lines()
                .find_map(|l| l.strip_prefix(field))
                .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
        })
        .unwrap_or(0)
}

/// The CPUs this process could use when it first asked (before any
/// [`request`] pinned it), in order: a sweep of runs places each run on
/// the same CPUs.
#[must_use]
pub fn available_cpus() -> Vec<usize> {
    static FIRST: std::sync::OnceLock<Vec<usize>> = std::sync::OnceLock::new();
    FIRST.get_or_init(|| inspect(std::process::id()).cpus).clone()
}

/// Where real time puts the agents relative to the world
/// (`world stress --rt-place`). The world always has the first CPU and
/// outranks every agent ([`WORLD_PRIORITY`] > [`AGENT_PRIORITY`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Placement {
    /// The world alone on the first CPU, the agents round-robin over the
    /// others (over all of them when there is one). The default.
    #[default]
    Apart,
    /// The agents over every CPU, the world's included: the first
    /// [`shared_split`] round-robin over the other CPUs, the rest on the
    /// world's, which runs them while the world sleeps (the world preempts
    /// them when it wakes). The futex path wakes the others first.
    Shared,
    /// The world and every agent on the first CPU: no wake-up crosses a
    /// CPU (on this project's VMs, waking a halted vCPU takes 35–50 µs).
    Together,
}

impl Placement {
    /// The option's name.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Apart => "apart",
            Self::Shared => "shared",
            Self::Together => "together",
        }
    }
}

/// The placement on `cpus`: the world on the first CPU, the agents as
/// `place` says. Returns the world's CPU set and agent i's.
#[must_use]
pub fn placement(cpus: &[usize], n_agents: usize, place: Placement) -> (Vec<usize>, Vec<Vec<usize>>) {
    let Some((&first, rest)) = cpus.split_first() else {
        return (Vec::new(), vec![Vec::new(); n_agents]);
    };
    if place == Placement::Shared && !rest.is_empty() {
        let split = shared_split(cpus.len(), n_agents);
        let at = |i: usize| if i < split { vec![rest[i % rest.len()]] } else { vec![first] };
        return (vec![first], (0..n_agents).map(at).collect());
    }
    let pool = match place {
        Placement::Apart if !rest.is_empty() => rest,
        Placement::Apart | Placement::Shared | Placement::Together => std::slice::from_ref(&first),
    };
    (vec![first], (0..n_agents).map(|i| vec![pool[i % pool.len()]]).collect())
}

/// The CPUs of a host's bridge under real time: every CPU of `cpus` but
/// the world's (`world`), all of them when that leaves none. With any
/// placement on two or more CPUs the bridge is off the CPU that keeps the
/// clock; with `together` it is alone on the others.
#[must_use]
pub fn bridge_cpus(cpus: &[usize], world: &[usize]) -> Vec<usize> {
    let others: Vec<usize> = cpus.iter().copied().filter(|c| !world.contains(c)).collect();
    if others.is_empty() { cpus.to_vec() } else { others }
}

/// Most agents `--rt-place auto` puts on one CPU with the world
/// ([`Placement::Together`]); more are [`Placement::Shared`].
pub const AUTO_TOGETHER_MAX: usize = 16;

/// `--rt-place auto`: the placement that measured fastest for `n_agents`
/// on `n_cpus` CPUs (docs/performance.md §3, 60 s at 1 kHz with the futex
/// path: at N = 8 `together` was late on 0.038 % of agent-ticks against
/// 0.20–0.24 % `shared`/`apart`; at N = 32 and 64 `shared` had the lowest
/// p50, and at N = 64 the fewest late agent-ticks, 1.2 % against 22–24 %).
/// One CPU leaves nothing to place: together.
#[must_use]
pub fn auto(n_cpus: usize, n_agents: usize) -> Placement {
    if n_cpus < 2 || n_agents <= AUTO_TOGETHER_MAX { Placement::Together } else { Placement::Shared }
}

/// The part of a fair share of the agents (N / CPUs) that
/// [`Placement::Shared`] puts on the world's CPU, the world's own work
/// taking the rest [per mille]: 700, so 0.35 N of two CPUs. Measured
/// (docs/performance.md §8 "The share of the world's CPU, again", with
/// the code on 2 MiB pages, which made the agents cheaper and left the
/// world's thread as it was; the shares alternated, 8 s runs): at N = 256
/// and 500 Hz 0.35 N was late on 0.16–0.63 % of agent-ticks in six runs,
/// 0.42 N (840, measured best before) on 0.21–20 % (two runs collapsed),
/// 0.28 N on 10–15 % in three; at N = 128 and 1 kHz 0.35 N on
/// 0.096–0.85 % (median 0.13 %), 0.42 N on 0.10–0.29 % (median 0.19 %).
pub const WORLD_CPU_SHARE_PER_MILLE: usize = 700;

/// With [`Placement::Shared`] on `n_cpus` CPUs: agents `0..split` run on
/// the CPUs other than the world's, the last
/// ⌊N × [`WORLD_CPU_SHARE_PER_MILLE`] / (1000 × n_cpus)⌋ on the world's,
/// which also runs the world. N when there is one CPU (nothing to split).
#[must_use]
pub fn shared_split(n_cpus: usize, n_agents: usize) -> usize {
    if n_cpus < 2 { n_agents } else { n_agents - n_agents * WORLD_CPU_SHARE_PER_MILLE / (1000 * n_cpus) }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn auto_places_few_agents_together_and_many_shared() {
        let table = [
            (2, 1, Placement::Together),
            (2, 8, Placement::Together),
            (2, AUTO_TOGETHER_MAX, Placement::Together),
            (2, AUTO_TOGETHER_MAX + 1, Placement::Shared),
            (2, 256, Placement::Shared),
            (1, 256, Placement::Together),
            (8, 64, Placement::Shared),
        ];
        for (cpus, n, want) in table {
            assert_eq!(auto(cpus, n), want, "{n} agents on {cpus} CPUs");
        }
    }

    #[test]
    fn the_bridge_runs_off_the_world_s_cpu_when_there_is_another() {
        let table: [(&[usize], &[usize], &[usize]); 5] = [
            (&[0, 1], &[0], &[1]),
            (&[0, 1, 2, 3], &[0], &[1, 2, 3]),
            (&[3, 5], &[5], &[3]),
            (&[0], &[0], &[0]),
            (&[0, 1], &[], &[0, 1]),
        ];
        for (cpus, world, want) in table {
            assert_eq!(bridge_cpus(cpus, world), want, "CPUs {cpus:?}, the world on {world:?}");
        }
    }

    #[test]
    fn inspects_the_calling_process() {
        let g = inspect(std::process::id());
        assert!(!g.policy.is_empty() && g.policy != "unknown (process gone?)");
        assert!(!g.cpus.is_empty(), "a running process runs on some CPU");
    }

    /// A thread that was pinned to one CPU at `SCHED_FIFO` (when the OS
    /// allows it) is back at the normal policy on every CPU afterwards.
    #[test]
    fn a_thread_leaves_real_time() {
        let cpus = available_cpus();
        std::thread::spawn(move || {
            pin_calling_thread(&cpus[..1]).expect("pinned");
            let fifo = libc::sched_param { sched_priority: 1 };
            // SAFETY: pid 0 is the calling thread; `fifo` is a valid sched_param.
            let _ = unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &raw const fifo) };
            assert!(leave_real_time().is_empty(), "lowering one's own policy is always allowed");
            // SAFETY: gettid takes no arguments and cannot fail.
            let tid = unsafe { libc::gettid() } as u32;
            let g = inspect(tid);
            assert_eq!((g.policy.as_str(), g.priority), ("SCHED_OTHER", 0));
            assert_eq!(g.cpus, cpus);
        })
        .join()
        .unwrap();
    }

    #[test]
    fn placement_keeps_the_world_alone_when_it_can() {
        let (w, a) = placement(&[0, 1], 3, Placement::Apart);
        assert_eq!(w, vec![0]);
        assert_eq!(a, vec![vec![1], vec![1], vec![1]]);
        let (w, a) = placement(&[2, 5, 7], 4, Placement::Apart);
        assert_eq!(w, vec![2]);
        assert_eq!(a, vec![vec![5], vec![7], vec![5], vec![7]]);
        let (w, a) = placement(&[3], 2, Placement::Apart);
        assert_eq!((w, a), (vec![3], vec![vec![3], vec![3]]));
    }

    #[test]
    fn shared_and_together_place_agents_on_the_worlds_cpu() {
        let (w, a) = placement(&[0, 1], 3, Placement::Shared);
        assert_eq!(w, vec![0]);
        assert_eq!(a, vec![vec![1], vec![1], vec![0]], "⌊3 × 0.35⌋ = 1 on the world's CPU");
        let (_, a) = placement(&[0, 1], 5, Placement::Shared);
        assert_eq!(a, [1, 1, 1, 1, 0].map(|c| vec![c]), "⌊5 × 0.35⌋ = 1 on the world's CPU");
        let (_, a) = placement(&[4, 5, 6], 7, Placement::Shared);
        assert_eq!(a, [5, 6, 5, 6, 5, 6, 4].map(|c| vec![c]), "⌊7 × 0.23⌋ = 1 on the world's CPU");
        assert_eq!(shared_split(2, 128), 84, "⌊128 × 0.35⌋ = 44 with the world");
        assert_eq!(shared_split(1, 5), 5);
        let (w, a) = placement(&[2, 5, 7], 2, Placement::Together);
        assert_eq!((w, a), (vec![2], vec![vec![2], vec![2]]));
        let (w, a) = placement(&[], 1, Placement::Shared);
        assert_eq!((w, a), (vec![], vec![vec![]]));
    }
}
