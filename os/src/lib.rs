//! The OS layer every safeswarm process stands on, with no knowledge of the
//! wire: termination signals, the host's monotonic clock, real-time
//! scheduling and idle CPUs, a guarded mapping that survives a truncated file
//! (SIGBUS), the per-user private roots and run locks, bounded reads of
//! untrusted files, output files, and stdout/stderr that never panic.

pub mod child_exit;
pub mod clock;
pub mod cpu_time;
pub mod huge_text;
pub mod idle;
pub mod output_file;
pub mod process_exit;
pub mod readable;
pub mod rt;
pub mod run_lock;
pub mod sigbus;
pub mod signals;
pub mod stderr;
pub mod stdout;
pub mod user_root;
