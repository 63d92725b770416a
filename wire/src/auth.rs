//! Who may speak for agent i: only the process the world spawned for it.
//!
//! The world gives each agent process it spawns a fresh random 128-bit
//! [`Key`] through the child's stdin, a pipe it writes once and closes. The
//! key is never in the command line, the environment or shared memory,
//! which any process of the same user can read. The agent seals every
//! [`Command`] (hellos included) with it; the world accepts a command on
//! agent i's service only if its `pid` is the process it spawned for i and
//! its `mac` matches ([`Credential::check`]). A restarted agent gets a new
//! key, so the dead process's key no longer opens anything.
//!
//! The MAC is SipHash-2-4 with a 128-bit output (Aumasson & Bernstein 2012),
//! keyed by the agent's key, over [`MAC_INPUT_LEN`] bytes: every field of
//! [`Command`] before `mac`, little-endian, in declaration order (the
//! struct's own bytes on a little-endian host). The tick is in the MAC and
//! the world applies only commands newer than the one applied, so a
//! replayed command is never applied twice.
//!
//! The other way, the world seals each [`Sensing`] sample with the agent's
//! key, over the same encoding of its fields up to `neighbors` and the
//! first `n_neighbors` entries (at most [`MAX_NEIGHBORS`]), so a sample
//! written into shared memory by anyone else is refused by the agent.

use std::fmt;
use std::io::Read;
use std::time::{Duration, Instant};

use siphasher::sip128::SipHasher24;

use crate::mac_bytes;
pub use crate::mac_bytes::mac_input;
use crate::messages::{Command, Sensing};

/// Bytes of a key.
pub const KEY_LEN: usize = 16;
/// Bytes a command's MAC covers: every field before `mac`.
pub const MAC_INPUT_LEN: usize = 184;
/// Bytes of a sensing sample's fields before `neighbors`.
pub const SENSING_HEAD_LEN: usize = 136;
/// Bytes of one sensed entry.
pub const SENSED_LEN: usize = 56;
/// How long an agent waits for its key on stdin (default 5 s): the world
/// writes it right after the spawn.
pub const KEY_TIMEOUT: Duration = Duration::from_secs(5);

/// An agent process's secret. Its `Debug` never shows the bytes.
#[derive(Clone, Copy, PartialEq, Eq)]
pub struct Key([u8; KEY_LEN]);

impl fmt::Debug for Key {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("Key(…)")
    }
}

/// The key could not be made or read.
#[derive(Debug, thiserror::Error)]
pub enum KeyError {
    /// The operating system gave no randomness.
    #[error("no randomness for an agent key: {0}")]
    Random(String),
    /// The agent was started without `--key-from-stdin`.
    #[error("not started by a world: no credentials (only `world run` starts agents)")]
    Missing,
    /// Stdin is a terminal: a person, not a world, started the agent.
    #[error("not started by a world: no credentials (stdin is a terminal, not the world's key pipe)")]
    Terminal,
    /// Reading stdin failed.
    #[error("reading the key from stdin: {0}")]
    Io(#[from] std::io::Error),
    /// Stdin ended before a whole key.
    #[error("the key on stdin has {got} bytes, expected {KEY_LEN}")]
    Short {
        /// Bytes read.
        got: usize,
    },
    /// Nothing came within the timeout.
    #[error("no key on stdin within {} ms", .0.as_millis())]
    Timeout(Duration),
}

impl Key {
    /// A fresh key from the operating system's random source.
    ///
    /// # Errors
    /// [`KeyError::Random`]: the OS gave no randomness.
    pub fn generate() -> Result<Self, KeyError> {
        let mut k = [0u8; KEY_LEN];
        getrandom::fill(&mut k).map_err(|e| KeyError::Random(e.to_string()))?;
        Ok(Self(k))
    }

    /// A key of these bytes.
    #[must_use]
    pub fn from_bytes(bytes: [u8; KEY_LEN]) -> Self {
        Self(bytes)
    }

    /// Its bytes (to hand over to the child).
    #[must_use]
    pub fn bytes(&self) -> &[u8; KEY_LEN] {
        &self.0
    }

    /// Reads exactly one key from `r`.
    ///
    /// # Errors
    /// [`KeyError::Short`] if `r` ends first, [`KeyError::Io`] if it fails.
    pub fn read_from(mut r: impl Read) -> Result<Self, KeyError> {
        let mut k = [0u8; KEY_LEN];
        let mut got = 0;
        while got < KEY_LEN {
            match r.read(&mut k[got..]) {
                Ok(0) => return Err(KeyError::Short { got }),
                Ok(n) => got += n,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => return Err(e.into()),
            }
        }
        Ok(Self(k))
    }

