//! Output files named on a command line (`--summary`, `--record`): checked
//! writable before a run starts, so a bad path is a usage error at once,
//! not a lost result after the run.

use std::path::Path;

/// Checks that `path` (given with `flag`) can be written: a missing parent
/// folder is created (`--summary runs/swap.json` on a fresh clone), an
/// existing file is opened for writing (not truncated), a new one is
/// created and removed again.
///
/// # Errors
/// It is a directory, or its folder or itself cannot be opened or created;
/// the message names the flag, the path and the reason.
pub fn check_writable(flag: &str, path: &Path) -> Result<(), String> {
    let fail = |e: std::io::Error| format!("{flag} {}: cannot be written: {e}", path.display());
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(fail)?;
    }
    if std::fs::metadata(path).is_ok_and(|m| m.is_dir()) {
        return Err(format!("{flag} {}: is a directory", path.display()));
    }
    if path.exists() {
        std::fs::OpenOptions::new().write(true).open(path).map_err(fail)?;
    } else {
        std::fs::OpenOptions::new().write(true).create_new(true).open(path).map_err(fail)?;
        std::fs::remove_file(path).map_err(fail)?;
    }
    Ok(())
}
