//! The program's machine code on 2 MiB pages, for a real-time run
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
//! part of the code's mapping is then collapsed (`MADV_COLLAPSE`, Linux
//! 6.1): the page cache holds the code in 2 MiB folios, shared by every
//! process of the program, and each maps them with one entry per 2 MiB.
//! The first process pays the collapse; the others map what it left.
//! `MADV_HUGEPAGE` is not asked: after a collapse that failed it would let
//! the kernel's background collapser rewrite the code's page tables in the
//! middle of the run.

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
    /// No executable mapping of the program's own file was found.
    #[error("no executable mapping of {exe} in /proc/self/maps")]
    NoCode { exe: String },
    /// The code's addresses and file offsets do not agree modulo 2 MiB: the
    /// binary was not linked with `-z max-page-size=0x200000` (a user's own
    /// agent program, for one).
    #[error(
        "the code of {exe} is not 2 MiB-congruent (address {start:#x}, file offset {offset:#x}): link it with -z max-page-size=0x200000"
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
    /// Its first address.
    pub start: usize,
    /// One past its last address.
    pub end: usize,
    /// Readable and executable, not writable (`r-x`): code, shared through
    /// the page cache.
    pub code: bool,
    /// The file offset mapped at `start` [bytes].
    pub offset: usize,
    /// The file mapped (empty: anonymous; a kernel name such as `[stack]`).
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
    Some(Mapping { start: hex(start)?, end: hex(end)?, code: perms.starts_with("r-x"), offset: hex(offset)?, path })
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
/// grant reads back what the kernel mapped ([`code_on_huge_pages_kib`]).
///
/// # Errors
/// See [`HugeTextError`] (the first; every mapping is tried); the code
/// runs on as it did, on 4 KiB pages where the kernel refused.
pub fn map_code_on_huge_pages() -> Result<usize, HugeTextError> {
    let exe = std::fs::read_link("/proc/self/exe")
        .map_err(|source| HugeTextError::Proc { path: "/proc/self/exe", source })?;
    let maps = std::fs::read_to_string("/proc/self/maps")
        .map_err(|source| HugeTextError::Proc { path: "/proc/self/maps", source })?;
    let code: Vec<Mapping> = maps.lines().filter_map(parse_line).filter(|m| m.code && is(&m.path, &exe)).collect();
    let name = || exe.display().to_string();
    if code.is_empty() {
        return Err(HugeTextError::NoCode { exe: name() });
    }
    let (mut huge, mut first_error) = (0, None);
    for m in &code {
        let tried = huge_part(m)
            .map_err(|(start, offset)| HugeTextError::NotCongruent { exe: name(), start, offset })
            .and_then(|part| collapse(&part).or_else(|e| retry_written(&exe, &part, e)).map(|()| part.len()));
        match tried {
            Ok(len) => huge += len,
            Err(e) => first_error = first_error.or(Some(e)),
        }
    }
    if let Some(e) = first_error {
        return Err(e);
    }
    if huge > 0 && code_on_huge_pages_kib(std::process::id()) == 0 {
        return Err(HugeTextError::NoneMapped { exe: name(), asked: huge });
    }
    Ok(huge)
}

/// How much of process `pid`'s own program is mapped 2 MiB at a time
/// [KiB]: `FilePmdMapped` summed over the mappings of `/proc/PID/smaps`
/// whose file is the process's executable (0: none, or not readable).
#[must_use]
pub fn code_on_huge_pages_kib(pid: u32) -> u64 {
    match (std::fs::read_link(format!("/proc/{pid}/exe")), std::fs::read_to_string(format!("/proc/{pid}/smaps"))) {
        (Ok(exe), Ok(smaps)) => pmd_kib_of(&smaps, &exe),
        _ => 0,
    }
}

