//! The per-user directory that holds every run's iceoryx2 node and service
//! files, and the run locks. Each user has their own, which only they can
//! enter, so another local user can neither read, plant nor remove
//! anything in it.
//!
//! The first of these whose paths fit the unix-socket limit is used:
//! 1. `$XDG_RUNTIME_DIR/safeswarm`, when `XDG_RUNTIME_DIR` is set to an
//!    absolute path of a directory owned by the user with mode 0700;
//! 2. `$TMPDIR/safeswarm-<uid>`, when `TMPDIR` is set;
//! 3. `/dev/shm/safeswarm-<uid>`, where `/dev/shm` is a directory (memory:
//!    no disk writes, as fast at N = 256 agents as at 8);
//! 4. `/tmp/safeswarm-<uid>`.
//!
//! The chosen directory is created with mode 0700 if missing and then
//! checked: a directory (not a symbolic link), owned by the user, with no
//! permission for group or others. Anything else is refused.

use std::os::unix::fs::{DirBuilderExt, MetadataExt};
use std::path::{Path, PathBuf};

/// The per-user root cannot be used.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum RootError {
    /// The directory exists but is not safe to use.
    #[error("run directory {path}: {rule}; remove it or set TMPDIR to a directory of your own")]
    Unsafe {
        /// The directory.
        path: String,
        /// What is wrong with it.
        rule: String,
    },
    /// It could not be created.
    #[error("run directory {path}: cannot create it: {detail}")]
    Create {
        /// The directory.
        path: String,
        /// The OS error.
        detail: String,
    },
    /// Every candidate's paths exceed the unix-socket path limit.
    #[error(
        "run {run:?}: no run directory is short enough for iceoryx2's socket paths (at most {budget} bytes; shortest candidate {shortest})"
    )]
    TooLong {
        /// The run.
        run: String,
        /// The longest root that fits [bytes].
        budget: usize,
        /// The shortest candidate.
        shortest: String,
    },
    /// iceoryx2 refused a path or prefix.
    #[error("run {run:?}: {what} {value:?} is not accepted by iceoryx2")]
    Invalid {
        /// The run.
        run: String,
        /// Which setting.
        what: &'static str,
        /// Its value.
        value: String,
    },
}

/// The effective user id.
#[must_use]
pub fn uid() -> u32 {
    // SAFETY: geteuid has no preconditions and cannot fail.
    unsafe { libc::geteuid() }
}

/// The memory file system where every process's shared memory lives: a
/// run's node and service files there are created, synced and removed
/// without a disk (on ext4 under /tmp, the 1 000-odd files of N = 256
/// agents took 16 s to create: docs/runtime.md §24).
const SHM: &str = "/dev/shm";

/// Whether `p` is a directory (not followed through a symbolic link).
fn is_dir(p: &Path) -> bool {
    std::fs::symlink_metadata(p).is_ok_and(|m| m.is_dir())
}

/// The candidate roots in order of preference.
#[must_use]
pub fn candidates() -> Vec<PathBuf> {
    let xdg = std::env::var_os("XDG_RUNTIME_DIR").map(PathBuf::from).filter(|x| x.is_absolute() && check(x).is_ok());
    let tmpdir = std::env::var_os("TMPDIR").filter(|t| !t.is_empty()).map(PathBuf::from);
    ordered(xdg.as_deref(), tmpdir.as_deref(), is_dir(Path::new(SHM)), uid())
}

/// [`candidates`] from what they depend on: a usable `XDG_RUNTIME_DIR`,
/// `TMPDIR`, whether [`SHM`] is a directory, and the uid.
fn ordered(xdg: Option<&Path>, tmpdir: Option<&Path>, shm: bool, uid: u32) -> Vec<PathBuf> {
    let own = format!("safeswarm-{uid}");
    let mut v: Vec<PathBuf> = xdg.map(|x| x.join("safeswarm")).into_iter().collect();
    v.extend(tmpdir.map(|t| t.join(&own)));
    if shm {
        v.push(Path::new(SHM).join(&own));
    }
    v.push(Path::new("/tmp").join(own));
    let mut unique = Vec::with_capacity(v.len());
    for c in v {
        if !unique.contains(&c) {
            unique.push(c);
        }
    }
    unique
}

