//! Two hosts on one machine for the tests of agents on other hosts
//! (docs/runtime.md §19, §21): as root, two network namespaces joined by a
//! veth pair (10.231.0.1 and 10.231.0.2, inside them only), each process in
//! a private mount namespace with its own tmpfs `/dev/shm` and its own user
//! root for iceoryx2, so the sides share nothing but the Zenoh link.
//! Otherwise the sides talk over loopback TCP with two iceoryx2 namespaces
//! (separate user roots, and host B names its namespace differently, as
//! `/dev/shm` is shared). `SAFESWARM_BRIDGE_LOOPBACK=1` asks for loopback
//! as root too. Each test prints which it ran.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::Duration;

use serde_json::Value;

use super::{Killed, Scratch, leftovers, run_name, wait_for};

/// The bridge program, beside the world binary (`cargo test --workspace`
/// builds it: bridge/tests/cli.rs is an integration test of its package).
pub fn bridge_bin() -> PathBuf {
    let p = Path::new(env!("CARGO_BIN_EXE_world")).with_file_name("safeswarm-bridge");
    assert!(p.is_file(), "{} is missing: build it with `cargo build --release -p safeswarm-bridge`", p.display());
    p
}

/// An example program (`cargo test --workspace` builds the examples).
pub fn example(name: &str) -> PathBuf {
    let exe = Path::new(env!("CARGO_BIN_EXE_world")).with_file_name("examples").join(name);
    assert!(exe.is_file(), "{} missing: `cargo test --workspace` builds the examples", exe.display());
    exe
}

/// Two network namespaces and their veth pair; removed on drop.
pub struct Netns {
    pub a: String,
    pub b: String,
    /// Host A's end of the veth pair.
    pub dev_a: String,
}

/// `ip ARGS…`, quietly; whether it succeeded.
pub fn ip(args: &[&str]) -> bool {
    Command::new("ip").args(args).stdout(Stdio::null()).stderr(Stdio::null()).status().is_ok_and(|s| s.success())
}

impl Netns {
    /// As root with `ip` and `unshare`: the pair, or `None` (then loopback).
    fn create(test: &str) -> Option<Self> {
        if safeswarm_os::user_root::uid() != 0 || std::env::var_os("SAFESWARM_BRIDGE_LOOPBACK").is_some() {
            return None;
        }
        let tag = format!("{}{test}", std::process::id() % 100_000);
        let (va, vb) = (format!("sv{tag}a"), format!("sv{tag}b"));
        let n = Self { a: format!("ssw{tag}a"), b: format!("ssw{tag}b"), dev_a: va.clone() };
        let ok = ip(&["netns", "add", &n.a])
            && ip(&["netns", "add", &n.b])
            && ip(&["link", "add", &va, "type", "veth", "peer", "name", &vb])
            && ip(&["link", "set", &va, "netns", &n.a])
            && ip(&["link", "set", &vb, "netns", &n.b])
            && ip(&["-n", &n.a, "addr", "add", "10.231.0.1/24", "dev", &va])
            && ip(&["-n", &n.b, "addr", "add", "10.231.0.2/24", "dev", &vb])
            && ip(&["-n", &n.a, "link", "set", &va, "up"])
            && ip(&["-n", &n.b, "link", "set", &vb, "up"])
            && ip(&["-n", &n.a, "link", "set", "lo", "up"])
            && ip(&["-n", &n.b, "link", "set", "lo", "up"]);
        // On failure the drop removes what was made (the veth goes with its namespace).
        ok.then_some(n)
    }
}

impl Drop for Netns {
    fn drop(&mut self) {
        ip(&["netns", "del", &self.a]);
        ip(&["netns", "del", &self.b]);
    }
}

/// The two hosts of one test.
pub struct Hosts {
    pub netns: Option<Netns>,
    pub dir: Scratch,
    /// Each side's TMPDIR (short: iceoryx2's socket paths must fit 107 bytes).
    pub roots: [Scratch; 2],
    /// Host A's run name and host B's.
    pub run: String,
    pub local: String,
    /// `tls/HOST:PORT` of host A's bridge.
    pub endpoint: String,
    /// The link's certificates (`world certs`): `world/`, `join/`, `watch/`.
    pub certs: PathBuf,
}

/// One side.
#[derive(Clone, Copy, PartialEq, Eq)]
pub enum Side {
    A,
    B,
}

