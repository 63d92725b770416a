//! The bytes a MAC covers ([`crate::auth`]): a command's fields before
//! `mac`, and a sensing sample's fields before `neighbors` and its first
//! `n_neighbors` entries (at most [`MAX_NEIGHBORS`]), each little-endian in
//! declaration order.
//!
//! Both messages are `#[repr(C)]` with no padding (`messages::tests`), so
//! on a little-endian host these bytes are the message's own first bytes:
//! the MAC is taken over them in place, with no copy (per agent-tick this
//! was a 4 KiB zeroed buffer and a field-by-field copy, docs/performance.md
//! §8). A big-endian host encodes them field by field ([`mac_input`],
//! `sensing_input`); the tests check that both ways give the same bytes.

use crate::auth::{MAC_INPUT_LEN, SENSED_LEN, SENSING_HEAD_LEN};
use crate::messages::{Command, Sensing};
use safeswarm_scenario::capacity::MAX_NEIGHBORS;

// The in-place bytes are the encoding only with this layout.
const _: () = assert!(std::mem::offset_of!(Command, mac) == MAC_INPUT_LEN);
const _: () = assert!(std::mem::offset_of!(Sensing, neighbors) == SENSING_HEAD_LEN);
const _: () = assert!(std::mem::size_of::<crate::messages::Sensed>() == SENSED_LEN);

/// How many bytes of `s` its MAC covers.
fn sensing_len(s: &Sensing) -> usize {
    SENSING_HEAD_LEN + (s.n_neighbors as usize).min(MAX_NEIGHBORS) * SENSED_LEN
}

/// Calls `f` with the bytes `c`'s MAC covers.
#[cfg(target_endian = "little")]
pub(crate) fn of_command<R>(c: &Command, f: impl FnOnce(&[u8]) -> R) -> R {
    // SAFETY: `Command` is `repr(C)` of integers and floats with no
    // padding, so its first MAC_INPUT_LEN (< size) bytes are initialised
    // and, on a little-endian host, are the encoding; borrowed from `c`.
    f(unsafe { std::slice::from_raw_parts(std::ptr::from_ref(c).cast::<u8>(), MAC_INPUT_LEN) })
}

/// Calls `f` with the bytes `s`'s MAC covers.
#[cfg(target_endian = "little")]
pub(crate) fn of_sensing<R>(s: &Sensing, f: impl FnOnce(&[u8]) -> R) -> R {
    // SAFETY: as for a command; `sensing_len` is at most the offset of
    // `mac`, inside the struct.
    f(unsafe { std::slice::from_raw_parts(std::ptr::from_ref(s).cast::<u8>(), sensing_len(s)) })
}

/// Calls `f` with the bytes `c`'s MAC covers.
#[cfg(target_endian = "big")]
pub(crate) fn of_command<R>(c: &Command, f: impl FnOnce(&[u8]) -> R) -> R {
    f(&mac_input(c))
}

/// Calls `f` with the bytes `s`'s MAC covers.
#[cfg(target_endian = "big")]
pub(crate) fn of_sensing<R>(s: &Sensing, f: impl FnOnce(&[u8]) -> R) -> R {
    let mut buf = [0u8; SENSING_HEAD_LEN + MAX_NEIGHBORS * SENSED_LEN];
    let len = sensing_input(s, &mut buf);
    f(&buf[..len])
}

/// Little-endian writer into a fixed buffer.
struct Put<'a> {
    out: &'a mut [u8],
    at: usize,
}

impl Put<'_> {
    fn bytes(&mut self, b: &[u8]) {
        self.out[self.at..self.at + b.len()].copy_from_slice(b);
        self.at += b.len();
    }

    #[cfg(any(test, target_endian = "big"))]
    fn body(&mut self, b: &crate::messages::Body) {
        for v in b.p.iter().chain(&b.q) {
            self.bytes(&v.to_le_bytes());
        }
    }
}

