//! The run's iceoryx2 global management segment, owner-only from its first
//! moment (docs/runtime.md §2).
//!
//! Creating a node, iceoryx2 0.10 opens or creates one small shared-memory
//! segment per namespace, `/dev/shm/<prefix><type hash>_node.0_10_0.global_mgmt`
//! (a version word and a node counter; `GlobalManagementSegment` in
//! iceoryx2's `src/node/global_management_segment.rs`). When iceoryx2
//! creates it, it makes it readable and writable by everyone (mode 0666,
//! `enable_global_access(true)`), and another user who opens it then can
//! zero the counter and stop every later node of the run from being
//! created. So before every node creation [`secure`] creates the segment
//! itself, with iceoryx2-cal's own storage builder and exactly iceoryx2's
//! name, layout and version, but without global access: mode 0200 while it
//! is being initialised (nobody but its owner can open it), then 0600.
//! iceoryx2 then finds it and only opens it.
//!
//! Lifecycle, per node creation ([`crate::naming::create_node`]):
//! 1. [`secure`]: create the segment, or check the one that exists (ours,
//!    owner-only; an exposed one of ours is removed and created anew; one of
//!    another user is refused), and pin its inode with an open descriptor;
//! 2. iceoryx2 creates the node, opening the segment;
//! 3. [`Pinned::is_current`]: the segment at the path is still the pinned
//!    one. If not, a process of the run's user removed the run's files in
//!    between and iceoryx2 made its own (0666) segment: the caller drops the
//!    node, [`Pinned::remove_replacement`] removes that segment, and it tries
//!    again.

use std::fs::File;
use std::os::unix::fs::{MetadataExt, OpenOptionsExt};
use std::path::{Path, PathBuf};

use iceoryx2::config::Config;
use iceoryx2::prelude::{FileName, SemanticString, ZeroCopySend};
use iceoryx2_bb_concurrency::atomic::AtomicU32;
use iceoryx2_bb_elementary::package_version::PackageVersion;
use iceoryx2_cal::dynamic_storage::posix_shared_memory::{Builder, Configuration, Storage};
use iceoryx2_cal::dynamic_storage::{DynamicStorage, DynamicStorageBuilder, DynamicStorageCreateError};
use iceoryx2_cal::named_concept::{NamedConceptBuilder, NamedConceptConfiguration};

use safeswarm_os::user_root;

/// The storage name iceoryx2 0.10 gives the segment (`GLOBAL_MGMT_NAME`).
// SAFETY: "node" is a valid file name (what iceoryx2 itself declares).
const SEGMENT_NAME: FileName = unsafe { FileName::new_unchecked_const(b"node") };

/// The type name iceoryx2 0.10 hashes into the segment's file name (its
/// private `State`); [`MgmtState`] has the same layout.
const SEGMENT_TYPE: &str = "iceoryx2::node::global_management_segment::State";

/// Where POSIX shared memory lives on Linux.
const SHM_DIR: &str = "/dev/shm";

/// How many times [`secure`] removes an exposed segment and creates it
/// anew before it gives up [attempts].
pub const SECURE_ATTEMPTS: u32 = 3;

/// The contents of the segment after iceoryx2-cal's version word: exactly
/// iceoryx2 0.10's `State` (`#[repr(C)]`, one `AtomicU32`).
#[derive(Debug, Default, ZeroCopySend)]
#[repr(C)]
struct MgmtState {
    /// Incremented by iceoryx2 for every node created in the namespace.
    node_counter: AtomicU32,
}

/// The segment could not be made safe.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SegmentError {
    /// The file belongs to another user.
    #[error(
        "{path} belongs to uid {owner}, not to you (uid {me}): another user holds this run's shared-memory names; pick another run name"
    )]
    Foreign {
        /// The file.
        path: String,
        /// Its owner.
        owner: u32,
        /// The effective user id.
        me: u32,
    },
    /// The file could not be created, inspected or removed.
    #[error("iceoryx2's management segment {path}: {detail}")]
    Io {
        /// The file.
        path: String,
        /// What failed.
        detail: String,
    },
    /// iceoryx2 made a management segment of another name: the name,
    /// layout or version this module assumes is not iceoryx2's.
    #[error(
        "iceoryx2 created {path}, not {expected}: this build's iceoryx2 names its management segment differently than safeswarm assumes (iceoryx2 0.10.0)"
    )]
    Mismatch {
        /// The file iceoryx2 made.
        path: String,
        /// The file safeswarm made.
        expected: String,
    },
    /// It kept being replaced or exposed on every attempt.
    #[error(
        "iceoryx2's management segment {path} was exposed to other users or replaced on each of {attempts} attempts"
    )]
    Unstable {
        /// The file.
        path: String,
        /// How many attempts were made.
        attempts: u32,
    },
}

/// The secured segment, its inode held by an open descriptor (so the
/// inode number cannot be reused while it is compared).
#[derive(Debug)]
pub struct Pinned {
    path: PathBuf,
    _file: File,
    dev: u64,
    ino: u64,
}

