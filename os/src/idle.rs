//! What idle CPUs do during a real-time run (`world stress --rt-idle`): the
//! kernel's CPU wake-up latency request (PM QoS, `/dev/cpu_dma_latency`).
//!
//! An idle CPU normally halts, and on a virtual machine waking a halted
//! vCPU costs tens of microseconds (docs/runtime.md §14 item 11): the timer
//! that starts a tick, and every wake-up of an agent on another CPU, pays
//! it. While a process holds `/dev/cpu_dma_latency` open with 0 written,
//! the kernel's idle loop keeps every CPU in its polling state instead: a
//! woken task runs at once. This is the kernel's idle task, not a spinning
//! process: it runs only when nothing else is runnable and yields the
//! moment something is. The request ends when the file is closed (on
//! [`IdleHold`]'s drop, or by the kernel when the process exits however it
//! exits), so nothing outlives the run. It is the same request `cyclictest`
//! makes by default. Its cost: the CPUs never rest during the run (power;
//! on a VM the host sees its vCPUs busy).

use std::fs::{File, OpenOptions};
use std::io::{Read, Write};

use serde::Serialize;

/// The kernel's CPU latency request device.
pub const DEVICE: &str = "/dev/cpu_dma_latency";

/// The wake-up latency asked for with [`Idle::Poll`] [µs]: 0, the polling
/// idle state only.
pub const POLL_LATENCY_US: i32 = 0;

/// What idle CPUs do during a real-time run (`--rt-idle`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Idle {
    /// Poll: the run holds a wake-up latency of [`POLL_LATENCY_US`] (the
    /// default with `--rt`).
    #[default]
    Poll,
    /// Whatever idle states the machine chooses (no request).
    Sleep,
}

impl Idle {
    /// The option's name.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Poll => "poll",
            Self::Sleep => "sleep",
        }
    }
}

/// What was asked for and what the kernel holds, read back from it.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize)]
pub struct IdleGrant {
    /// `--rt-idle`: poll or sleep.
    pub asked: &'static str,
    /// The wake-up latency the kernel holds while the run holds its request
    /// [µs] (read back from [`DEVICE`]); None with `sleep` or when refused.
    pub held_us: Option<i32>,
    /// The kernel's cpuidle driver (None: it has none, so the request
    /// has no effect: idle CPUs halt whatever it says).
    pub driver: Option<String>,
    /// Why the request was refused or has no effect (None: granted, or
    /// nothing asked).
    pub refused: Option<String>,
}

/// A held latency request: released when dropped.
#[derive(Debug)]
pub struct IdleHold {
    _device: File,
}

/// Asks for `idle`: with [`Idle::Poll`], opens [`DEVICE`], writes
/// [`POLL_LATENCY_US`] and keeps it open (the hold), then reads back what
/// the kernel holds. A refusal (not root, no such device) is reported in
/// the grant, not fatal: the run goes on with the machine's idle states.
#[must_use]
pub fn request(idle: Idle) -> (Option<IdleHold>, IdleGrant) {
    let mut grant = IdleGrant { asked: idle.name(), ..IdleGrant::default() };
    if idle == Idle::Sleep {
        return (None, grant);
    }
    grant.driver = cpuidle_driver();
    if grant.driver.is_none() {
        grant.refused = Some(format!(
            "idle CPUs polling: the kernel has no cpuidle driver ({DRIVER}), so idle CPUs halt whatever {DEVICE} says"
        ));
        return (None, grant);
    }
    match hold(POLL_LATENCY_US) {
        Ok((hold, held)) => {
            grant.held_us = Some(held);
            (Some(hold), grant)
        }
        Err((step, e)) => {
            let root = if e.kind() == std::io::ErrorKind::PermissionDenied { " (root only)" } else { "" };
            grant.refused = Some(format!("idle CPUs polling: {step} {DEVICE}: {e}{root}"));
            (None, grant)
        }
    }
}

/// Where the kernel names its cpuidle driver.
pub const DRIVER: &str = "/sys/devices/system/cpu/cpuidle/current_driver";

/// The cpuidle driver's name; None when there is none (`none`, or no
/// such file).
fn cpuidle_driver() -> Option<String> {
    let name = std::fs::read_to_string(DRIVER).ok()?.trim().to_owned();
    (!name.is_empty() && name != "none").then_some(name)
}

/// Holds a wake-up latency of `latency_us`; returns the hold and the
/// latency the kernel now holds (the smallest any process asks for), or
/// the step that failed.
fn hold(latency_us: i32) -> Result<(IdleHold, i32), (&'static str, std::io::Error)> {
    let mut device = OpenOptions::new().read(true).write(true).open(DEVICE).map_err(|e| ("opening", e))?;
    device.write_all(&latency_us.to_ne_bytes()).map_err(|e| ("writing 0 µs to", e))?;
    let held = read_latency(&mut device).map_err(|e| ("reading back", e))?;
    Ok((IdleHold { _device: device }, held))
}

/// The latency the kernel holds, as the device reports it: a native-endian
/// 32-bit integer [µs].
fn read_latency(device: &mut File) -> std::io::Result<i32> {
    let mut now = [0u8; 4];
    device.read_exact(&mut now)?;
    Ok(i32::from_ne_bytes(now))
}

/// The wake-up latency the kernel holds now [µs] (read from [`DEVICE`]).
///
/// # Errors
/// The device cannot be opened or read.
pub fn held_now() -> std::io::Result<i32> {
    read_latency(&mut File::open(DEVICE)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn is_root() -> bool {
        // SAFETY: geteuid takes no arguments and cannot fail.
        unsafe { libc::geteuid() == 0 }
    }

    #[test]
    fn sleep_asks_for_nothing() {
        let (hold, grant) = request(Idle::Sleep);
        assert!(hold.is_none());
        assert_eq!(grant, IdleGrant { asked: "sleep", held_us: None, driver: None, refused: None });
    }

    /// As root on a kernel with a cpuidle driver and the device, the
    /// request is held at 0 µs while the hold lives and released with it;
    /// otherwise it is refused, naming the device.
    #[test]
    fn poll_holds_a_zero_latency_until_dropped_or_says_why_not() {
        let before = held_now().ok();
        let (hold, grant) = request(Idle::Poll);
        assert_eq!(grant.asked, "poll");
        if is_root() && before.is_some() && cpuidle_driver().is_some() {
            assert!(hold.is_some(), "{grant:?}");
            assert_eq!((grant.held_us, &grant.refused), (Some(0), &None), "the smallest request is ours, 0");
            drop(hold);
            // Another process's request may still hold 0: then only "no
            // lower than before" can be said of ours.
            let after = held_now().expect("readable");
            assert!(before == Some(0) || after > 0, "our request outlived its hold: {after} µs");
        } else {
            assert!(hold.is_none() && grant.held_us.is_none(), "{grant:?}");
            assert!(grant.refused.as_deref().is_some_and(|r| r.contains(DEVICE)), "{grant:?}");
        }
    }
}
