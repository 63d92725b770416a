//! End-to-end tests of the futex wake path (`--wake futex`): the same
//! trajectory as in-process, and every fault detected as on the events path
//! (a dead agent, a stopped one and its recovery, a forged command), with
//! thousands of ticks at N = 64 and no lost wake-up, and nothing left in
//! /dev/shm.

mod common;

use std::time::Duration;

use common::{
    Scratch, agent_pid, leftovers, processes_of, run_name, scenario, signal, spawn_realtime, wait_for, world,
};
use serde_json::Value;

/// `world run swap.toml --wake futex` for 1.5 s with `extra`: (exit code,
/// summary, stderr).
fn run_futex(name: &str, dir: &Scratch, extra: &[&str]) -> (i32, Value, String) {
    let sum = dir.path(&format!("{name}.json"));
    let out = world()
        .arg("run")
        .arg(scenario("swap.toml"))
        .args(["--run-name", name, "--duration", "1.5", "--wake", "futex", "--summary"])
        .arg(&sum)
        .args(extra)
        .output()
        .expect("world runs");
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    let v = std::fs::read_to_string(&sum).ok().and_then(|t| serde_json::from_str(&t).ok()).unwrap_or(Value::Null);
    (out.status.code().unwrap_or(-1), v, err)
}

/// `world SUBCOMMAND scenarios/stress.toml ARGS…` started in the
/// background, stdout to `stdout`, stderr discarded; killed if dropped.
fn spawn_on_stress(subcommand: &str, args: &[&str], stdout: std::process::Stdio) -> common::Killed {
    let mut cmd = world();
    cmd.arg(subcommand).arg(scenario("stress.toml")).args(args);
    common::Killed(cmd.stdout(stdout).stderr(std::process::Stdio::null()).spawn().expect("world starts"))
}

/// The summary's faults as (kind, agent).
fn faults(v: &Value) -> Vec<(String, u64)> {
    v["faults"].as_array().map_or_else(Vec::new, |a| {
        a.iter()
            .map(|e| (e["kind"].as_str().unwrap_or_default().to_owned(), e["agents"][0].as_u64().unwrap_or(u64::MAX)))
            .collect()
    })
}

/// No file of the run (the wake segment included) and no process remains.
fn assert_clean(run: &str) {
    let segment = safeswarm_wire::wake::path(&safeswarm_wire::RunName::new(run).expect("a run name"));
    assert!(wait_for(Duration::from_secs(3), || leftovers(run).is_empty()), "left: {:?}", leftovers(run));
    assert!(!segment.exists(), "the wake segment {} was left", segment.display());
    assert!(processes_of(run).is_empty(), "alive: {:?}", processes_of(run));
}