/// Writes the bytes a sensing sample's MAC covers into `out`; returns how
/// many.
#[cfg(any(test, target_endian = "big"))]
fn sensing_input(s: &Sensing, out: &mut [u8]) -> usize {
    let mut w = Put { out, at: 0 };
    for v in [s.tick, s.hash, s.sent_ns] {
        w.bytes(&v.to_le_bytes());
    }
    for v in [s.kind, s.n_neighbors, s.has_leader, s.reserved] {
        w.bytes(&v.to_le_bytes());
    }
    w.body(&s.own);
    w.body(&s.leader);
    for n in &s.neighbors[..(s.n_neighbors as usize).min(MAX_NEIGHBORS)] {
        w.bytes(&n.index.to_le_bytes());
        w.bytes(&n.reserved.to_le_bytes());
        w.body(&n.body);
    }
    w.at
}

/// The bytes a command's MAC covers: every field before `mac`,
/// little-endian, in declaration order.
#[must_use]
pub fn mac_input(c: &Command) -> [u8; MAC_INPUT_LEN] {
    let mut out = [0u8; MAC_INPUT_LEN];
    let mut w = Put { out: &mut out, at: 0 };
    for v in [c.tick, c.hash, c.received_ns, c.sent_ns, c.compute_ns] {
        w.bytes(&v.to_le_bytes());
    }
    for v in [c.status, c.active, c.pid, c.lost_links] {
        w.bytes(&v.to_le_bytes());
    }
    let floats = c.u.iter().chain(&c.u_nominal).chain(&c.delta).chain([&c.barrier, &c.a]).chain(&c.b);
    for v in floats.chain([&c.c, &c.h0]) {
        w.bytes(&v.to_le_bytes());
    }
    debug_assert_eq!(w.at, MAC_INPUT_LEN);
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::messages::{CommandStatus, Sensed};

    /// xorshift64: every bit of every field varies between cases.
    fn next(x: &mut u64) -> u64 {
        *x ^= *x << 13;
        *x ^= *x >> 7;
        *x ^= *x << 17;
        *x
    }

    fn body(x: &mut u64) -> crate::messages::Body {
        crate::messages::Body {
            p: std::array::from_fn(|_| f64::from_bits(next(x))),
            q: std::array::from_fn(|_| f64::from_bits(next(x))),
        }
    }

    #[test]
    fn a_commands_own_bytes_are_its_encoding() {
        let mut x = 0x9e37_79b9_7f4a_7c15;
        for _ in 0..200 {
            let mut c = Command::empty(next(&mut x), next(&mut x), CommandStatus::Ok);
            (c.received_ns, c.sent_ns, c.compute_ns) = (next(&mut x), next(&mut x), next(&mut x));
            (c.status, c.active, c.pid, c.lost_links) =
                (next(&mut x) as u32, next(&mut x) as u32, next(&mut x) as u32, next(&mut x) as u32);
            let b = body(&mut x);
            (c.u, c.u_nominal, c.delta, c.b) = (b.p, b.q, b.p, b.q);
            (c.barrier, c.a, c.c, c.h0) = (b.p[0], b.q[1], b.p[2], f64::from_bits(next(&mut x)));
            c.mac = [next(&mut x), next(&mut x)];
            assert_eq!(of_command(&c, <[u8]>::to_vec), mac_input(&c).to_vec());
        }
    }

    #[test]
    fn a_samples_own_bytes_are_its_encoding_up_to_its_count() {
        let mut x = 0x2545_f491_4f6c_dd1d;
        for case in 0..200 {
            let mut s = Sensing::stop(next(&mut x));
            (s.tick, s.sent_ns, s.kind, s.has_leader, s.reserved) =
                (next(&mut x), next(&mut x), next(&mut x) as u32, next(&mut x) as u32, next(&mut x) as u32);
            (s.own, s.leader) = (body(&mut x), body(&mut x));
            for e in &mut s.neighbors {
                *e = Sensed { index: next(&mut x) as u32, reserved: next(&mut x) as u32, body: body(&mut x) };
            }
            // In range, at the capacity, past it (clamped), and garbage.
            s.n_neighbors = match case % 4 {
                0 => (next(&mut x) % MAX_NEIGHBORS as u64) as u32,
                1 => MAX_NEIGHBORS as u32,
                2 => MAX_NEIGHBORS as u32 + 1,
                _ => next(&mut x) as u32,
            };
            let mut want = [0u8; SENSING_HEAD_LEN + MAX_NEIGHBORS * SENSED_LEN];
            let len = sensing_input(&s, &mut want);
            assert_eq!(of_sensing(&s, <[u8]>::to_vec), want[..len].to_vec(), "case {case}");
        }
    }
}