/// The first candidate of at most `budget` bytes, created and checked.
///
/// # Errors
/// None fits, or the one that fits cannot be created or is unsafe.
pub fn choose(run: &str, budget: usize) -> Result<PathBuf, RootError> {
    let all = candidates();
    let Some(root) = all.iter().find(|p| p.as_os_str().len() <= budget) else {
        let shortest = all.iter().min_by_key(|p| p.as_os_str().len()).map(|p| p.display().to_string());
        return Err(RootError::TooLong { run: run.to_owned(), budget, shortest: shortest.unwrap_or_default() });
    };
    ensure(root)?;
    Ok(root.clone())
}

/// Creates `dir` (mode 0700) if missing and checks it.
///
/// # Errors
/// It cannot be created or is unsafe ([`check`]).
pub fn ensure(dir: &Path) -> Result<(), RootError> {
    if let Err(e) = std::fs::DirBuilder::new().mode(0o700).create(dir)
        && e.kind() != std::io::ErrorKind::AlreadyExists
    {
        return Err(RootError::Create { path: dir.display().to_string(), detail: e.to_string() });
    }
    check(dir)
}

/// A directory only the user can use: not a symbolic link, a directory,
/// owned by the effective user, no permission for group or others.
///
/// # Errors
/// The rule it breaks.
pub fn check(dir: &Path) -> Result<(), RootError> {
    let bad = |rule: String| RootError::Unsafe { path: dir.display().to_string(), rule };
    let m = std::fs::symlink_metadata(dir).map_err(|e| bad(format!("cannot inspect it: {e}")))?;
    if m.file_type().is_symlink() {
        return Err(bad("is a symbolic link".into()));
    }
    if !m.is_dir() {
        return Err(bad("is not a directory".into()));
    }
    if m.uid() != uid() {
        return Err(bad(format!("is owned by uid {}, not by you (uid {})", m.uid(), uid())));
    }
    if m.mode() & 0o077 != 0 {
        return Err(bad(format!("has mode {:04o}; it must be accessible to its owner only (0700)", m.mode() & 0o7777)));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::os::unix::fs::PermissionsExt;

    fn scratch(tag: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("ssw-root-test-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn a_new_root_is_private_and_accepted() {
        let d = scratch("new");
        let r = d.join("root");
        ensure(&r).unwrap();
        assert_eq!(std::fs::metadata(&r).unwrap().permissions().mode() & 0o777, 0o700);
        ensure(&r).unwrap();
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn symlinks_open_modes_and_files_are_refused() {
        let d = scratch("bad");
        let target = d.join("target");
        std::fs::create_dir(&target).unwrap();
        std::fs::set_permissions(&target, std::fs::Permissions::from_mode(0o700)).unwrap();
        let link = d.join("link");
        std::os::unix::fs::symlink(&target, &link).unwrap();
        assert!(ensure(&link).unwrap_err().to_string().contains("symbolic link"));
        std::fs::set_permissions(&target, std::fs::Permissions::from_mode(0o755)).unwrap();
        assert!(ensure(&target).unwrap_err().to_string().contains("mode 0755"));
        let file = d.join("file");
        std::fs::write(&file, b"").unwrap();
        assert!(ensure(&file).unwrap_err().to_string().contains("not a directory"));
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn candidates_prefer_the_users_choice_then_memory_then_tmp() {
        let p = |s: &str| PathBuf::from(s);
        let (xdg, tmp) = (Some(Path::new("/run/user/7")), Some(Path::new("/scratch")));
        type Case<'a> = (Option<&'a Path>, Option<&'a Path>, bool, Vec<PathBuf>);
        let table: [Case<'_>; 4] = [
            (None, None, true, vec![p("/dev/shm/safeswarm-7"), p("/tmp/safeswarm-7")]),
            (None, None, false, vec![p("/tmp/safeswarm-7")]),
            (None, tmp, true, vec![p("/scratch/safeswarm-7"), p("/dev/shm/safeswarm-7"), p("/tmp/safeswarm-7")]),
            (
                xdg,
                Some(Path::new("/tmp")),
                true,
                vec![p("/run/user/7/safeswarm"), p("/tmp/safeswarm-7"), p("/dev/shm/safeswarm-7")],
            ),
        ];
        for (xdg, tmpdir, shm, want) in table {
            assert_eq!(ordered(xdg, tmpdir, shm, 7), want, "xdg {xdg:?} tmpdir {tmpdir:?} shm {shm}");
        }
    }

    #[test]
    fn a_budget_nothing_fits_is_refused() {
        let e = choose("x", 3).unwrap_err();
        assert!(matches!(e, RootError::TooLong { .. }), "{e}");
    }
}
