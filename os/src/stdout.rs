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

/// [`print`] for data a person did not ask to see (a summary's JSON): it
/// goes to stdout when stdout is a pipe or a file, and is held back on a
/// terminal, where the caller says how to get it. Returns whether it was
/// printed.
///
/// # Errors
/// The write or the flush failed.
pub fn print_data(text: &str, what: &'static str) -> Result<bool, StdoutClosed> {
    use std::io::IsTerminal as _;
    if std::io::stdout().is_terminal() {
        return Ok(false);
    }
    print(text, what).map(|()| true)
}
