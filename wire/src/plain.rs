//! Byte views of the wire messages: the one place a message becomes bytes
//! and bytes become a message (the bridge sends messages over Zenoh byte for
//! byte, Python hands them in as `bytes`, docs/runtime.md §4 and §19).
//!
//! A type is [`Plain`] when its bytes can be read as it and it can be read
//! as bytes. The messages' impls are written by [`plain!`], which checks at
//! compile time that every field is listed with its type, that every field
//! is itself `Plain`, and that the fields' sizes sum to the type's size (so
//! there is no padding byte, which would be uninitialised memory in
//! [`bytes_of`]).

use crate::messages::{Body, Command, RunInfo, Sensed, Sensing, TruthEntry, TruthHeader};

/// A type every sequence of `size_of::<Self>()` bytes is a valid value of,
/// and whose every byte is initialised.
///
/// # Safety
/// An implementor must be
/// - `#[repr(C)]` (a layout other processes and languages can mirror),
/// - without padding bytes (every byte of a value is initialised), and
/// - made only of fields for which every bit pattern is valid: integers,
///   floats, arrays and other `Plain` types; no `bool`, `char`, enum,
///   reference, pointer, `NonZero*` or interior mutability.
///
/// A type with invalid bit patterns is not `Plain`, so it cannot be read
/// from bytes (a `bool` of byte 2 would be undefined behaviour):
/// ```compile_fail
/// let _ = safeswarm_wire::plain::from_bytes::<bool>(&[2]);
/// ```
/// while a message can:
/// ```
/// use safeswarm_wire::messages::TruthEntry;
/// use safeswarm_wire::plain::{bytes_of, from_bytes};
/// let e = TruthEntry { misses: 3, ..TruthEntry::default() };
/// assert_eq!(from_bytes::<TruthEntry>(bytes_of(&e)), Some(e));
/// ```
pub unsafe trait Plain: Copy + 'static {}

// SAFETY: integers and floats have no padding and every bit pattern is a
// valid value of them.
unsafe impl Plain for u8 {}
// SAFETY: as for u8.
unsafe impl Plain for u32 {}
// SAFETY: as for u8.
unsafe impl Plain for u64 {}
// SAFETY: as for u8.
unsafe impl Plain for f64 {}
// SAFETY: an array is its elements back to back, with no padding between
// them (its size is N × size_of::<T>()), so it is Plain when T is.
unsafe impl<T: Plain, const N: usize> Plain for [T; N] {}

/// Implements [`Plain`] for a `#[repr(C)]` message, listing every field with
/// its type; fails to compile when a field is missing, has another type, is
/// not `Plain`, or when the layout has padding.
macro_rules! plain {
    ($t:ident { $($f:ident: $ft:ty),* $(,)? }) => {
        // SAFETY: the message is #[repr(C)] (messages.rs), the checks below
        // hold at compile time: every field is listed (an exhaustive
        // pattern), has its listed Plain type, and the sizes sum to the
        // struct's, so no byte is padding.
        unsafe impl Plain for $t {}
        const _: () = {
            #[allow(dead_code, reason = "only type-checked: every field listed with its type")]
            fn every_field_is_plain(v: $t) {
                let $t { $($f),* } = v;
                $(is_plain::<$ft>($f);)*
            }
            assert!(size_of::<$t>() == 0 $(+ size_of::<$ft>())*, concat!(stringify!($t), " has padding"));
        };
    };
}

/// Type-checks that `T` is `Plain` (used by [`plain!`]).
const fn is_plain<T: Plain>(_: T) {}

