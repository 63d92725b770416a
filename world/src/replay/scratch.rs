//! The replay's scratch folder: the embedded scenario and the replay's own
//! recording, removed with the folder when the replay ends, on every path.

use std::ffi::OsStr;
use std::path::PathBuf;
use std::time::{SystemTime, UNIX_EPOCH};

use super::ReplayError;

/// A folder of the system's temporary directory, removed on drop.
pub(super) struct Scratch {
    dir: PathBuf,
}

impl Scratch {
    /// Creates `safeswarm-replay-<pid>-<ns>` in the temporary directory.
    pub(super) fn new() -> Result<Self, ReplayError> {
        let ns = SystemTime::now().duration_since(UNIX_EPOCH).map_or(0, |d| d.subsec_nanos());
        let dir = std::env::temp_dir().join(format!("safeswarm-replay-{}-{ns}", std::process::id()));
        std::fs::create_dir(&dir).map_err(|source| ReplayError::Scratch { path: dir.clone(), source })?;
        Ok(Self { dir })
    }

    /// The path of `name` in the folder.
    pub(super) fn file(&self, name: &str) -> PathBuf {
        self.dir.join(name)
    }

    /// Writes `text` as `name` in the folder; returns its path.
    pub(super) fn write(&self, name: &OsStr, text: &str) -> Result<PathBuf, ReplayError> {
        let path = self.dir.join(name);
        std::fs::write(&path, text).map_err(|source| ReplayError::Scratch { path: path.clone(), source })?;
        Ok(path)
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}
