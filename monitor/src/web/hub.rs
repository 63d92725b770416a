//! The handoff between the monitor's loop and the browsers: the newest
//! frame wins. Publishing replaces one shared frame and wakes the streams
//! (a short lock, no I/O, no queue), so a slow or gone browser never slows
//! the monitor: it just gets the newest frame when it is ready again.
//! The hub also keeps the charts' last [`HISTORY`] points, which a page
//! opened mid-run gets first, so its charts start full, not empty.

use std::collections::VecDeque;
use std::sync::{Arc, Condvar, Mutex, PoisonError};
use std::time::Duration;

/// Chart points kept for a page that opens mid-run: the page's own chart
/// length (map.js HISTORY), at most 30 s at one frame per 50 ms.
pub const HISTORY: usize = 600;

/// One point of the page's three charts.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct ChartPoint {
    /// Time [s].
    pub t: f64,
    /// The closest distance [m].
    pub min_d: Option<f64>,
    /// ln H (23).
    pub ln_h: Option<f64>,
    /// The certificate margin d(ln H)/dt + κN.
    pub margin: Option<f64>,
}

#[derive(Debug, Default)]
struct Latest {
    generation: u64,
    frame: Option<Arc<str>>,
    history: VecDeque<ChartPoint>,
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

    /// [`Hub::publish`] of a frame whose charts' point is `point`.
    pub fn publish_point(&self, frame: String, point: ChartPoint) {
        {
            let mut l = self.latest.lock().unwrap_or_else(PoisonError::into_inner);
            if l.history.len() == HISTORY {
                l.history.pop_front();
            }
            l.history.push_back(point);
        }
        self.publish(frame);
    }

    /// The charts' points so far, as the page's first message
    /// (`{"history": [...]}`); `None` before any.
    pub fn history_json(&self) -> Option<String> {
        let l = self.latest.lock().unwrap_or_else(PoisonError::into_inner);
        (!l.history.is_empty()).then(|| serde_json::json!({ "history": l.history }).to_string())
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

    #[test]
    fn the_charts_keep_their_last_points_for_a_page_opened_later() {
        let hub = Hub::default();
        assert!(hub.history_json().is_none(), "no point yet");
        for k in 0..HISTORY + 5 {
            let t = k as f64;
            hub.publish_point(format!("{k}"), ChartPoint { t, min_d: Some(t), ln_h: None, margin: Some(-t) });
        }
        let h: serde_json::Value = serde_json::from_str(&hub.history_json().expect("points")).expect("JSON");
        let points = h["history"].as_array().expect("an array");
        assert_eq!(points.len(), HISTORY, "bounded");
        assert_eq!(points[0]["t"], 5.0, "the oldest points go first");
        assert_eq!(points[HISTORY - 1]["margin"], -((HISTORY + 4) as f64));
        assert!(points[0]["ln_h"].is_null());
    }
}
