//! Reading a user-named input file (a scenario, a STATE.json) safely: only
//! a regular file (a FIFO would block in open(), /dev/zero never ends), at
//! most [`MAX_INPUT_BYTES`], from a path of at most
//! [`crate::capacity::PATH_CAPACITY`] bytes (the run's static data carries
//! the scenario's absolute path). Every refusal is an `io::Error` whose
//! message names the rule.

use std::io::{self, Read};
use std::os::unix::fs::FileTypeExt;
use std::path::Path;

use crate::capacity::PATH_CAPACITY;

/// Largest input file read [bytes] (4 MiB; the largest shipped scenario is
/// a few KB, a 1024-agent explicit one about 100 KB).
pub const MAX_INPUT_BYTES: u64 = 4 << 20;

fn refuse(message: String) -> io::Error {
    io::Error::new(io::ErrorKind::InvalidInput, message)
}

/// What kind of file a non-regular one is, for the message.
fn kind(t: std::fs::FileType) -> &'static str {
    if t.is_dir() {
        "a directory"
    } else if t.is_fifo() {
        "a FIFO (named pipe)"
    } else if t.is_char_device() {
        "a character device"
    } else if t.is_block_device() {
        "a block device"
    } else if t.is_socket() {
        "a socket"
    } else {
        "not a regular file"
    }
}

/// Checks that `path` is a regular file (following symbolic links) without
/// opening it: opening a FIFO blocks until a writer comes. For inputs read
/// whole by [`read_text`] or streamed (a recording may exceed the cap).
///
/// # Errors
/// The file is missing or not a regular file.
pub fn regular_file(path: &Path) -> io::Result<()> {
    let t = std::fs::metadata(path)?.file_type();
    if t.is_file() { Ok(()) } else { Err(refuse(format!("{}: only a regular file is read", kind(t)))) }
}

/// The file's text, checked as the module says.
///
/// # Errors
/// The path is too long, the file is missing, not a regular file, larger
/// than [`MAX_INPUT_BYTES`], unreadable, or not UTF-8.
pub fn read_text(path: &Path) -> io::Result<String> {
    let absolute = std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf());
    let len = absolute.as_os_str().len();
    if len > PATH_CAPACITY {
        return Err(refuse(format!("the absolute path is {len} bytes, at most {PATH_CAPACITY} are allowed")));
    }
    regular_file(path)?;
    let file = std::fs::File::open(path)?;
    let meta = file.metadata()?;
    if !meta.is_file() {
        return Err(refuse(format!("{}: only a regular file is read", kind(meta.file_type()))));
    }
    let mut bytes = Vec::new();
    file.take(MAX_INPUT_BYTES + 1).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > MAX_INPUT_BYTES {
        return Err(refuse(format!("larger than {MAX_INPUT_BYTES} bytes (4 MiB), the most an input file may be")));
    }
    String::from_utf8(bytes)
        .map_err(|_| io::Error::new(io::ErrorKind::InvalidData, "stream did not contain valid UTF-8"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn devices_directories_and_long_paths_are_refused() {
        for (p, what) in [("/dev/zero", "character device"), ("/", "directory"), ("/dev/null", "character device")] {
            let e = read_text(Path::new(p)).expect_err(p).to_string();
            assert!(e.contains(what) && e.contains("only a regular file"), "{p}: {e}");
        }
        let long = "a/".repeat(600);
        let e = read_text(Path::new(&long)).expect_err("long").to_string();
        assert!(e.contains("at most 1024"), "{e}");
    }

    #[test]
    fn a_file_over_the_cap_is_refused_and_one_under_it_read() {
        let dir = std::env::temp_dir().join(format!("safeswarm-input-file-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let big = dir.join("big.toml");
        std::fs::write(&big, vec![b'#'; MAX_INPUT_BYTES as usize + 1]).unwrap();
        let e = read_text(&big).expect_err("too big").to_string();
        let small = dir.join("small.toml");
        std::fs::write(&small, "dim = 2\n").unwrap();
        let ok = read_text(&small);
        std::fs::remove_dir_all(&dir).unwrap();
        assert!(e.contains("larger than 4194304 bytes"), "{e}");
        assert_eq!(ok.unwrap(), "dim = 2\n");
    }
}
