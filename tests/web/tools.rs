//! The outside tools the web tests use: the Python of the test environment
//! (`SAFESWARM_PYTHON`, with the `mcap` package) and headless Chromium.
//! A missing tool skips its test with one line saying why, and fails it
//! under `SAFESWARM_CI=1`.

use std::path::PathBuf;
use std::process::Command;

/// Says what is skipped and why; panics under `SAFESWARM_CI=1`.
pub fn skip(what: &str, why: &str) {
    let line = format!("web test: skipped {what}: {why}");
    assert!(std::env::var_os("SAFESWARM_CI").is_none(), "{line} (SAFESWARM_CI=1: tools must be present)");
    eprintln!("{line}");
}

/// `SAFESWARM_PYTHON` when it runs and imports `mcap`.
pub fn python_with_mcap() -> Result<PathBuf, String> {
    let py = std::env::var_os("SAFESWARM_PYTHON").ok_or("SAFESWARM_PYTHON is not set")?;
    let ok = Command::new(&py).args(["-c", "import mcap.reader"]).status().is_ok_and(|s| s.success());
    if ok { Ok(PathBuf::from(py)) } else { Err(format!("{} cannot import mcap", py.to_string_lossy())) }
}

#[allow(dead_code)]
/// `chromium` on PATH, when it runs.
pub fn chromium() -> Result<PathBuf, String> {
    let ok = Command::new("chromium").arg("--version").output().is_ok_and(|o| o.status.success());
    if ok { Ok(PathBuf::from("chromium")) } else { Err("no `chromium` on PATH (Debian package chromium)".into()) }
}
