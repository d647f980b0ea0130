//! Requests, retries and failures per service, counted as they happen so
//! that a run can report its requests per kept pair (and a sharded job
//! add its parts' counts up).

use std::collections::BTreeMap;
use std::sync::atomic::{AtomicU64, Ordering};

use mapit_config::Service;

/// Requests made to one service.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ServiceCounts {
    /// Requests sent (each attempt counts).
    pub requests: u64,
    /// Attempts that were retried.
    pub retries: u64,
    /// Requests whose final outcome was a failure.
    pub failures: u64,
}

#[derive(Default)]
struct Counters {
    requests: AtomicU64,
    retries: AtomicU64,
    failures: AtomicU64,
}

/// One set of counters per service, shared by every worker.
pub(super) struct ServiceCounters(Vec<Counters>);

impl ServiceCounters {
    pub(super) fn new() -> ServiceCounters {
        ServiceCounters(Service::ALL.iter().map(|_| Counters::default()).collect())
    }

    /// One more request sent to `service`.
    pub(super) fn request(&self, service: Service) {
        self.0[service.index()]
            .requests
            .fetch_add(1, Ordering::Relaxed);
    }

    /// One more attempt at `service` to be made again.
    pub(super) fn retry(&self, service: Service) {
        self.0[service.index()]
            .retries
            .fetch_add(1, Ordering::Relaxed);
    }

    /// One more request to `service` that ended in a failure.
    pub(super) fn failure(&self, service: Service) {
        self.0[service.index()]
            .failures
            .fetch_add(1, Ordering::Relaxed);
    }

    /// The counts so far, per service.
    pub(super) fn snapshot(&self) -> BTreeMap<Service, ServiceCounts> {
        Service::ALL
            .iter()
            .map(|&s| {
                let c = &self.0[s.index()];
                (
                    s,
                    ServiceCounts {
                        requests: c.requests.load(Ordering::Relaxed),
                        retries: c.retries.load(Ordering::Relaxed),
                        failures: c.failures.load(Ordering::Relaxed),
                    },
                )
            })
            .collect()
    }

    /// Requests sent so far, all services.
    pub(super) fn total_requests(&self) -> u64 {
        self.0
            .iter()
            .map(|c| c.requests.load(Ordering::Relaxed))
            .sum()
    }
}
