//! The handoff between the monitor's loop and the browsers: the newest
//! frame wins. Publishing replaces one shared frame and wakes the streams
//! (a short lock, no I/O, no queue), so a slow or gone browser never slows
//! the monitor: it just gets the newest frame when it is ready again.

use std::sync::{Arc, Condvar, Mutex, PoisonError};
use std::time::Duration;

#[derive(Debug, Default)]
struct Latest {
    generation: u64,
    frame: Option<Arc<str>>,
}

/// The newest frame, shared by every stream.
#[derive(Debug, Default)]
pub struct Hub {
    latest: Mutex<Latest>,
    changed: Condvar,
}

impl Hub {
    /// Replaces the frame and wakes every stream.
    pub fn publish(&self, frame: String) {
        let mut l = self.latest.lock().unwrap_or_else(PoisonError::into_inner);
        l.generation += 1;
        l.frame = Some(Arc::from(frame));
        drop(l);
        self.changed.notify_all();
    }

    /// The frame after generation `seen`, waiting up to `timeout` for one;
    /// `None` when none came.
    pub fn next(&self, seen: u64, timeout: Duration) -> Option<(u64, Arc<str>)> {
        let l = self.latest.lock().unwrap_or_else(PoisonError::into_inner);
        let (l, _) = self
            .changed
            .wait_timeout_while(l, timeout, |l| l.generation == seen)
            .unwrap_or_else(PoisonError::into_inner);
        (l.generation != seen).then(|| l.frame.clone().map(|f| (l.generation, f))).flatten()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_newest_frame_wins_and_a_reader_that_saw_it_waits() {
        let hub = Hub::default();
        assert!(hub.next(0, Duration::from_millis(1)).is_none(), "nothing published yet");
        hub.publish("a".into());
        hub.publish("b".into());
        let (g, f) = hub.next(0, Duration::from_millis(1)).expect("a frame");
        assert_eq!((g, &*f), (2, "b"), "a slow reader skips to the newest frame");
        assert!(hub.next(g, Duration::from_millis(1)).is_none(), "no newer frame: the wait times out");
    }
}