plain!(Body { p: [f64; 3], q: [f64; 3] });
plain!(Sensed { index: u32, reserved: u32, body: Body });
plain!(Sensing {
    tick: u64,
    hash: u64,
    sent_ns: u64,
    kind: u32,
    n_neighbors: u32,
    has_leader: u32,
    reserved: u32,
    own: Body,
    leader: Body,
    neighbors: [Sensed; safeswarm_scenario::capacity::MAX_NEIGHBORS],
    mac: [u64; 2],
});
plain!(Command {
    tick: u64,
    hash: u64,
    received_ns: u64,
    sent_ns: u64,
    compute_ns: u64,
    status: u32,
    active: u32,
    pid: u32,
    lost_links: u32,
    u: [f64; 3],
    u_nominal: [f64; 3],
    delta: [f64; 3],
    barrier: f64,
    a: f64,
    b: [f64; 3],
    c: f64,
    h0: f64,
    mac: [u64; 2],
});
plain!(RunInfo {
    hash: u64,
    world_pid: u32,
    n_agents: u32,
    n_obstacles: u32,
    mode: u32,
    safety: u32,
    agents_override: u32,
    duration: f64,
    dt: f64,
    rate_hz: f64,
    delay_us: f64,
    jitter_us: f64,
    jitter: u32,
    path_len: u32,
    seed: u64,
    path: [u8; crate::messages::PATH_CAPACITY],
});
plain!(TruthHeader {
    tick: u64,
    t: f64,
    hash: u64,
    sent_ns: u64,
    round_trip_ns: u64,
    kind: u32,
    n_agents: u32,
    n_obstacles: u32,
    has_leader: u32,
    leader: Body,
});
plain!(TruthEntry {
    body: Body,
    u: [f64; 3],
    u_nominal: [f64; 3],
    barrier: f64,
    flags: u32,
    misses: u32,
    active: u32,
    reserved: u32,
});

/// The bytes of `v`.
#[must_use]
pub fn bytes_of<T: Plain>(v: &T) -> &[u8] {
    // SAFETY: the pointer comes from a reference, valid for size_of::<T>()
    // bytes for the returned borrow; T is Plain, so it has no padding and
    // every one of those bytes is initialised; u8 has alignment 1.
    unsafe { std::slice::from_raw_parts(std::ptr::from_ref(v).cast::<u8>(), size_of::<T>()) }
}

/// The bytes of a slice of `T`, back to back.
#[must_use]
pub fn bytes_of_slice<T: Plain>(v: &[T]) -> &[u8] {
    // SAFETY: as in bytes_of, over the slice's size_of_val(v) bytes (the
    // elements are contiguous and each has no padding).
    unsafe { std::slice::from_raw_parts(v.as_ptr().cast::<u8>(), std::mem::size_of_val(v)) }
}

/// A `T` read from exactly its size in bytes (at any alignment); `None` for
/// any other length.
#[must_use]
pub fn from_bytes<T: Plain>(b: &[u8]) -> Option<T> {
    (b.len() == size_of::<T>()).then(|| {
        // SAFETY: `b` holds exactly size_of::<T>() initialised bytes, the
        // read is unaligned, and every bit pattern is a valid T (Plain).
        unsafe { std::ptr::read_unaligned(b.as_ptr().cast::<T>()) }
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::messages::CommandStatus;

    #[test]
    fn a_message_round_trips_through_its_bytes_at_any_alignment() {
        let mut c = Command::empty(7, 42, CommandStatus::Ok);
        c.u = [1.0, -2.0, 0.5];
        c.mac = [3, 4];
        let mut buf = vec![0u8; size_of::<Command>() + 1];
        buf[1..].copy_from_slice(bytes_of(&c));
        let back: Command = from_bytes(&buf[1..]).expect("exactly its size");
        assert_eq!(bytes_of(&back), bytes_of(&c));
        assert!(from_bytes::<Command>(&buf).is_none(), "one byte too many");
        assert!(from_bytes::<Command>(&buf[2..]).is_none(), "one byte too few");
    }

    #[test]
    fn a_slice_is_its_entries_back_to_back() {
        let e = [TruthEntry { misses: 3, ..TruthEntry::default() }, TruthEntry { active: 1, ..TruthEntry::default() }];
        let b = bytes_of_slice(&e);
        assert_eq!(b.len(), 2 * size_of::<TruthEntry>());
        let second: TruthEntry = from_bytes(&b[size_of::<TruthEntry>()..]).expect("one entry");
        assert_eq!(second, e[1]);
    }

    #[test]
    fn any_bytes_of_the_right_length_are_a_message() {
        let junk: Vec<u8> = (0..size_of::<Sensing>()).map(|i| (i * 37 + 11) as u8).collect();
        let s: Sensing = from_bytes(&junk).expect("any bit pattern is valid");
        assert_eq!(bytes_of(&s), &junk[..]);
        assert!(from_bytes::<RunInfo>(&[0xff; size_of::<RunInfo>()]).is_some());
    }
}
