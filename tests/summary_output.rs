//! Where a summary goes, as a person at a terminal meets it (issue 30):
//! `--summary FILE` writes it and says where; without it the JSON goes to
//! stdout when stdout is a pipe or a file, and on a terminal it is held
//! back (one line says how to get it) instead of pouring out after the run.

mod common;

use std::fs::File;
use std::io::Read as _;
use std::os::fd::{FromRawFd as _, OwnedFd};
use std::process::Stdio;

use common::{Scratch, scenario, world};

/// A pseudo-terminal: its controller and the path of its terminal end.
fn pty() -> (File, String) {
    // SAFETY: posix_openpt returns a new descriptor or -1; nothing else is touched.
    let fd = unsafe { libc::posix_openpt(libc::O_RDWR | libc::O_NOCTTY) };
    assert!(fd >= 0, "posix_openpt: {}", std::io::Error::last_os_error());
    // SAFETY: `fd` is a valid descriptor this function owns from here on.
    let controller = File::from(unsafe { OwnedFd::from_raw_fd(fd) });
    let mut name = [0 as libc::c_char; 128];
    // SAFETY: `fd` is the controller just opened; `name` is writable for its length.
    let ok = unsafe {
        libc::grantpt(fd) == 0 && libc::unlockpt(fd) == 0 && libc::ptsname_r(fd, name.as_mut_ptr(), name.len()) == 0
    };
    assert!(ok, "grantpt/unlockpt/ptsname_r: {}", std::io::Error::last_os_error());
    // SAFETY: ptsname_r wrote a NUL-terminated path into `name`.
    let path = unsafe { std::ffi::CStr::from_ptr(name.as_ptr()) }.to_string_lossy().into_owned();
    (controller, path)
}

/// What `cmd` wrote to a terminal as its stdout, and its stderr.
fn on_a_terminal(cmd: &mut std::process::Command) -> (Option<i32>, String, String) {
    let (mut controller, path) = pty();
    let terminal = std::fs::OpenOptions::new().read(true).write(true).open(&path).expect("the terminal end");
    let child = cmd.stdout(terminal).stderr(Stdio::piped()).stdin(Stdio::null()).spawn().expect("starts");
    // The command keeps its copy of the terminal end until told otherwise.
    cmd.stdout(Stdio::null());
    // Read while it runs (a full terminal would block its writes); once every
    // copy of the terminal end is closed the read ends (EIO).
    let reader = std::thread::spawn(move || {
        let mut shown = Vec::new();
        let _ = controller.read_to_end(&mut shown);
        shown
    });
    let out = child.wait_with_output().expect("ends");
    let shown = reader.join().expect("the reader");
    (out.status.code(), String::from_utf8_lossy(&shown).into_owned(), String::from_utf8_lossy(&out.stderr).into_owned())
}

#[test]
fn on_a_terminal_the_summary_json_is_held_back_and_the_way_to_it_said() {
    let mut cmd = world();
    cmd.arg("run").arg(scenario("two-agents.toml")).args(["--in-process", "--duration", "0.5"]);
    let (code, shown, err) = on_a_terminal(&mut cmd);
    assert_eq!(code, Some(0), "{err}");
    assert!(!shown.contains("\"verdict\""), "no JSON on the terminal: {shown}");
    assert!(err.contains("the summary JSON goes to --summary FILE, or to stdout when it is a pipe"), "{err}");
    // A pipe is asking for it: the JSON comes whole.
    let out = world()
        .arg("run")
        .arg(scenario("two-agents.toml"))
        .args(["--in-process", "--duration", "0.5"])
        .output()
        .expect("runs");
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("the summary on a piped stdout");
    assert_eq!(v["verdict"], "safe");
}

#[test]
fn a_summary_file_is_named_where_it_was_written() {
    let dir = Scratch::new("summary-said");
    let path = dir.path("s.json");
    let out = world()
        .arg("run")
        .arg(scenario("two-agents.toml"))
        .args(["--in-process", "--duration", "0.5", "--summary"])
        .arg(&path)
        .output()
        .expect("runs");
    assert_eq!(out.status.code(), Some(0));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains(&format!("the summary is in {}", path.display())), "{err}");
    assert!(out.stdout.is_empty(), "nothing on stdout");
}

/// A monitor in a terminal (as after its live view): it holds its JSON
/// back and says how to get it.
#[test]
fn a_monitor_on_a_terminal_pours_out_no_json() {
    let name = common::run_name("summary-tty");
    let run = world()
        .arg("run")
        .arg(scenario("two-agents.toml"))
        .args(["--mode", "realtime", "--duration", "2", "--run-name", &name])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .map(common::Killed)
        .expect("the world starts");
    let mut cmd = common::monitor();
    cmd.args(["--run-name", &name, "--headless", "--wait-s", "30"]);
    let (code, shown, err) = on_a_terminal(&mut cmd);
    assert_eq!(code, Some(0), "{err}");
    assert!(err.contains("the run ended"), "the monitor saw the run: {err}");
    assert!(!shown.contains("\"verdict\""), "no JSON on the terminal: {shown}");
    assert!(err.contains("monitor: the summary JSON goes to --summary FILE"), "{err}");
    let _ = run.wait_output();
    assert!(common::wait_for(std::time::Duration::from_secs(5), || common::leftovers(&name).is_empty()));
}
