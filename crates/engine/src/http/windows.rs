//! Spent rate-limit windows: while one is closed, every worker holds its
//! requests to that service, and the wall time it stayed closed is counted
//! for the run's summary. How long a window lasts is the client's to
//! decide; this module keeps the closures.

use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use mapit_config::Service;

use super::options::LONGEST_WINDOW;

/// Per service: until when its window is closed, and for how long it was.
pub(super) struct Windows {
    closed_until: Vec<Mutex<Option<Instant>>>,
    /// Wall time closed, ms.
    waited_ms: Vec<AtomicU64>,
}

impl Windows {
    /// Every window open.
    pub(super) fn new() -> Windows {
        Windows {
            closed_until: Service::ALL.iter().map(|_| Mutex::new(None)).collect(),
            waited_ms: Service::ALL.iter().map(|_| AtomicU64::new(0)).collect(),
        }
    }

    /// Closes `service` for `d` from now (never shortening a closure
    /// already set), counting the wall time added.
    pub(super) fn close(&self, service: Service, d: Duration) {
        let now = Instant::now();
        let until = now + d.min(LONGEST_WINDOW);
        let mut c = self.closed_until[service.index()]
            .lock()
            .unwrap_or_else(|p| p.into_inner());
        let from = c.map_or(now, |t| t.max(now));
        if until > from {
            self.waited_ms[service.index()]
                .fetch_add((until - from).as_millis() as u64, Ordering::Relaxed);
            *c = Some(until);
        }
    }

    /// Sleeps while `service`'s window is closed; false when stopped.
    pub(super) fn wait(&self, service: Service, stop: &AtomicBool) -> bool {
        loop {
            if stop.load(Ordering::Relaxed) {
                return false;
            }
            let until = *self.closed_until[service.index()]
                .lock()
                .unwrap_or_else(|p| p.into_inner());
            match until {
                Some(t) if t > Instant::now() => {
                    std::thread::sleep((t - Instant::now()).min(Duration::from_millis(100)))
                }
                _ => return true,
            }
        }
    }

    /// Wall time each service's window was closed so far (only services
    /// that were).
    pub(super) fn waited(&self) -> BTreeMap<Service, Duration> {
        Service::ALL
            .iter()
            .filter_map(|&s| {
                let ms = self.waited_ms[s.index()].load(Ordering::Relaxed);
                (ms > 0).then(|| (s, Duration::from_millis(ms)))
            })
            .collect()
    }
}