#[test]
fn a_futex_lockstep_recording_is_byte_identical_to_in_process() {
    let dir = Scratch::new("wake-lockstep");
    let (local, remote) = (dir.path("local.csv"), dir.path("futex.csv"));
    let out = world()
        .arg("run")
        .arg(scenario("swap.toml"))
        .args(["--in-process", "--duration", "1.5", "--summary"])
        .arg(dir.path("local.json"))
        .arg("--record")
        .arg(&local)
        .output()
        .expect("world runs");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let name = run_name("wake-lockstep");
    let (code, v, err) = run_futex(&name, &dir, &["--record", remote.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(v["ticks"], 1501);
    assert!(std::fs::read(&local).unwrap() == std::fs::read(&remote).unwrap(), "the recordings differ");
    assert_clean(&name);
}

#[test]
fn a_dead_agent_is_detected_and_the_others_stay_safe() {
    let dir = Scratch::new("wake-dead");
    let name = run_name("wake-exit");
    let (code, v, err) = run_futex(&name, &dir, &["--inject", "3:exit@300"]);
    assert_eq!(code, 4, "{err}");
    assert!(faults(&v).contains(&("agent_dead".into(), 3)), "{:?}", faults(&v));
    assert_eq!(v["ticks"], 1501, "the others ran to the end");
    assert_eq!(v["safety_violations"], 0);
    assert_clean(&name);

    let name = run_name("wake-restart");
    let (code, v, err) = run_futex(&name, &dir, &["--inject", "3:exit@300", "--restart-dead"]);
    assert_eq!(code, 4, "{err}");
    let f = faults(&v);
    assert!(f.contains(&("agent_restarted".into(), 3)), "{f:?}");
    assert!(f.contains(&("agent_recovered".into(), 3)), "the new agent 3 counts itself in again: {f:?}");
    assert_clean(&name);

    let name = run_name("wake-kill");
    let (sum, rec) = (dir.path("kill.json"), dir.path("kill.csv"));
    let mut w = spawn_realtime(
        &name,
        "4",
        &["--wake", "futex", "--summary", sum.to_str().unwrap(), "--record", rec.to_str().unwrap()],
    );
    common::wait_ticking(&rec);
    signal(agent_pid(&name, "5").expect("agent 5 runs"), "KILL");
    assert!(wait_for(Duration::from_secs(60), || matches!(w.0.try_wait(), Ok(Some(_)))));
    assert_eq!(w.0.try_wait().unwrap().and_then(|s| s.code()), Some(4), "degraded");
    let v: Value = serde_json::from_str(&std::fs::read_to_string(&sum).unwrap()).unwrap();
    assert!(faults(&v).contains(&("agent_dead".into(), 5)), "{:?}", faults(&v));
    assert_eq!(v["ticks"], 4001, "the others ran to the end");
    assert_eq!(v["safety_violations"], 0, "and stayed safe");
    assert_clean(&name);
}

#[test]
fn a_stopped_agent_is_hung_and_recovers_after_sigcont() {
    let dir = Scratch::new("wake-stop");
    let name = run_name("wake-stop");
    let (sum, rec) = (dir.path("stop.json"), dir.path("stop.csv"));
    let mut w = spawn_realtime(
        &name,
        "6",
        &["--wake", "futex", "--summary", sum.to_str().unwrap(), "--record", rec.to_str().unwrap()],
    );
    common::wait_ticking(&rec);
    let pid = agent_pid(&name, "5").expect("agent 5 runs");
    signal(pid, "STOP");
    // The pause is the test's subject: a second stopped, long past the
    // agent timeout, then continued.
    std::thread::sleep(Duration::from_millis(1000));
    signal(pid, "CONT");
    assert!(wait_for(Duration::from_secs(60), || matches!(w.0.try_wait(), Ok(Some(_)))));
    assert_eq!(w.0.try_wait().unwrap().and_then(|s| s.code()), Some(4), "degraded");
    let v: Value = serde_json::from_str(&std::fs::read_to_string(&sum).unwrap()).unwrap();
    let f = faults(&v);
    assert!(f.contains(&("agent_hung".into(), 5)), "{f:?}");
    assert!(f.contains(&("agent_recovered".into(), 5)), "the agent rejoined after SIGCONT: {f:?}");
    assert_eq!(v["safety_violations"], 0);
    assert_clean(&name);
}

#[test]
fn a_forged_command_is_rejected_on_the_futex_path() {
    let dir = Scratch::new("wake-forged");
    let (clean, forged) = (dir.path("clean.csv"), dir.path("forged.csv"));
    let clean_run = run_name("wake-forged-clean");
    let (code, _, err) = run_futex(&clean_run, &dir, &["--record", clean.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    let name = run_name("wake-forged");
    let (code, v, err) = run_futex(&name, &dir, &["--inject", "3:hash@400", "--record", forged.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    assert!(v["rejected_messages"].as_u64() >= Some(1), "{}", v["rejected_messages"]);
    assert!(std::fs::read(&clean).unwrap() == std::fs::read(&forged).unwrap(), "the forged command was integrated");
    assert_clean(&clean_run);
    assert_clean(&name);
}

/// 64 agent processes, 3001 lockstep ticks: a lost wake-up of an agent or
/// of the world would cost the agent timeout and show as a hung agent.
#[test]
fn thousands_of_lockstep_ticks_at_64_agents_lose_no_wake_up() {
    let dir = Scratch::new("wake-64");
    let name = run_name("wake-64");
    let sum = dir.path("64.json");
    let run = ["--run-name", &name, "--agents", "64", "--duration", "3", "--wake", "futex"];
    let summary = ["--agent-timeout-ms", "10000", "--summary", sum.to_str().unwrap()];
    let mut child = spawn_on_stress("run", &[&run[..], &summary].concat(), std::process::Stdio::null());
    assert!(wait_for(Duration::from_secs(600), || matches!(child.0.try_wait(), Ok(Some(_)))), "the run never ended");
    assert_eq!(child.0.try_wait().unwrap().and_then(|s| s.code()), Some(0));
    let v: Value = serde_json::from_str(&std::fs::read_to_string(&sum).unwrap()).unwrap();
    assert_eq!(v["ticks"], 3001);
    assert!(faults(&v).is_empty(), "{:?}", faults(&v));
    assert_clean(&name);
}

#[test]
fn futex_refuses_a_run_with_none_of_the_worlds_own_agents_here() {
    // A foreign program knows only the events, and agents behind a bridge
    // wake on its events only: with every agent one or the other, refused
    // before any process or port is made.
    let all = "0,1,2,3,4,5,6,7";
    let cases: [(&str, &[&str], &str); 2] = [
        ("wake-foreign", &["--agent-bin", "/bin/true"], "--agent-bin"),
        ("wake-remote", &["--listen", "tcp/127.0.0.1:17447", "--remote", all, "--insecure-plaintext-link"], "--remote"),
    ];
    for (tag, args, flag) in cases {
        let name = run_name(tag);
        let out = world()
            .arg("run")
            .arg(scenario("swap.toml"))
            .args(["--run-name", &name, "--wake", "futex"])
            .args(args)
            .output()
            .expect("world runs");
        assert_eq!(out.status.code(), Some(2), "{flag}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains("--wake futex") && err.contains(flag), "{err}");
        assert_clean(&name);
    }
}

/// One agent run by a program of the user's (here a script that starts
/// the agent program, which would join the segment if the world had not
/// marked its slot) wakes on its events; the three others answer on the
/// segment (`--wake auto`): no warning, every agent answering, in lockstep
/// and in real time; and when the outside agent or one inside exits, hangs
/// or lies mid-run, that is the one fault and the others run on, safe.
#[test]
fn one_users_program_leaves_the_other_agents_on_the_segment() {
    let dir = Scratch::new("wake-mixed");
    let sc = common::cross_with_agent_1_script(&dir, "");
    let lockstep: &[&str] = &["--mode", "lockstep"];
    let realtime: &[&str] = &["--mode", "realtime", "--rate-hz", "200"];
    // (mode, --inject, the one fault and its agent, the exit code)
    let cases = [
        (lockstep, None, None, 0),
        (realtime, None, None, 0),
        (realtime, Some("1:exit@100"), Some(("agent_dead", 1)), 4),
        (lockstep, Some("2:exit@100"), Some(("agent_dead", 2)), 4),
        (lockstep, Some("1:hang@100"), Some(("agent_hung", 1)), 4),
        (realtime, Some("2:nan@100"), Some(("agent_invalid", 2)), 4),
    ];
    for (mode, inject, fault, code) in cases {
        let name = run_name("wake-mixed");
        let sum = dir.path(&format!("{name}.json"));
        let mut cmd = world();
        cmd.arg("run").arg(&sc).args(["--run-name", &name, "--duration", "0.5", "--summary"]).arg(&sum).args(mode);
        if let Some(f) = inject {
            cmd.args(["--inject", f]);
        }
        let out = cmd.output().expect("world runs");
        let (err, case) = (String::from_utf8_lossy(&out.stderr), format!("{mode:?} {inject:?}"));
        assert_eq!(out.status.code(), Some(code), "{case}: {err}");
        assert!(err.contains("round trip (futex wake)"), "{case}: {err}");
        // Counted as they answered in their slots: a faulty one had.
        assert!(err.contains("agents on the segment: 3 of 4 (the others on their events)"), "{case}: {err}");
        assert!(!err.contains("warning"), "agent 1 stays on its events without a word: {err}");
        let v: Value = serde_json::from_str(&std::fs::read_to_string(&sum).expect("summary")).expect("json");
        let want: Vec<(String, u64)> = fault.map(|(kind, i)| (kind.to_owned(), i)).into_iter().collect();
        assert_eq!(faults(&v), want, "{case}: {v}");
        assert_eq!((&v["ticks"], &v["safety_violations"]), (&Value::from(501), &Value::from(0)), "{case}: {v}");
        // Real time on a shared machine misses some deadlines; an agent
        // nobody wakes would miss every one.
        let misses: Vec<u64> =
            v["deadline_misses_per_agent"].as_array().unwrap().iter().filter_map(Value::as_u64).collect();
        let sound = |i: &usize| fault.is_none_or(|(_, f)| f != *i as u64);
        assert!((0..4).filter(sound).all(|i| misses[i] < 250), "{case}: an agent missed half of 501 ticks: {misses:?}");
        assert_clean(&name);
    }
}

/// `--rt --rt-place shared`: agents 0..4 run off the world's CPU and are
/// woken a chunk at a time as soon as their samples are out, agents 4..6
/// share the world's CPU and are woken after the rest (the last wave).
/// Every agent of every wave answers its ticks (an agent whose wave were never woken would
/// miss every tick: it reads only when its 100 ms poll ends), and a killed
/// agent of the first wave is found dead while the others stay safe.
#[test]
fn shared_placement_wakes_both_waves_and_survives_a_dead_agent() {
    let dir = Scratch::new("wake-waves");
    let name = run_name("wake-waves");
    let report = dir.path("waves.json");
    let run = ["--run-name", &name, "--rate-hz", "200", "--agents", "6", "--duration", "3", "--floor-s", "0"];
    let waves = ["--rt", "--rt-place", "shared", "--wake", "futex", "--json"];
    let out = std::fs::File::create(&report).expect("report file");
    let mut child = spawn_on_stress("stress", &[&run[..], &waves].concat(), out.into());
    let all = || (0..6).all(|i| agent_pid(&name, &i.to_string()).is_some());
    assert!(wait_for(Duration::from_secs(20), all), "the agents never started");
    // `world stress` records nothing and prints only at its end, so no
    // file or line says that its waves tick: this second is the margin for
    // the agents' hellos (the run lasts 3 s), the one fixed wait left.
    std::thread::sleep(Duration::from_millis(1000));
    signal(agent_pid(&name, "1").expect("agent 1"), "KILL");
    assert!(wait_for(Duration::from_secs(60), || matches!(child.0.try_wait(), Ok(Some(_)))), "the run never ended");
    assert_eq!(child.0.try_wait().unwrap().and_then(|s| s.code()), Some(4), "degraded");
    let v: Value = serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    assert!(faults(&v).contains(&("agent_dead".into(), 1)), "{:?}", faults(&v));
    assert_eq!(faults(&v).len(), 1, "no other fault: {:?}", faults(&v));
    assert_eq!(v["ticks"], 601, "the others ran to the end");
    assert_eq!(v["safety_violations"], 0, "and stayed safe");
    let per_agent: Vec<u64> =
        v["misses"]["per_agent"].as_array().unwrap().iter().map(|m| m.as_u64().unwrap()).collect();
    for (i, m) in per_agent.iter().enumerate().filter(|(i, _)| *i != 1) {
        assert!(*m < 300, "agent {i} missed {m} of 601 ticks: its wave was not woken ({per_agent:?})");
    }
    let rt = &v["rt"];
    assert_eq!(rt["placement"], "shared");
    assert_eq!(rt["idle"]["asked"], "poll", "--rt holds idle CPUs polling by default");
    let device = safeswarm_os::idle::DEVICE;
    // SAFETY: geteuid takes no arguments and cannot fail.
    let can = unsafe { libc::geteuid() } == 0
        && std::path::Path::new(device).exists()
        && std::fs::read_to_string(safeswarm_os::idle::DRIVER).is_ok_and(|d| d.trim() != "none");
    if can {
        assert_eq!((&rt["idle"]["held_us"], &rt["idle"]["refused"]), (&Value::from(0), &Value::Null), "{rt}");
    } else {
        assert!(rt["idle"]["refused"].as_str().is_some_and(|r| r.contains(device)), "{rt}");
    }
    let cpus: Vec<&Value> = rt["agents"].as_array().unwrap().iter().map(|a| &a["cpus"]).collect();
    let n_cpus = safeswarm_os::rt::available_cpus().len();
    if n_cpus >= 2 {
        // Two CPUs: ⌊6 × 0.35⌋ = 2 agents with the world, 4 off its CPU.
        let split = safeswarm_os::rt::shared_split(n_cpus, 6);
        for (i, c) in cpus.iter().enumerate().filter(|(i, _)| *i != 1) {
            let on_world = *c == &rt["world"]["cpus"];
            assert_eq!(on_world, i >= split, "agent {i} on CPUs {c} (the world's: {})", rt["world"]["cpus"]);
        }
    }
    assert_clean(&name);
}

/// `--rt --rt-idle sleep` asks the kernel for nothing and says so.
#[test]
fn rt_idle_sleep_makes_no_request() {
    let name = run_name("wake-idle-sleep");
    let out = world()
        .arg("stress")
        .arg(scenario("stress.toml"))
        .args(["--run-name", &name, "--rate-hz", "200", "--agents", "2", "--duration", "0.3", "--floor-s", "0"])
        .args(["--rt", "--rt-idle", "sleep", "--json"])
        .output()
        .expect("world runs");
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    let v: Value = serde_json::from_slice(&out.stdout).expect("a JSON report");
    let idle = &v["rt"]["idle"];
    assert_eq!(idle, &serde_json::json!({"asked": "sleep", "held_us": null, "driver": null, "refused": null}));
    assert_clean(&name);
}

/// The file offset of the first 2 MiB-aligned 2 MiB inside the first
/// executable loadable segment of ELF file `elf` (`None`: there is none).
fn first_huge_code_offset(elf: &[u8]) -> Option<usize> {
    const HUGE: usize = 2 << 20;
    let u16_at = |at: usize| Some(u16::from_le_bytes(elf.get(at..at + 2)?.try_into().ok()?) as usize);
    let u64_at = |at: usize| Some(u64::from_le_bytes(elf.get(at..at + 8)?.try_into().ok()?) as usize);
    let (phoff, phentsize, phnum) = (u64_at(0x20)?, u16_at(0x36)?, u16_at(0x38)?);
    (0..phnum).map(|i| phoff + i * phentsize).find_map(|ph| {
        let (kind, flags) = (u16_at(ph)?, u16_at(ph + 4)?);
        let (offset, size) = (u64_at(ph + 8)?, u64_at(ph + 32)?);
        let first = offset.next_multiple_of(HUGE);
        (kind == 1 && flags & 1 == 1 && first + HUGE <= offset + size).then_some(first)
    })
}

/// Whether this kernel maps program `exe`'s code on 2 MiB pages on
/// request, asked independently of the program: this test process maps
/// the first aligned 2 MiB of its code (readable and executable, at a
/// 2 MiB-aligned address), asks for `MADV_COLLAPSE` (Linux 6.1), and reads
/// back from `/proc/self/smaps` whether that range is now mapped 2 MiB at
/// a time (the file's filesystem must hold large folios). The file is
/// written back first, as the world does before its second ask
/// (`os/src/huge_text.rs`, `retry_written`): a binary just built still
/// has dirty pages in the page cache, which the kernel does not collapse.
fn huge_pages_on_request(exe: &std::path::Path) -> bool {
    const HUGE: usize = 2 << 20;
    let Some(offset) = std::fs::read(exe).ok().as_deref().and_then(first_huge_code_offset) else { return false };
    let Ok(file) = std::fs::File::open(exe) else { return false };
    if file.sync_data().is_err() {
        return false;
    }
    let fd = std::os::fd::AsRawFd::as_raw_fd(&file);
    let (none, rx) = (libc::PROT_NONE, libc::PROT_READ | libc::PROT_EXEC);
    // SAFETY: a fresh private reservation, then a private map of the file
    // inside it; never executed, read only through /proc; unmapped before
    // returning.
    unsafe {
        let room = libc::mmap(std::ptr::null_mut(), 2 * HUGE, none, libc::MAP_PRIVATE | libc::MAP_ANONYMOUS, -1, 0);
        if room == libc::MAP_FAILED {
            return false;
        }
        let at = (room as usize).next_multiple_of(HUGE);
        let map = libc::mmap(at as *mut libc::c_void, HUGE, rx, libc::MAP_PRIVATE | libc::MAP_FIXED, fd, offset as i64);
        let advised = map != libc::MAP_FAILED && libc::madvise(map, HUGE, 25 /* MADV_COLLAPSE */) == 0;
        let mapped = advised && pmd_mapped_kib(at) > 0;
        libc::munmap(room, 2 * HUGE);
        mapped
    }
}

/// `FilePmdMapped` of this process's mapping that starts at `at` [KiB].
fn pmd_mapped_kib(at: usize) -> u64 {
    let smaps = std::fs::read_to_string("/proc/self/smaps").unwrap_or_default();
    let start = format!("{at:x}-");
    // The mapping's fields follow its line, up to its `VmFlags`.
    let block = smaps.lines().skip_while(|l| !l.starts_with(&start)).take_while(|l| !l.starts_with("VmFlags"));
    let kib = block.filter_map(|l| l.strip_prefix("FilePmdMapped:")).next().unwrap_or("0");
    kib.trim().trim_end_matches("kB").trim().parse().unwrap_or(0)
}

/// `--rt` maps the world's and every agent's code on 2 MiB pages
/// (docs/runtime.md §25) and reports how much, read back from the kernel,
/// as this test finds the kernel does with the same file.
#[test]
fn real_time_puts_the_code_on_huge_pages() {
    let can = huge_pages_on_request(std::path::Path::new(env!("CARGO_BIN_EXE_world")));
    assert_huge_code("wake-huge-code", false, can);
}

/// A world (and its agents) whose huge pages are disabled
/// (`PR_SET_THP_DISABLE`, inherited by every child): the world says so
/// once, the agents do not repeat it, and the run goes on on 4 KiB pages.
#[test]
fn a_program_that_cannot_be_on_huge_pages_says_so_once() {
    assert_huge_code("wake-huge-off", true, false);
}

/// Without `--rt` the world and its own agents put their code on 2 MiB
/// pages too (docs/runtime.md §25), without a word. The run is of a fresh
/// copy of the program, the probe of another: a file whose page cache
/// holds 2 MiB folios is mapped so by every process that maps it, asked
/// or not (a collapse re-maps it in the processes mapping it already), so
/// one ask, the world's or an agent's, puts every process of the run on
/// them: the test fails with neither (0 KiB), not without one of them.
/// The world's ask is for runs of a user's agent program, the agents'
/// for agents a joining host's bridge spawns.
#[test]
fn without_real_time_the_agents_code_is_on_huge_pages_too() {
    let dir = Scratch::new("wake-huge-lockstep");
    let (probe, exe) = (dir.path("probe"), dir.path("world"));
    for copy in [&probe, &exe] {
        common::install_executable(std::path::Path::new(env!("CARGO_BIN_EXE_world")), copy, 0o700);
    }
    let can = huge_pages_on_request(&probe);
    let name = run_name("wake-huge-lockstep");
    let mut cmd = common::binary(&exe);
    cmd.arg("run").arg(scenario("stress.toml")).args(["--run-name", &name, "--agents", "2"]);
    cmd.args(["--mode", "realtime", "--rate-hz", "200", "--duration", "2"]);
    let mut run =
        common::Killed(cmd.stdout(std::process::Stdio::null()).stderr(std::process::Stdio::piped()).spawn().unwrap());
    let huge = |id: &str| agent_pid(&name, id).map_or(0, safeswarm_os::huge_text::code_on_huge_pages_kib);
    if can {
        let both = || huge("0") >= 2048 && huge("1") >= 2048;
        assert!(
            wait_for(Duration::from_secs(20), both),
            "agents' code on huge pages: {} / {} KiB",
            huge("0"),
            huge("1")
        );
        let world_kib = safeswarm_os::huge_text::code_on_huge_pages_kib(run.0.id());
        assert!(world_kib >= 2048, "the world's code on huge pages: {world_kib} KiB");
    }
    assert!(wait_for(Duration::from_secs(60), || matches!(run.0.try_wait(), Ok(Some(_)))), "the run never ended");
    let mut err = String::new();
    let _ = std::io::Read::read_to_string(&mut run.0.stderr.take().expect("stderr"), &mut err);
    assert_eq!(run.0.try_wait().ok().flatten().and_then(|s| s.code()), Some(0), "{err}");
    assert!(!err.contains("2 MiB pages"), "nothing is said without --rt: {err}");
    assert_clean(&name);
}

/// Runs `world stress --rt` with four agents (`disabled`: with huge pages
/// disabled for the world and its children) and checks each grant
/// against `can`, whether the kernel maps the code on 2 MiB pages.
fn assert_huge_code(test: &str, disabled: bool, can: bool) {
    let name = run_name(test);
    let mut cmd = world();
    if disabled {
        // SAFETY: prctl is async-signal-safe and touches no memory of the
        // parent; it only sets a flag of the child about to exec.
        unsafe {
            std::os::unix::process::CommandExt::pre_exec(&mut cmd, || {
                if libc::prctl(libc::PR_SET_THP_DISABLE, 1, 0, 0, 0) == 0 {
                    Ok(())
                } else {
                    Err(std::io::Error::last_os_error())
                }
            });
        }
    }
    let out = cmd
        .arg("stress")
        .arg(scenario("stress.toml"))
        .args(["--run-name", &name, "--rate-hz", "200", "--agents", "4", "--duration", "0.3", "--floor-s", "0"])
        .args(["--rt", "--json"])
        .output()
        .expect("world runs");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{err}");
    let v: Value = serde_json::from_slice(&out.stdout).expect("a JSON report");
    let rt = &v["rt"];
    assert_eq!(rt["world"]["huge_code_refused"].is_null(), can, "{rt}");
    let all: Vec<&Value> = std::iter::once(&rt["world"]).chain(rt["agents"].as_array().expect("agents")).collect();
    assert_eq!(all.len(), 5, "{rt}");
    for g in all {
        let kib = g["huge_code_kib"].as_u64().expect("huge_code_kib");
        if can {
            // The binaries' code is over 4 MiB: at least one aligned 2 MiB.
            assert!(kib >= 2048 && kib.is_multiple_of(2048), "{kib} KiB on huge pages: {g}\n{err}");
        } else {
            assert_eq!(kib, 0, "{g}");
        }
    }
    let said = err.matches("code on 2 MiB pages").count();
    assert_eq!(said, usize::from(!can), "the refusal is said once, by the world: {err}");
    assert_clean(&name);
}

#[test]
fn rt_options_without_rt_are_refused() {
    for option in [["--rt-place", "together"], ["--rt-idle", "sleep"]] {
        let out = world()
            .arg("stress")
            .arg(scenario("stress.toml"))
            .args(["--rate-hz", "100", "--duration", "1"])
            .args(option)
            .output()
            .expect("world runs");
        assert_eq!(out.status.code(), Some(2), "{option:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(&option.join(" ")) && err.contains("needs --rt"), "{option:?}: {err}");
    }
}
