//! What a run ended with, per place and in all: the figures the CLI prints
//! (pairs kept, items to retry, requests per pair, time spent waiting).

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Duration;

use crate::http::{Service, ServiceCounts};

/// What one place ended with.
#[derive(Debug, Clone, PartialEq)]
pub struct PlaceReport {
    /// The place's name.
    pub name: String,
    /// Its folder.
    pub dir: PathBuf,
    /// FPV/BEV pairs in the dataset (images with both masks).
    pub kept_pairs: usize,
    /// Entries in `failed.jsonl`.
    pub failed: usize,
    /// Of those, the ones that failed for a transient reason: the next
    /// run asks for them again.
    pub to_retry: usize,
    /// One line per stage run.
    pub summaries: Vec<String>,
    /// Why the place stopped early, if it did.
    pub error: Option<String>,
}

/// What a run ended with.
#[derive(Debug, Clone)]
pub struct RunReport {
    /// Per place, in config order.
    pub places: Vec<PlaceReport>,
    /// Requests this run made, per service.
    pub requests: BTreeMap<Service, ServiceCounts>,
    /// Wall time each service's rate-limit window kept this run waiting
    /// (only services that did).
    pub waited: BTreeMap<Service, Duration>,
}

impl RunReport {
    /// Requests this run made, all services.
    pub fn total_requests(&self) -> u64 {
        self.requests.values().map(|c| c.requests).sum()
    }

    /// FPV/BEV pairs in the datasets, all places.
    pub fn kept_pairs(&self) -> usize {
        self.places.iter().map(|p| p.kept_pairs).sum()
    }

    /// This run's requests per kept pair (`None` without any pair).
    pub fn requests_per_pair(&self) -> Option<f64> {
        let k = self.kept_pairs();
        (k > 0).then(|| self.total_requests() as f64 / k as f64)
    }

    /// Whether every place finished and nothing failed.
    pub fn all_ok(&self) -> bool {
        self.places
            .iter()
            .all(|p| p.error.is_none() && p.failed == 0)
    }

    /// What the run waited for, e.g. `waited 31 s for Overpass slots, 60 s
    /// for Graph rate-limit windows`; `None` when it never waited.
    pub fn wait_line(&self) -> Option<String> {
        let parts: Vec<String> = self
            .waited
            .iter()
            .map(|(s, d)| {
                let what = match s {
                    Service::Overpass => "Overpass slots".to_owned(),
                    s => format!("{} rate-limit windows", s.name()),
                };
                format!("{:.0} s for {what}", d.as_secs_f64())
            })
            .collect();
        (!parts.is_empty()).then(|| format!("waited {}", parts.join(", ")))
    }

    /// Items that failed for a transient reason, all places: the next run
    /// asks for them again.
    pub fn to_retry(&self) -> usize {
        self.places.iter().map(|p| p.to_retry).sum()
    }

    /// The one-line request summary printed at the end of every run.
    pub fn request_line(&self) -> String {
        let per = |s: Service| self.requests.get(&s).map_or(0, |c| c.requests);
        let ratio = self
            .requests_per_pair()
            .map_or("n/a (no pair)".to_owned(), |r| format!("{r:.3}"));
        format!(
            "requests: {} (nominatim {}, tiles {}, graph {}, cdn {}, overpass {}) for {} kept FPV/BEV pairs: {} requests per pair",
            self.total_requests(),
            per(Service::Nominatim),
            per(Service::Tiles),
            per(Service::Graph),
            per(Service::Cdn),
            per(Service::Overpass),
            self.kept_pairs(),
            ratio
        )
    }
}