impl Pinned {
    /// The segment's path.
    #[must_use]
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Whether the path still names the pinned segment (or nothing: a
    /// segment removed since exposes nothing).
    #[must_use]
    pub fn is_current(&self) -> bool {
        std::fs::symlink_metadata(&self.path).map_or(true, |m| m.dev() == self.dev && m.ino() == self.ino)
    }

    /// Removes the segment at the path if it is not the pinned one and is
    /// the user's own (one iceoryx2 created, with global access).
    pub fn remove_replacement(&self) {
        if let Ok(m) = std::fs::symlink_metadata(&self.path)
            && (m.dev(), m.ino()) != (self.dev, self.ino)
            && m.uid() == user_root::uid()
        {
            let _ = std::fs::remove_file(&self.path);
        }
    }

    /// Fails if the namespace holds another management segment than this
    /// one: iceoryx2 named its own differently (its name, type or version
    /// no longer matches [`segment_path`]), so it may have made it 0666.
    ///
    /// # Errors
    /// [`SegmentError::Mismatch`] naming the other file.
    pub fn check_alone(&self, shm_prefix: &str) -> Result<(), SegmentError> {
        let Ok(dir) = std::fs::read_dir(SHM_DIR) else { return Ok(()) };
        for entry in dir.filter_map(Result::ok) {
            let name = entry.file_name().to_string_lossy().into_owned();
            if name.starts_with(shm_prefix) && name.ends_with(".global_mgmt") && entry.path() != self.path {
                return Err(SegmentError::Mismatch {
                    path: entry.path().display().to_string(),
                    expected: self.path.display().to_string(),
                });
            }
        }
        Ok(())
    }
}

/// The segment's path for the namespace of `config`.
#[must_use]
pub fn segment_path(config: &Config) -> PathBuf {
    Path::new(SHM_DIR).join(storage_config(config).path_for(&SEGMENT_NAME).file_name().to_string())
}

/// Makes sure the namespace of `config` has its segment, owner-only from
/// its creation, and pins it.
///
/// # Errors
/// The file belongs to another user, cannot be created or inspected, or is
/// exposed again on each of [`SECURE_ATTEMPTS`] attempts.
pub fn secure(config: &Config) -> Result<Pinned, SegmentError> {
    let path = segment_path(config);
    for _ in 0..SECURE_ATTEMPTS {
        create(config, &path)?;
        let Some(pinned) = pin(&path)? else { continue };
        if pinned.mode & 0o077 == 0 {
            return Ok(pinned.pinned);
        }
        // Ours but open to others (made by iceoryx2 itself): anyone may
        // hold it open, so it is replaced by a fresh inode. A node id stays
        // unique after the counter restarts (it holds the pid and the time).
        std::fs::remove_file(&path).map_err(|e| io(&path, &e.to_string()))?;
    }
    Err(SegmentError::Unstable { path: path.display().to_string(), attempts: SECURE_ATTEMPTS })
}

/// Creates the segment unless it exists: 0200 while initialised, then 0600.
fn create(config: &Config, path: &Path) -> Result<(), SegmentError> {
    let created = <Builder<'_, MgmtState> as NamedConceptBuilder<Storage<MgmtState>>>::new(&SEGMENT_NAME)
        .config(&storage_config(config))
        .has_ownership(false)
        .enable_global_access(false)
        .initializer(|state, _| {
            state.write(MgmtState::default());
            true
        })
        .create();
    match created {
        Ok(_) | Err(DynamicStorageCreateError::AlreadyExists) => Ok(()),
        Err(e) => Err(io(path, &format!("iceoryx2-cal could not create it ({e:?})"))),
    }
}

/// A pinned segment and its mode.
struct Checked {
    pinned: Pinned,
    mode: u32,
}

/// Opens the path itself (not a link's target) and checks its owner and
/// type; `None` if it is gone.
fn pin(path: &Path) -> Result<Option<Checked>, SegmentError> {
    let file = match std::fs::OpenOptions::new()
        .read(true)
        .custom_flags(libc::O_PATH | libc::O_NOFOLLOW | libc::O_CLOEXEC)
        .open(path)
    {
        Ok(f) => f,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(io(path, &e.to_string())),
    };
    let m = file.metadata().map_err(|e| io(path, &e.to_string()))?;
    let me = user_root::uid();
    if m.uid() != me {
        return Err(SegmentError::Foreign { path: path.display().to_string(), owner: m.uid(), me });
    }
    if !m.file_type().is_file() {
        return Err(io(path, "is not a regular file"));
    }
    let pinned = Pinned { path: path.to_owned(), _file: file, dev: m.dev(), ino: m.ino() };
    Ok(Some(Checked { pinned, mode: m.mode() & 0o777 }))
}

/// iceoryx2's storage configuration of the segment (its
/// `dynamic_storage_config`): the namespace's prefix, the suffix
/// `.<major>_<minor>_<patch>.global_mgmt`, the root path as hint, and
/// iceoryx2's type name.
fn storage_config(config: &Config) -> Configuration<MgmtState> {
    let ver = PackageVersion::get();
    let mut suffix = config.global.node.global_mgmt_suffix;
    // The suffix iceoryx2 builds the same way fits (it would panic otherwise).
    let _ = suffix.insert_bytes(0, format!(".{}_{}_{}", ver.major(), ver.minor(), ver.patch()).as_bytes());
    let mut c = Configuration::<MgmtState>::default()
        .prefix(&config.global.prefix)
        .suffix(&suffix)
        .path_hint(config.global.root_path());
    // SAFETY: MgmtState has the layout of the type named (one AtomicU32,
    // #[repr(C)]), which the tests check against iceoryx2 itself.
    unsafe {
        <Storage<MgmtState> as DynamicStorage<MgmtState>>::__internal_set_type_name_in_config(&mut c, SEGMENT_TYPE)
    };
    c
}

fn io(path: &Path, detail: &str) -> SegmentError {
    SegmentError::Io { path: path.display().to_string(), detail: detail.to_owned() }
}

#[cfg(test)]
#[path = "global_mgmt_tests.rs"]
mod tests;
