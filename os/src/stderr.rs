//! The binaries' stderr: a closed terminal (SIGHUP), a closed pipe
//! (`2>&1 | head`) or a full device (`2>/dev/full`) drops the message
//! instead of panicking (`eprintln!` panics on a failed write, which would
//! lose the summary and leave the run's files behind). Each crate that
//! prints to stderr shadows `eprintln!` at its root with
//! [`quiet_eprintln!`](crate::quiet_eprintln), which calls [`line`].

use std::io::Write;

/// Writes `args` and a newline to stderr; a failed write is dropped (there
/// is nowhere left to report it: the exit code and the output files still
/// tell the outcome).
pub fn line(args: std::fmt::Arguments<'_>) {
    let mut err = std::io::stderr().lock();
    let _dropped = err.write_fmt(args).and_then(|()| err.write_all(b"\n"));
}

/// `eprintln!` that never panics: a crate root says
/// `macro_rules! eprintln { ($($t:tt)*) => { safeswarm_os::quiet_eprintln!($($t)*) }; }`
/// before its modules, and every `eprintln!` below it writes through [`line`].
#[macro_export]
macro_rules! quiet_eprintln {
    ($($arg:tt)*) => {
        $crate::stderr::line(format_args!($($arg)*))
    };
}