    /// Reads the key the world wrote to this process's stdin, waiting at
    /// most `timeout` for it (never blocks longer).
    ///
    /// # Errors
    /// Stdin is a terminal, ends early, fails, or stays silent.
    pub fn from_stdin(timeout: Duration) -> Result<Self, KeyError> {
        // SAFETY: isatty only inspects the descriptor.
        if unsafe { libc::isatty(libc::STDIN_FILENO) } == 1 {
            return Err(KeyError::Terminal);
        }
        let start = Instant::now();
        let ready = || {
            let left = timeout.saturating_sub(start.elapsed());
            let mut fd = libc::pollfd { fd: libc::STDIN_FILENO, events: libc::POLLIN, revents: 0 };
            let ms = i32::try_from(left.as_millis()).unwrap_or(i32::MAX);
            // SAFETY: one valid pollfd for the duration of the call.
            let r = unsafe { libc::poll(&raw mut fd, 1, ms) };
            if r == 0 { Err(std::io::Error::from(std::io::ErrorKind::TimedOut)) } else { Ok(()) }
        };
        Self::read_from(Polled { ready, inner: std::io::stdin().lock() }).map_err(|e| match e {
            KeyError::Io(io) if io.kind() == std::io::ErrorKind::TimedOut => KeyError::Timeout(timeout),
            e => e,
        })
    }

    /// The MAC of `c` under this key: SipHash-2-4-128 of its first
    /// [`MAC_INPUT_LEN`] bytes, as `[h1, h2]`.
    #[must_use]
    pub fn mac(&self, c: &Command) -> [u64; 2] {
        let h = mac_bytes::of_command(c, |b| SipHasher24::new_with_key(&self.0).hash(b));
        [h.h1, h.h2]
    }

    /// Seals `c`: sets its MAC (its other fields must be final).
    pub fn seal(&self, c: &mut Command) {
        c.mac = self.mac(c);
    }

    /// The MAC of a sensing sample under this key, as `[h1, h2]`.
    #[must_use]
    pub fn sensing_mac(&self, s: &Sensing) -> [u64; 2] {
        let h = mac_bytes::of_sensing(s, |b| SipHasher24::new_with_key(&self.0).hash(b));
        [h.h1, h.h2]
    }

    /// Seals a sensing sample (its other fields must be final).
    pub fn seal_sensing(&self, s: &mut Sensing) {
        s.mac = self.sensing_mac(s);
    }

    /// The sample was sealed with this key and not altered since
    /// (compared without an early exit).
    #[must_use]
    pub fn sealed_sensing(&self, s: &Sensing) -> bool {
        let m = self.sensing_mac(s);
        ((m[0] ^ s.mac[0]) | (m[1] ^ s.mac[1])) == 0
    }
}

/// A reader that waits for `ready` before each read.
struct Polled<F, R> {
    ready: F,
    inner: R,
}

impl<F: FnMut() -> std::io::Result<()>, R: Read> Read for Polled<F, R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        (self.ready)()?;
        self.inner.read(buf)
    }
}

/// What the world knows of the process it spawned for an agent.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Credential {
    /// Its process id.
    pub pid: u32,
    /// The key it was given.
    pub key: Key,
}

/// Why a command is not from the process the world spawned for the agent.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum Forgery {
    /// The world has spawned no process for this agent.
    #[error("the world started no process for this agent")]
    NotSpawned,
    /// Another process (the pid on the wire is not the spawned one).
    #[error("pid {pid} is not the process the world started for this agent (pid {expected})")]
    Pid {
        /// The pid on the wire.
        pid: u32,
        /// The spawned process.
        expected: u32,
    },
    /// The MAC does not match the contents (forged or altered).
    #[error("its MAC does not match its contents (forged or altered)")]
    Mac,
}

/// The pid of a [`Credential`] of an agent on another host: its process is
/// not this host's to name, so only its key authenticates its commands
/// (pid 0 is never a process).
pub const REMOTE_PID: u32 = 0;

impl Credential {
    /// Accepts `c` only if it names this process (any pid for a remote
    /// agent, [`REMOTE_PID`]) and its MAC matches (compared without an
    /// early exit).
    ///
    /// # Errors
    /// The [`Forgery`] found.
    pub fn check(&self, c: &Command) -> Result<(), Forgery> {
        if self.pid != REMOTE_PID && c.pid != self.pid {
            return Err(Forgery::Pid { pid: c.pid, expected: self.pid });
        }
        let m = self.key.mac(c);
        if ((m[0] ^ c.mac[0]) | (m[1] ^ c.mac[1])) != 0 {
            return Err(Forgery::Mac);
        }
        Ok(())
    }
}

