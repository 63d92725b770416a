//! Three hosts on one machine (docs/runtime.md §19): host A and two joins,
//! B and C. As root, three network namespaces on one Ethernet segment (a
//! bridge device in host A's namespace with a veth pair to each join:
//! 10.231.0.1, .2 and .3, inside them only), each process in a private
//! mount namespace with its own tmpfs `/dev/shm` and its own user root.
//! Otherwise loopback TCP with three iceoryx2 namespaces (separate user
//! roots, and each join names its namespace differently). Built on the
//! two-host helpers of `hosts.rs`; each test prints which it ran.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

use super::hosts::{bridge_bin, ip, make_certs, port_free, spawn_quiet};
use super::{Killed, Scratch, leftovers, run_name, wait_for};

/// The three namespaces; removed on drop (the veths and the bridge go with them).
pub struct Netns3 {
    /// Host A's, B's and C's.
    pub names: [String; 3],
}

impl Netns3 {
    /// As root with `ip` and `unshare`: the three, or `None` (then loopback).
    fn create(short: &str) -> Option<Self> {
        if safeswarm_os::user_root::uid() != 0 || std::env::var_os("SAFESWARM_BRIDGE_LOOPBACK").is_some() {
            return None;
        }
        let tag = format!("{}{short}", std::process::id() % 100_000);
        let n = Self { names: [format!("ssw{tag}a"), format!("ssw{tag}b"), format!("ssw{tag}c")] };
        let [a, b, c] = &n.names;
        let mut ok = [a, b, c].iter().all(|x| ip(&["netns", "add", x]))
            && ip(&["-n", a, "link", "add", "br0", "type", "bridge"])
            && ip(&["-n", a, "addr", "add", "10.231.0.1/24", "dev", "br0"])
            && ip(&["-n", a, "link", "set", "br0", "up"]);
        for (side, peer, addr) in [("b", b, "10.231.0.2/24"), ("c", c, "10.231.0.3/24")] {
            let (here, there) = (format!("sv{tag}{side}a"), format!("sv{tag}{side}"));
            ok = ok
                && ip(&["link", "add", &here, "type", "veth", "peer", "name", &there])
                && ip(&["link", "set", &here, "netns", a])
                && ip(&["link", "set", &there, "netns", peer])
                && ip(&["-n", a, "link", "set", &here, "master", "br0"])
                && ip(&["-n", a, "link", "set", &here, "up"])
                && ip(&["-n", peer, "addr", "add", addr, "dev", &there])
                && ip(&["-n", peer, "link", "set", &there, "up"])
                && ip(&["-n", peer, "link", "set", "lo", "up"]);
        }
        ok = ok && ip(&["-n", a, "link", "set", "lo", "up"]);
        ok.then_some(n)
    }
}

impl Drop for Netns3 {
    fn drop(&mut self) {
        for n in &self.names {
            ip(&["netns", "del", n]);
        }
    }
}

/// The three hosts of one test: 0 is host A, 1 host B, 2 host C.
pub struct ThreeHosts {
    pub netns: Option<Netns3>,
    pub dir: Scratch,
    /// Each host's TMPDIR (short: iceoryx2's socket paths must fit 107 bytes).
    pub roots: [Scratch; 3],
    /// The run's name on host A, B and C.
    pub names: [String; 3],
    /// `tls/HOST:PORT` of host A's bridge.
    pub endpoint: String,
    /// The link's certificates (`world certs`).
    pub certs: PathBuf,
}

impl ThreeHosts {
    /// The hosts of `test` (`short`: a letter naming it in interface
    /// names), host A listening on `port` (namespaces) or a free port.
    pub fn new(test: &str, short: &str, port: u16) -> Self {
        let dir = Scratch::new(&format!("bridge3-{test}"));
        let root = |side: &str| {
            let p = PathBuf::from(format!("/tmp/s3{}{short}{side}", std::process::id()));
            let _ = std::fs::remove_dir_all(&p);
            std::fs::create_dir_all(&p).expect("side root");
            Scratch(p)
        };
        let roots = [root("a"), root("b"), root("c")];
        let run = run_name(test);
        let netns = Netns3::create(short);
        let (names, host, port) = match &netns {
            Some(_) => ([run.clone(), run.clone(), run], "10.231.0.1", port),
            None => ([run.clone(), format!("{run}-b"), format!("{run}-c")], "127.0.0.1", port_free()),
        };
        let certs = make_certs(&dir.path("certs"), host);
        eprintln!(
            "bridge test {test}: {}",
            if netns.is_some() {
                "three network namespaces on one bridge device, private /dev/shm each"
            } else {
                "loopback TCP, three iceoryx2 namespaces (not root, or SAFESWARM_BRIDGE_LOOPBACK)"
            }
        );
        Self { netns, dir, roots, names, endpoint: format!("tls/{host}:{port}"), certs }
    }

    /// `program args…` on host `h`: in its namespaces, with its own user root.
    pub fn command(&self, h: usize, program: &Path) -> Command {
        let mut c = match &self.netns {
            Some(n) => {
                let mut c = super::binary("ip");
                c.args(["netns", "exec", &n.names[h]]);
                c.args(["unshare", "--mount", "--propagation", "private", "sh", "-c"]);
                c.arg("mount -t tmpfs -o mode=1777 tmpfs /dev/shm && exec \"$0\" \"$@\"");
                c.arg(program);
                c
            }
            None => super::binary(program),
        };
        c.env("TMPDIR", &self.roots[h].0).env_remove("XDG_RUNTIME_DIR");
        c
    }

    /// `world SUB SCENARIO` on host A, agents `remote` on the joins.
    pub fn world_a(&self, sub: &str, scenario: &Path, remote: &str) -> Command {
        let mut c = self.command(0, Path::new(env!("CARGO_BIN_EXE_world")));
        c.arg(sub).arg(scenario).args(["--run-name", &self.names[0], "--listen", &self.endpoint, "--remote", remote]);
        c.arg("--tls").arg(self.certs.join("world"));
        c
    }

    /// `world join` of `ids` on host `h` (1 or 2), in the background.
    pub fn join(&self, h: usize, ids: &str) -> Killed {
        let _ = bridge_bin();
        let mut c = self.command(h, Path::new(env!("CARGO_BIN_EXE_world")));
        c.args(["join", "--connect", &self.endpoint, "--run-name", &self.names[0], "--ids", ids])
            .args(["--local-name", &self.names[h], "--link-timeout-s", "5"])
            .arg("--tls")
            .arg(self.certs.join("join"));
        spawn_quiet(&mut c)
    }

    /// Waits (bounded) until `join` has become the bridge (past `ip netns
    /// exec`, `unshare` and `world join`, which all exec); whether it did.
    pub fn is_bridge(join: &Killed) -> bool {
        let exe = format!("/proc/{}/exe", join.0.id());
        let bridge = bridge_bin();
        wait_for(Duration::from_secs(10), || std::fs::read_link(&exe).is_ok_and(|p| p == bridge))
    }

    /// No file of any host's namespace is left in this machine's `/dev/shm`.
    pub fn assert_clean(&self) {
        let shm = |r: &str| leftovers(r).into_iter().filter(|f| f.starts_with("/dev/shm")).collect::<Vec<_>>();
        assert!(
            wait_for(Duration::from_secs(3), || self.names.iter().all(|n| shm(n).is_empty())),
            "files left of {:?}",
            self.names
        );
    }
}
