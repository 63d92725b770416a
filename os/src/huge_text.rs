//! The executable's machine code on 2 MiB pages, for a real-time run
//! (docs/runtime.md §25).
//!
//! Every agent is a process of its own, and two CPUs run a hundred of them
//! each millisecond: the TLB a process finds when it is switched in holds
//! none of its translations (a CPU keeps only a few address spaces'), so
//! every 4 KiB page of code an agent-tick runs through costs a page walk,
//! two-dimensional under a VM. On 2 MiB pages the whole hot code is a
//! handful of entries.
//!
//! The binaries are linked so that their code's file offsets and addresses
//! agree modulo 2 MiB (the root package's `build.rs`); the 2 MiB-aligned
//! part of the code's mapping is then advised huge (`MADV_HUGEPAGE`) and
//! collapsed (`MADV_COLLAPSE`, Linux 6.1): the page cache holds the code in
//! 2 MiB folios, shared by every process of the executable, and each maps
//! them with one entry per 2 MiB. The first process pays the collapse; the
//! others map what it left.

use std::path::Path;

/// A huge page on x86-64 and AArch64 with 4 KiB base pages [bytes].
pub const HUGE: usize = 2 << 20;

/// Why the code could not be put on huge pages (a warning: the run goes on
/// on 4 KiB pages).
#[derive(Debug, thiserror::Error)]
pub enum HugeTextError {
    /// `/proc/self/maps` or `/proc/self/exe` could not be read.
    #[error("reading {path}: {source}")]
    Proc { path: &'static str, source: std::io::Error },
    /// No read-only mapping of the program's own file was found.
    #[error("no read-only mapping of {exe} in /proc/self/maps")]
    NoCode { exe: String },
    /// The code's addresses and file offsets do not agree modulo 2 MiB: the
    /// binary was not linked with `-z max-page-size=0x200000`.
    #[error(
        "the code of {exe} is not 2 MiB-congruent (address {start:#x}, file offset {offset:#x}): relink with -z max-page-size=0x200000"
    )]
    NotCongruent { exe: String, start: usize, offset: usize },
    /// The kernel refused the advice (`MADV_COLLAPSE` needs Linux 6.1).
    #[error("madvise({what}) on {len} bytes of code: {source}")]
    Advice { what: &'static str, len: usize, source: std::io::Error },
    /// The advice was taken and yet no page of the program is mapped 2 MiB
    /// at a time (`FilePmdMapped` 0): the file's filesystem does not hold
    /// large folios (a tmpfs mounted `huge=never`, for one).
    #[error(
        "the kernel took the advice on {asked} bytes of {exe} and mapped none of them on 2 MiB pages (its filesystem holds no large folios?)"
    )]
    NoneMapped { exe: String, asked: usize },
}

/// One line of `/proc/self/maps`: a mapping of `[start, end)` at file
/// offset `offset`, with its permissions and path.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Mapping {
    pub start: usize,
    pub end: usize,
    /// Not writable: code or read-only data, shared through the page
    /// cache (a writable mapping of the program is private, copied on
    /// write).
    pub read_only: bool,
    pub offset: usize,
    pub path: String,
}

/// Parses one line of `/proc/<pid>/maps` (`None`: not of that form).
#[must_use]
pub fn parse_line(line: &str) -> Option<Mapping> {
    let mut f = line.splitn(6, ' ');
    let (range, perms, offset) = (f.next()?, f.next()?, f.next()?);
    let (_dev, _inode) = (f.next()?, f.next()?);
    let path = f.next().unwrap_or("").trim_start().to_owned();
    let (start, end) = range.split_once('-')?;
    let hex = |s: &str| usize::from_str_radix(s, 16).ok();
    Some(Mapping {
        start: hex(start)?,
        end: hex(end)?,
        read_only: perms.as_bytes().get(1) == Some(&b'-'),
        offset: hex(offset)?,
        path,
    })
}

/// The 2 MiB-aligned part of mapping `m` that huge pages can map: empty
/// when none is, `Err` when its addresses and offsets are not congruent
/// modulo [`HUGE`] (then no part can be).
///
/// # Errors
/// Not congruent, and at least one aligned 2 MiB lies inside.
pub fn huge_part(m: &Mapping) -> Result<std::ops::Range<usize>, (usize, usize)> {
    let first = m.start.next_multiple_of(HUGE);
    let last = m.end / HUGE * HUGE;
    if last <= first {
        return Ok(first..first);
    }
    if m.start % HUGE != m.offset % HUGE {
        return Err((m.start, m.offset));
    }
    Ok(first..last)
}