/// Checks `c` against the credential of agent i's process, if any.
///
/// # Errors
/// The [`Forgery`] found.
pub fn check(credential: Option<&Credential>, c: &Command) -> Result<(), Forgery> {
    credential.ok_or(Forgery::NotSpawned)?.check(c)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::messages::CommandStatus;

    fn key(b: u8) -> Key {
        Key::from_bytes(std::array::from_fn(|i| b.wrapping_add(i as u8)))
    }

    fn command() -> Command {
        let mut c = Command::empty(41, 0xfeed, CommandStatus::Ok);
        c.pid = 4242;
        c.u = [1.5, -0.25, 0.0];
        c.delta = [0.5, 0.0, 0.0];
        c.h0 = 0.75;
        c
    }

    fn sealed(k: &Key) -> Command {
        let mut c = command();
        k.seal(&mut c);
        c
    }

    #[test]
    fn a_sealed_command_passes_its_own_credential() {
        let k = key(1);
        let cred = Credential { pid: 4242, key: k };
        assert_eq!(cred.check(&sealed(&k)), Ok(()));
        assert_eq!(check(Some(&cred), &sealed(&k)), Ok(()));
        assert_eq!(check(None, &sealed(&k)), Err(Forgery::NotSpawned));
    }

    #[test]
    fn a_remote_credential_takes_any_pid_but_still_its_key_only() {
        let k = key(1);
        let cred = Credential { pid: REMOTE_PID, key: k };
        let mut c = command();
        c.pid = 77;
        k.seal(&mut c);
        assert_eq!(cred.check(&c), Ok(()), "the remote host's pid is not ours to check");
        key(2).seal(&mut c);
        assert_eq!(cred.check(&c), Err(Forgery::Mac));
    }

    #[test]
    fn copied_mac_bytes_on_another_u_are_rejected() {
        let k = key(1);
        let cred = Credential { pid: 4242, key: k };
        let genuine = sealed(&k);
        let mut forged = command();
        forged.u = [500.0, -500.0, 0.0];
        forged.mac = genuine.mac;
        assert_eq!(cred.check(&forged), Err(Forgery::Mac));
    }

    #[test]
    fn every_field_is_covered() {
        let k = key(3);
        let cred = Credential { pid: 4242, key: k };
        let edits: [fn(&mut Command); 12] = [
            |c| c.tick += 1,
            |c| c.hash ^= 1,
            |c| c.received_ns += 1,
            |c| c.sent_ns += 1,
            |c| c.compute_ns += 1,
            |c| c.status = CommandStatus::Hello as u32,
            |c| c.active += 1,
            |c| c.lost_links += 1,
            |c| c.u[2] = 1e-300,
            |c| c.u_nominal[1] = -0.0,
            |c| c.b[0] = 2.0,
            |c| c.h0 = f64::from_bits(c.h0.to_bits() ^ 1),
        ];
        for (n, edit) in edits.iter().enumerate() {
            let mut c = sealed(&k);
            edit(&mut c);
            assert_eq!(cred.check(&c), Err(Forgery::Mac), "edit {n} went unnoticed");
        }
    }

    #[test]
    fn another_process_or_key_is_rejected() {
        let k = key(1);
        let c = sealed(&k);
        let other_pid = Credential { pid: 4243, key: k };
        assert_eq!(other_pid.check(&c), Err(Forgery::Pid { pid: 4242, expected: 4243 }));
        let other_key = Credential { pid: 4242, key: key(2) };
        assert_eq!(other_key.check(&c), Err(Forgery::Mac));
        // The pid is in the MAC too: rewriting it breaks the seal.
        let mut moved = c;
        moved.pid = 4243;
        assert_eq!(other_pid.check(&moved), Err(Forgery::Mac));
    }

    #[test]
    fn the_mac_is_siphash_2_4_128_of_the_little_endian_fields() {
        // Pinned: a mirror (Python, C) must compute exactly this.
        let k = Key::from_bytes(std::array::from_fn(|i| i as u8));
        let c = command();
        let input = mac_input(&c);
        assert_eq!(&input[..8], &41u64.to_le_bytes());
        assert_eq!(&input[48..52], &4242u32.to_le_bytes());
        assert_eq!(&input[56..64], &1.5f64.to_le_bytes());
        assert_eq!(&input[176..184], &0.75f64.to_le_bytes());
        let h = SipHasher24::new_with_key(k.bytes()).hash(&input);
        assert_eq!(k.mac(&c), [h.h1, h.h2]);
        // The SipHash paper's 128-bit test vector for the empty message
        // (key 00..0f) pins the algorithm itself.
        let empty = SipHasher24::new_with_key(k.bytes()).hash(&[]);
        assert_eq!(u128::from(empty.h1) | (u128::from(empty.h2) << 64), 0x930255c71472f66de6a825ba047f81a3);
    }

    #[test]
    fn a_sensing_sample_is_sealed_by_the_key_of_its_agent() {
        use safeswarm_control::{AgentState, Neighbor, Vec3};
        let own = AgentState { p: Vec3::new(1.0, 0.0, 0.0), q: Vec3::zeros() };
        let nb = [Neighbor { index: 2, state: own }];
        let mut s = Sensing::new(9, 0xfeed, own, &nb, None);
        let k = key(5);
        k.seal_sensing(&mut s);
        assert!(k.sealed_sensing(&s));
        assert!(!key(6).sealed_sensing(&s), "another agent's key");
        let mut moved = s;
        moved.neighbors[0].body.p[1] = 0.1;
        assert!(!k.sealed_sensing(&moved), "a moved neighbour");
        let mut more = s;
        more.n_neighbors = 2;
        assert!(!k.sealed_sensing(&more), "an added entry");
        let mut unused = s;
        unused.neighbors[5].index = 77;
        assert!(k.sealed_sensing(&unused), "unused entries are not covered");
        let mut stop = Sensing::stop(0xfeed);
        stop.mac = s.mac;
        assert!(!k.sealed_sensing(&stop), "a stop under a copied MAC");
        assert_eq!(mac_bytes::of_sensing(&s, <[u8]>::len), SENSING_HEAD_LEN + SENSED_LEN);
        assert_eq!(std::mem::offset_of!(Sensing, neighbors), SENSING_HEAD_LEN);
        assert_eq!(std::mem::size_of::<crate::messages::Sensed>(), SENSED_LEN);
    }

    #[test]
    fn a_copy_of_what_is_in_use_keeps_the_seal_and_leaves_the_rest() {
        use safeswarm_control::{AgentState, Neighbor, Vec3};
        let own = AgentState { p: Vec3::new(1.0, 2.0, 0.0), q: Vec3::new(0.5, 0.0, 0.0) };
        let nb: Vec<Neighbor> = (0..3).map(|j| Neighbor { index: j + 1, state: own }).collect();
        let mut s = Sensing::new(7, 0xbeef, own, &nb, Some(own));
        s.sent_ns = 123;
        let k = key(3);
        k.seal_sensing(&mut s);
        s.neighbors[10].index = 99;
        // The reused copy holds an older sample with more entries.
        let mut c = Sensing::new(2, 1, AgentState::default(), &[nb[0]; 6], None);
        s.copy_in_use(&mut c);
        assert!(k.sealed_sensing(&c), "the copy verifies under the same key");
        assert_eq!(mac_bytes::of_sensing(&c, <[u8]>::len), SENSING_HEAD_LEN + 3 * SENSED_LEN);
        assert_eq!(
            (c.tick, c.hash, c.sent_ns, c.kind, c.n_neighbors, c.has_leader, c.mac),
            (7, 0xbeef, 123, s.kind, 3, 1, s.mac)
        );
        assert_eq!((c.own, c.leader), (s.own, s.leader));
        assert_eq!(c.neighbors[..3], s.neighbors[..3]);
        assert_eq!(
            c.neighbors[3..6],
            [crate::messages::Sensed { index: 1, reserved: 0, body: own.into() }; 3],
            "slots past the count keep the older sample's"
        );
        assert_eq!(c.neighbors[10], crate::messages::Sensed::default(), "an unused slot is not copied");
        let mut over = s;
        over.n_neighbors = u32::MAX;
        over.copy_in_use(&mut c);
        assert_eq!(c.n_neighbors, u32::MAX, "the count is kept as sent (the seal covers it)");
        assert_eq!(c.neighbors[..], over.neighbors[..], "clamped to the capacity");
        assert!(!k.sealed_sensing(&c), "and a changed count fails the seal");
    }

    #[test]
    fn keys_are_fresh_and_never_printed() {
        let (a, b) = (Key::generate().unwrap(), Key::generate().unwrap());
        assert_ne!(a, b);
        assert_eq!(format!("{a:?}"), "Key(…)");
    }

    #[test]
    fn a_key_is_read_whole_or_refused() {
        let bytes: Vec<u8> = (0..20).collect();
        assert_eq!(Key::read_from(&bytes[..]).unwrap(), Key::from_bytes(std::array::from_fn(|i| i as u8)));
        assert!(matches!(Key::read_from(&bytes[..15]), Err(KeyError::Short { got: 15 })));
        assert!(matches!(Key::read_from(&[][..]), Err(KeyError::Short { got: 0 })));
    }
}