/// `FilePmdMapped` [KiB] summed over the mappings of `smaps` (the text of
/// a `/proc/PID/smaps`) whose file is `exe`.
fn pmd_kib_of(smaps: &str, exe: &Path) -> u64 {
    let mut of_exe = false;
    let mut kib = 0;
    for line in smaps.lines() {
        let header = line.as_bytes().first().is_some_and(u8::is_ascii_hexdigit);
        if let Some(m) = parse_line(line).filter(|_| header) {
            of_exe = is(&m.path, exe);
        } else if let Some(v) = line.strip_prefix("FilePmdMapped:").filter(|_| of_exe) {
            kib += v.trim().trim_end_matches("kB").trim().parse::<u64>().unwrap_or(0);
        }
    }
    kib
}

/// A collapse refused (`EAGAIN` or `EINVAL`: which one depends on the
/// kernel) is asked once more after the program's file is written back: a
/// binary just built still has dirty pages in the page cache, which are
/// not collapsed.
fn retry_written(exe: &Path, part: &std::ops::Range<usize>, e: HugeTextError) -> Result<(), HugeTextError> {
    let HugeTextError::Advice { source, .. } = &e else { return Err(e) };
    if !matches!(source.raw_os_error(), Some(libc::EAGAIN | libc::EINVAL)) {
        return Err(e);
    }
    if std::fs::File::open(exe).and_then(|f| f.sync_data()).is_err() {
        return Err(e);
    }
    collapse(part)
}

/// Whether `path` (a line's of /proc/PID/maps) is the program `exe`.
fn is(path: &str, exe: &Path) -> bool {
    Path::new(path) == exe
}

/// `MADV_COLLAPSE` on the aligned range `r`.
fn collapse(r: &std::ops::Range<usize>) -> Result<(), HugeTextError> {
    // SAFETY: `r` is page-aligned and inside a mapping of this process; the
    // advice changes only how the same contents are mapped (the code's
    // bytes and protection stay as they are).
    if unsafe { libc::madvise(r.start as *mut libc::c_void, r.len(), MADV_COLLAPSE) } != 0 {
        return Err(HugeTextError::Advice {
            what: "MADV_COLLAPSE",
            len: r.len(),
            source: std::io::Error::last_os_error(),
        });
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
        Mapping { start, end, code: true, offset, path: "/x".into() }
    }

    #[test]
    fn parses_a_maps_line() {
        let l = "5581d2a00000-5581d3109000 r-xp 00400000 fd:00 1234   /work/target/release/world";
        assert_eq!(
            parse_line(l),
            Some(Mapping {
                start: 0x5581_d2a0_0000,
                end: 0x5581_d310_9000,
                code: true,
                offset: 0x40_0000,
                path: "/work/target/release/world".into()
            })
        );
        let anon = parse_line("7ffd1000-7ffd2000 rw-p 00000000 00:00 0").expect("an anonymous line");
        assert!(!anon.code && anon.path.is_empty());
        assert!(!parse_line("1000-2000 ---p 00000000 fd:00 1 /x").expect("a line").code, "no access is not code");
        assert!(
            !parse_line("1000-2000 rwxp 00000000 fd:00 1 /x").expect("a line").code,
            "writable is private, not the page cache's"
        );
        assert_eq!(parse_line("garbage"), None);
        assert_eq!(parse_line("zz-10 r-xp 0 0 0 /x"), None);
    }

    #[test]
    fn only_the_programs_own_mappings_count() {
        let smaps = "\
400000-a00000 r-xp 00400000 fd:00 7 /bin/world
Size:               6144 kB
FilePmdMapped:      6144 kB
7f0000000000-7f0000200000 rw-s 00000000 00:1a 9 /dev/shm/segment
FilePmdMapped:      2048 kB
7f0000400000-7f0000800000 r--p 00000000 fd:00 8 /bin/world two
FilePmdMapped:      4096 kB
c00000-e00000 r--p 00c00000 fd:00 7 /bin/world
FilePmdMapped:      2048 kB
VmFlags: rd mr mw me
";
        assert_eq!(pmd_kib_of(smaps, Path::new("/bin/world")), 8192, "not the segment, not another file");
        assert_eq!(pmd_kib_of(smaps, Path::new("/bin/other")), 0);
        assert_eq!(code_on_huge_pages_kib(u32::MAX), 0, "no such process: none");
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
