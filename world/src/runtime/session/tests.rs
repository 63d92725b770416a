//! Dropping a session, whatever happened before, stops every child and
//! leaves no file of the run behind.

use std::os::unix::fs::PermissionsExt as _;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use safeswarm_wire::RunName;
use safeswarm_wire::naming::namespace_files;

use super::*;
use safeswarm_host::NamespaceError;

/// A scratch directory removed however the test ends.
struct Scratch(PathBuf);

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// A stand-in `agent` that never connects: it waits 60 s (the session must
/// stop it long before).
fn idle_agent(dir: &Path) -> PathBuf {
    let exe = dir.join("agent");
    std::fs::write(&exe, "#!/bin/sh\nexec sleep 60\n").expect("script");
    std::fs::set_permissions(&exe, std::fs::Permissions::from_mode(0o700)).expect("chmod");
    exe
}

fn alive(pid: u32) -> bool {
    // The children are reaped by the session, so a stopped one is gone.
    std::path::Path::new(&format!("/proc/{pid}")).exists()
}

fn files_of(run: &RunName) -> Vec<PathBuf> {
    let (mut shm, root) = namespace_files(run);
    shm.extend(root.filter(|r| r.exists()));
    shm
}

#[test]
fn dropping_a_session_stops_its_children_and_removes_its_files() {
    let scratch = Scratch(std::env::temp_dir().join(format!("safeswarm-session-{}", std::process::id())));
    std::fs::create_dir_all(&scratch.0).expect("dir");
    let scenario_path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/two-agents.toml");
    let scenario = Scenario::load(&scenario_path).expect("scenario");
    let run = RunName::new(&format!("session{}", std::process::id())).expect("run name");
    let mut o = MultiOptions::new(run.clone());
    o.exe = idle_agent(&scratch.0);
    let session = Session::open(&scenario, &o).expect("session");
    let pids: Vec<u32> = (0..scenario.system.n_agents()).map(|i| session.children.pid(i).expect("spawned")).collect();
    assert!(pids.iter().all(|&p| alive(p)), "the agents run while the session is open");
    assert!(!files_of(&run).is_empty(), "the open session has its namespace");
    let start = Instant::now();
    drop(session);
    let stopped_within = start.elapsed();
    let left: Vec<u32> = pids.iter().copied().filter(|&p| alive(p)).collect();
    assert_eq!(left, Vec::<u32>::new(), "agents still running after the drop");
    assert_eq!(files_of(&run), Vec::<PathBuf>::new(), "files of the run left after the drop");
    // Bounded by the session's own grace periods, not by the children.
    assert!(stopped_within < Duration::from_secs(30), "the drop waited {stopped_within:?}");
}

#[test]
fn a_second_session_of_one_name_is_refused_as_bad_input() {
    use safeswarm_wire::exit::HasExitCode;
    let scratch = Scratch(std::env::temp_dir().join(format!("safeswarm-session2-{}", std::process::id())));
    std::fs::create_dir_all(&scratch.0).expect("dir");
    let scenario_path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/two-agents.toml");
    let scenario = Scenario::load(&scenario_path).expect("scenario");
    let run = RunName::new(&format!("sessiontwo{}", std::process::id())).expect("run name");
    let mut o = MultiOptions::new(run.clone());
    o.exe = idle_agent(&scratch.0);
    let first = Session::open(&scenario, &o).expect("first session");
    let second = Session::open(&scenario, &o);
    let code = second.as_ref().err().map(HasExitCode::exit_code);
    let in_use =
        matches!(&second, Err(RunError::Namespace(NamespaceError::InUse { pid, .. })) if *pid == std::process::id());
    drop((second, first));
    assert_eq!(files_of(&run), Vec::<PathBuf>::new(), "files of the run left");
    assert!(in_use, "the second session names the first one's pid");
    assert_eq!(code, Some(safeswarm_wire::exit::USAGE));
}
