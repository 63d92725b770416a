//! Output files named on a command line (`--summary`, `--record`): checked
//! writable before a run starts, so a bad path is a usage error at once,
//! not a lost result after the run.

use std::path::Path;

/// Checks that `path` (given with `flag`) can be written: a missing parent
/// folder is created (`--summary runs/swap.json` on a fresh clone), an
/// existing file is opened for writing (not truncated), a new one is
/// created and removed again. A FIFO or a socket is refused: opening one
/// for writing blocks until a reader comes (for ever, and through SIGTERM),
/// and a reader of the check's open would see its end of file before the
/// result is written.
///
/// # Errors
/// It is a directory, a FIFO or a socket, or its folder or itself cannot be
/// opened or created; the message names the flag, the path and the reason.
pub fn check_writable(flag: &str, path: &Path) -> Result<(), String> {
    let fail = |e: std::io::Error| format!("{flag} {}: cannot be written: {e}", path.display());
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(fail)?;
    }
    if std::fs::metadata(path).is_ok_and(|m| m.is_dir()) {
        return Err(format!("{flag} {}: is a directory", path.display()));
    }
    if let Some(kind) = std::fs::metadata(path).ok().and_then(|m| special_kind(&m)) {
        return Err(format!(
            "{flag} {}: is {kind}; only a regular file or a character device (such as /dev/null) can be written",
            path.display()
        ));
    }
    if path.exists() {
        std::fs::OpenOptions::new().write(true).open(path).map_err(fail)?;
    } else {
        std::fs::OpenOptions::new().write(true).create_new(true).open(path).map_err(fail)?;
        std::fs::remove_file(path).map_err(fail)?;
    }
    Ok(())
}

/// "a FIFO" or "a socket" for the file types an output must not be.
fn special_kind(m: &std::fs::Metadata) -> Option<&'static str> {
    use std::os::unix::fs::FileTypeExt;
    let t = m.file_type();
    if t.is_fifo() {
        Some("a FIFO")
    } else if t.is_socket() {
        Some("a socket")
    } else {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::check_writable;

    #[test]
    fn a_fifo_is_refused_at_once_and_dev_null_is_not() {
        let dir = std::env::temp_dir().join(format!("ssw-output-file-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let fifo = dir.join("out.json");
        let made = std::process::Command::new("mkfifo").arg(&fifo).status().expect("mkfifo runs");
        assert!(made.success());
        let got = check_writable("--summary", &fifo);
        let sock = dir.join("out.sock");
        let listener = std::os::unix::net::UnixListener::bind(&sock).expect("socket");
        let got_sock = check_writable("--record", &sock);
        drop(listener);
        std::fs::remove_dir_all(&dir).unwrap();
        let e = got.expect_err("a FIFO is refused");
        assert!(e.starts_with("--summary ") && e.contains("out.json: is a FIFO"), "{e}");
        assert!(got_sock.expect_err("a socket is refused").contains("out.sock: is a socket"));
        assert_eq!(check_writable("--record", std::path::Path::new("/dev/null")), Ok(()));
    }
}