impl Hosts {
    /// The hosts of `test` (`short`: a letter or two naming it in interface
    /// names), host A listening on `port` (namespaces) or a free port.
    pub fn new(test: &str, short: &str, port: u16) -> Self {
        let dir = Scratch::new(&format!("bridge-{test}"));
        let root = |side: &str| {
            let p = PathBuf::from(format!("/tmp/sb{}{short}{side}", std::process::id()));
            let _ = std::fs::remove_dir_all(&p);
            std::fs::create_dir_all(&p).expect("side root");
            Scratch(p)
        };
        let roots = [root("a"), root("b")];
        let run = run_name(test);
        let netns = Netns::create(short);
        let (local, host, port) = match &netns {
            Some(_) => (run.clone(), "10.231.0.1", port),
            None => (format!("{run}-b"), "127.0.0.1", port_free()),
        };
        let endpoint = format!("tls/{host}:{port}");
        let certs = make_certs(&dir.path("certs"), host);
        eprintln!(
            "bridge test {test}: {}",
            if netns.is_some() {
                "two network namespaces over a veth pair, private /dev/shm each"
            } else {
                "loopback TCP, two iceoryx2 namespaces (not root, or SAFESWARM_BRIDGE_LOOPBACK)"
            }
        );
        Self { netns, dir, roots, run, local, endpoint, certs }
    }

    /// `program args…` on `side`: in its namespaces, with its own user root.
    pub fn command(&self, side: Side, program: &Path) -> Command {
        let root = &self.roots[usize::from(side == Side::B)].0;
        let mut c = match &self.netns {
            Some(n) => {
                let mut c = super::binary("ip");
                c.args(["netns", "exec", if side == Side::A { &n.a } else { &n.b }]);
                c.args(["unshare", "--mount", "--propagation", "private", "sh", "-c"]);
                c.arg("mount -t tmpfs -o mode=1777 tmpfs /dev/shm && exec \"$0\" \"$@\"");
                c.arg(program);
                c
            }
            None => super::binary(program),
        };
        c.env("TMPDIR", root).env_remove("XDG_RUNTIME_DIR");
        c
    }

    /// `program` on host B beside the running process `pid` (its network
    /// and mount namespaces: its `/dev/shm`).
    pub fn beside(&self, pid: u32, program: &Path) -> Command {
        let mut c = match &self.netns {
            Some(_) => {
                let mut c = super::binary("nsenter");
                c.args(["--target", &pid.to_string(), "--net", "--mount"]).arg(program);
                c
            }
            None => super::binary(program),
        };
        c.env("TMPDIR", &self.roots[1].0).env_remove("XDG_RUNTIME_DIR");
        c
    }

    /// The world binary on `side`.
    pub fn world(&self, side: Side) -> Command {
        self.command(side, Path::new(env!("CARGO_BIN_EXE_world")))
    }

    /// `world SUB SCENARIO` on host A for this test's run, agents 4–7 remote.
    pub fn world_a(&self, sub: &str, scenario: &Path) -> Command {
        let mut c = self.world(Side::A);
        c.arg(sub).arg(scenario).args(["--run-name", &self.run, "--listen", &self.endpoint, "--remote", "4,5,6,7"]);
        c.arg("--tls").arg(self.side("world"));
        c
    }

    /// A side's folder of the link's certificates: `world`, `join` or `watch`.
    pub fn side(&self, role: &str) -> PathBuf {
        self.certs.join(role)
    }

    /// `world join` for `ids` on host B, in the background, with `extra` flags.
    pub fn join_with(&self, ids: &str, extra: &[&str]) -> Killed {
        let _ = bridge_bin();
        let mut c = self.world(Side::B);
        c.args(["join", "--connect", &self.endpoint, "--run-name", &self.run, "--ids", ids])
            .args(["--local-name", &self.local, "--link-timeout-s", "5"])
            .arg("--tls")
            .arg(self.side("join"))
            .args(extra);
        spawn_quiet(&mut c)
    }

    /// `world join` for `ids` on host B, in the background.
    pub fn join(&self, ids: &str) -> Killed {
        self.join_with(ids, &[])
    }