/// Puts the calling program's code on huge pages where it can be; returns
/// how many bytes were asked for (0: no part is an aligned 2 MiB). The
/// grant reads back what the kernel mapped (`rt::Grant::huge_code_kib`).
///
/// # Errors
/// See [`HugeTextError`]; nothing is changed that a later call could not
/// redo, and the program runs on as it did.
pub fn map_code_on_huge_pages() -> Result<usize, HugeTextError> {
    let exe = std::fs::read_link("/proc/self/exe")
        .map_err(|source| HugeTextError::Proc { path: "/proc/self/exe", source })?;
    let maps = std::fs::read_to_string("/proc/self/maps")
        .map_err(|source| HugeTextError::Proc { path: "/proc/self/maps", source })?;
    let code: Vec<Mapping> = maps.lines().filter_map(parse_line).filter(|m| m.read_only && is(&m.path, &exe)).collect();
    let name = || exe.display().to_string();
    if code.is_empty() {
        return Err(HugeTextError::NoCode { exe: name() });
    }
    let mut huge = 0;
    let mut first_error = None;
    for m in &code {
        let part = match huge_part(m) {
            Ok(p) => p,
            Err((start, offset)) => return Err(HugeTextError::NotCongruent { exe: name(), start, offset }),
        };
        if part.is_empty() {
            continue;
        }
        match advise(&part).or_else(|e| retry_written(&exe, &part, e)) {
            Ok(()) => huge += part.len(),
            Err(e) => first_error = first_error.or(Some(e)),
        }
    }
    if let Some(e) = first_error {
        return Err(e);
    }
    if huge > 0 && mapped_bytes() == Some(0) {
        return Err(HugeTextError::NoneMapped { exe: name(), asked: huge });
    }
    Ok(huge)
}

/// The calling process's file pages mapped 2 MiB at a time [bytes]
/// (`FilePmdMapped` of `/proc/self/smaps_rollup`; `None`: not readable).
fn mapped_bytes() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/smaps_rollup").ok()?;
    let kib = s.lines().find_map(|l| l.strip_prefix("FilePmdMapped:"))?.trim().trim_end_matches("kB").trim();
    kib.parse::<u64>().ok().map(|k| k * 1024)
}

/// A collapse refused for the time being (`EAGAIN`) is retried once after
/// the program's file is written back: a binary just built still has dirty
/// pages in the page cache, which are not collapsed.
fn retry_written(exe: &Path, part: &std::ops::Range<usize>, e: HugeTextError) -> Result<(), HugeTextError> {
    let HugeTextError::Advice { source, .. } = &e else { return Err(e) };
    if source.raw_os_error() != Some(libc::EAGAIN) {
        return Err(e);
    }
    if std::fs::File::open(exe).and_then(|f| f.sync_data()).is_err() {
        return Err(e);
    }
    advise(part)
}

fn is(path: &str, exe: &Path) -> bool {
    Path::new(path) == exe
}

/// `MADV_HUGEPAGE`, then `MADV_COLLAPSE`, on the aligned range `r`.
fn advise(r: &std::ops::Range<usize>) -> Result<(), HugeTextError> {
    for (what, advice) in [("MADV_HUGEPAGE", libc::MADV_HUGEPAGE), ("MADV_COLLAPSE", MADV_COLLAPSE)] {
        // SAFETY: `r` is page-aligned and inside a mapping of this process;
        // both advices change only how the same contents are mapped (the
        // code's bytes and protection stay as they are).
        if unsafe { libc::madvise(r.start as *mut libc::c_void, r.len(), advice) } != 0 {
            return Err(HugeTextError::Advice { what, len: r.len(), source: std::io::Error::last_os_error() });
        }
    }
    Ok(())
}

/// Linux's `MADV_COLLAPSE` (include/uapi/asm-generic/mman-common.h).
const MADV_COLLAPSE: libc::c_int = 25;

#[cfg(test)]
mod tests {
    use super::*;

    const M: usize = HUGE;

    fn map(start: usize, end: usize, offset: usize) -> Mapping {
        Mapping { start, end, read_only: true, offset, path: "/x".into() }
    }

    #[test]
    fn parses_a_maps_line() {
        let l = "5581d2a00000-5581d3109000 r-xp 00400000 fd:00 1234   /work/target/release/world";
        assert_eq!(
            parse_line(l),
            Some(Mapping {
                start: 0x5581_d2a0_0000,
                end: 0x5581_d310_9000,
                read_only: true,
                offset: 0x40_0000,
                path: "/work/target/release/world".into()
            })
        );
        let anon = parse_line("7ffd1000-7ffd2000 rw-p 00000000 00:00 0").expect("an anonymous line");
        assert!(!anon.read_only && anon.path.is_empty());
        assert_eq!(parse_line("garbage"), None);
        assert_eq!(parse_line("zz-10 r-xp 0 0 0 /x"), None);
    }

    #[test]
    fn the_aligned_interior_of_a_congruent_mapping() {
        let table = [
            // (start, end, offset) -> the part on huge pages
            ((M + 0x1000, 4 * M + 0x5000, 0x1000), Ok(2 * M..4 * M)),
            ((2 * M, 4 * M, 0), Ok(2 * M..4 * M)),
            ((M + 0x1000, 2 * M + 0x1000, 0x1000), Ok(2 * M..2 * M)),
            ((M + 0x1000, M + 0x9000, 0x1000), Ok(2 * M..2 * M)),
            ((M + 0x1000, 4 * M, 0x2000), Err((M + 0x1000, 0x2000))),
        ];
        for ((s, e, o), want) in table {
            assert_eq!(huge_part(&map(s, e, o)), want, "{s:#x}-{e:#x} at {o:#x}");
        }
    }

    #[test]
    fn a_congruent_interior_never_leaves_the_mapping() {
        for i in 0..2000usize {
            let start = (i * 7919 % 4096) * 0x1000 + M;
            let end = start + (i * 104_729 % 3000) * 0x1000 + 0x1000;
            let offset = start % M + (i % 3) * M;
            let r = huge_part(&map(start, end, offset)).expect("congruent");
            assert!(
                r.start >= start && r.end <= end.max(r.start) && r.start.is_multiple_of(M) && r.end.is_multiple_of(M)
            );
        }
    }
}
