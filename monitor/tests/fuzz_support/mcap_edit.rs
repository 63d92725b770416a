//! Edits of a valid MCAP file: byte flips, truncations of every length
//! class, length fields (of records, and any 4 or 8 bytes) set huge, and
//! chunks whose CRC is cleared so that flips inside them reach the parser.
//!
//! An MCAP file is the magic, then records: an opcode byte, a little-endian
//! u64 content length, the content. A chunk (opcode 0x06) holds, after three
//! u64 and a u32 CRC, a compression string and the inner records.

use proptest::prelude::*;
use proptest::sample::{Index, select};

/// Bytes of the MCAP magic that opens and closes a file.
const MAGIC: usize = 8;
/// Opcode of a chunk record.
const CHUNK: u8 = 0x06;

/// Where the length fields and chunk CRCs of a valid file are.
#[derive(Debug, Clone, Default)]
pub struct Layout {
    /// Offsets of the u64 length of every record, top-level and in chunks.
    pub lengths: Vec<usize>,
    /// Offsets of every record's opcode (record boundaries).
    pub starts: Vec<usize>,
    /// Offsets of the u32 CRC of every chunk.
    pub crcs: Vec<usize>,
}

fn u64_at(b: &[u8], at: usize) -> Option<u64> {
    Some(u64::from_le_bytes(b.get(at..at + 8)?.try_into().ok()?))
}

fn u32_at(b: &[u8], at: usize) -> Option<u32> {
    Some(u32::from_le_bytes(b.get(at..at + 4)?.try_into().ok()?))
}

/// Walks the records in `b[from..to]`, and into uncompressed chunks.
fn walk(b: &[u8], mut at: usize, to: usize, out: &mut Layout) {
    while at + 9 <= to {
        let Some(len) = u64_at(b, at + 1).and_then(|l| usize::try_from(l).ok()) else { return };
        let (content, end) = (at + 9, at + 9 + len);
        if end > to {
            return;
        }
        out.starts.push(at);
        out.lengths.push(at + 1);
        if b[at] == CHUNK {
            chunk(b, content, end, out);
        }
        at = end;
    }
}

/// A chunk's CRC, then its inner records if it is not compressed.
fn chunk(b: &[u8], content: usize, end: usize, out: &mut Layout) {
    let crc = content + 24;
    out.crcs.push(crc);
    let Some(name_len) = u32_at(b, crc + 4).map(|l| l as usize) else { return };
    let records = crc + 8 + name_len;
    if name_len == 0 && records + 8 <= end {
        out.lengths.push(records);
        walk(b, records + 8, end, out);
    }
}

/// The layout of a valid MCAP file.
pub fn layout(b: &[u8]) -> Layout {
    let mut out = Layout::default();
    walk(b, MAGIC, b.len().saturating_sub(MAGIC), &mut out);
    out
}

/// What a length field may be set to.
const HUGE: &[u64] = &[u64::MAX, i64::MAX as u64, 1 << 63, 1 << 40, 1 << 32, u32::MAX as u64, 1 << 31, 1 << 20];

/// One edit; each `Index` is scaled to the file (or its layout) at hand.
#[derive(Debug, Clone)]
pub enum Edit {
    /// XOR one byte with a non-zero mask.
    Flip(Index, u8),
    /// Cut the file to a length: 0..16 bytes, 16..256, anywhere, or a few
    /// bytes around a record boundary.
    Truncate(Cut),
    /// Set a record's u64 length.
    RecordLength(Index, u64),
    /// Write a huge u32 or u64 at any offset (string, array, map lengths).
    Word(Index, u64, bool),
    /// Clear every chunk's CRC (0: not computed) so that later flips pass it.
    ClearCrcs,
}

/// A truncation length class.
#[derive(Debug, Clone)]
pub enum Cut {
    Tiny(usize),
    Short(usize),
    Anywhere(Index),
    NearRecord(Index, i8),
}

fn cut() -> impl Strategy<Value = Cut> {
    prop_oneof![
        (0usize..16).prop_map(Cut::Tiny),
        (16usize..256).prop_map(Cut::Short),
        any::<Index>().prop_map(Cut::Anywhere),
        (any::<Index>(), -9i8..10).prop_map(|(i, d)| Cut::NearRecord(i, d)),
    ]
}

fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        4 => (any::<Index>(), 1u8..=255).prop_map(|(i, m)| Edit::Flip(i, m)),
        2 => cut().prop_map(Edit::Truncate),
        2 => (any::<Index>(), select(HUGE)).prop_map(|(i, v)| Edit::RecordLength(i, v)),
        1 => (any::<Index>(), select(HUGE), any::<bool>()).prop_map(|(i, v, w)| Edit::Word(i, v, w)),
        1 => Just(Edit::ClearCrcs),
    ]
}

fn put(b: &mut [u8], at: usize, bytes: &[u8]) {
    let end = (at + bytes.len()).min(b.len());
    if at < end {
        b[at..end].copy_from_slice(&bytes[..end - at]);
    }
}

fn truncate(b: &mut Vec<u8>, c: &Cut, l: &Layout) {
    let len = match c {
        Cut::Tiny(n) | Cut::Short(n) => *n,
        Cut::Anywhere(i) => i.index(b.len() + 1),
        Cut::NearRecord(i, d) if !l.starts.is_empty() => {
            l.starts[i.index(l.starts.len())].saturating_add_signed(*d as isize)
        }
        Cut::NearRecord(..) => b.len(),
    };
    b.truncate(len);
}

fn apply(b: &mut Vec<u8>, e: &Edit, l: &Layout) {
    match e {
        Edit::Flip(i, m) if !b.is_empty() => {
            let k = i.index(b.len());
            b[k] ^= m;
        }
        Edit::Truncate(c) => truncate(b, c, l),
        Edit::RecordLength(i, v) if !l.lengths.is_empty() => {
            put(b, l.lengths[i.index(l.lengths.len())], &v.to_le_bytes())
        }
        Edit::Word(i, v, wide) if !b.is_empty() => {
            let k = i.index(b.len());
            if *wide { put(b, k, &v.to_le_bytes()) } else { put(b, k, &(*v as u32).to_le_bytes()) }
        }
        Edit::ClearCrcs => l.crcs.iter().for_each(|&at| put(b, at, &[0; 4])),
        _ => {}
    }
}

/// One to four edits of `base` (whose layout is `l`).
pub fn edited(base: Vec<u8>, l: Layout) -> impl Strategy<Value = Vec<u8>> {
    proptest::collection::vec(edit(), 1..5).prop_map(move |es| {
        let mut b = base.clone();
        es.iter().for_each(|e| apply(&mut b, e, &l));
        b
    })
}