    /// No file of either side's namespace (nor of `others`) is left in
    /// this host's `/dev/shm`.
    pub fn assert_clean(&self, others: &[&str]) {
        let shm = |r: &str| leftovers(r).into_iter().filter(|f| super::is_shm_file(f)).collect::<Vec<_>>();
        let names: Vec<&str> =
            [self.run.as_str(), self.local.as_str()].into_iter().chain(others.iter().copied()).collect();
        assert!(
            wait_for(Duration::from_secs(3), || names.iter().all(|n| shm(n).is_empty())),
            "files left of {names:?}"
        );
    }
}

/// `world certs DIR --host HOST`: the link's authority and the three sides.
pub fn make_certs(dir: &Path, host: &str) -> PathBuf {
    let o =
        super::world().arg("certs").arg(dir).args(["--host", host, "--days", "2"]).output().expect("world certs runs");
    assert!(o.status.success(), "world certs: {}", text(&o));
    dir.to_path_buf()
}

/// Starts `c` in the background, stdout discarded and stderr kept.
pub fn spawn_quiet(c: &mut Command) -> Killed {
    Killed(c.stdout(Stdio::null()).stderr(Stdio::piped()).spawn().expect("the program starts"))
}

/// Starts `c` in the background, stdout and stderr kept (small outputs only:
/// they are read once it has exited).
pub fn spawn_piped(c: &mut Command) -> Killed {
    Killed(c.stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().expect("the program starts"))
}

/// A TCP port nobody listens on now (loopback mode).
pub fn port_free() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0").and_then(|l| l.local_addr()).map(|a| a.port()).expect("a free port")
}

/// A summary file (`Null` when missing or not JSON).
pub fn summary(path: &Path) -> Value {
    std::fs::read_to_string(path).ok().and_then(|t| serde_json::from_str(&t).ok()).unwrap_or(Value::Null)
}

/// Waits (bounded) for `join` to exit; its exit code and stderr.
pub fn finish(mut join: Killed) -> (Option<i32>, String) {
    let done = wait_for(Duration::from_secs(20), || matches!(join.0.try_wait(), Ok(Some(_))));
    if !done {
        // Its stderr is read to its end below: a join that never exits is
        // killed first, so the test fails instead of hanging.
        let _ = join.0.kill();
    }
    let code = if done { join.0.wait().ok().and_then(|s| s.code()) } else { None };
    let mut err = String::new();
    if let Some(mut e) = join.0.stderr.take() {
        let _ = std::io::Read::read_to_string(&mut e, &mut err);
    }
    (code, err)
}

/// The world and the join both exited 0, the run safe with no rejected
/// message: its summary (at `sum`) and the world's stderr.
pub fn ended_safe(world: Killed, join: Killed, sum: &Path) -> (Value, String) {
    let out = world.wait_output();
    let (code, join_err) = finish(join);
    assert_eq!(out.status.code(), Some(0), "world: {}\njoin: {join_err}", text(&out));
    assert_eq!(code, Some(0), "join: {join_err}");
    let s = summary(sum);
    assert_eq!(s["verdict"], "safe", "{s}");
    assert_eq!(s["safety_violations"], 0, "{s}");
    assert_eq!(s["rejected_messages"], 0, "no forged command reached the world: {s}");
    (s, text(&out))
}

/// Its stderr, as text.
pub fn text(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// The faults of a summary: (kind, first agent).
pub fn faults(s: &Value) -> Vec<(String, u64)> {
    let one = |e: &Value| (e["kind"].as_str().unwrap_or("").to_owned(), e["agents"][0].as_u64().unwrap_or(99));
    s["faults"].as_array().map(|a| a.iter().map(one).collect()).unwrap_or_default()
}

impl Killed {
    /// Waits (bounded: the test fails after 120 s) and collects stdout and stderr.
    pub fn wait_output(mut self) -> Output {
        let ok = wait_for(Duration::from_secs(120), || matches!(self.0.try_wait(), Ok(Some(_))));
        assert!(ok, "the process did not finish within 120 s");
        let status = self.0.wait().expect("status");
        let (mut stdout, mut stderr) = (Vec::new(), Vec::new());
        if let Some(mut o) = self.0.stdout.take() {
            let _ = std::io::Read::read_to_end(&mut o, &mut stdout);
        }
        if let Some(mut e) = self.0.stderr.take() {
            let _ = std::io::Read::read_to_end(&mut e, &mut stderr);
        }
        Output { status, stdout, stderr }
    }
}
