//! The binaries' stdout: a closed or full stdout (`world run | head`,
//! `> /dev/full`) is an error the caller reports in one line, never a
//! panic with a backtrace (`println!` panics on a failed write).

use std::io::Write;

/// Writing to stdout failed.
#[derive(Debug, thiserror::Error)]
#[error("stdout is closed or full ({0}); {1} was not printed")]
pub struct StdoutClosed(pub std::io::Error, pub &'static str);

/// Writes `text` and a newline to stdout and flushes; `what` names it in
/// the error ("the summary").
///
/// # Errors
/// The write or the flush failed.
pub fn print(text: &str, what: &'static str) -> Result<(), StdoutClosed> {
    let mut out = std::io::stdout().lock();
    writeln!(out, "{text}").and_then(|()| out.flush()).map_err(|e| StdoutClosed(e, what))
}
