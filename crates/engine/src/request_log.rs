//! The request counts of each part of a sharded job, logged as it runs
//! (`shards/runs/<part>/<run>.json`) and summed back: a part killed with
//! -9 still counts, all but its last moments, in the job's totals.

use std::collections::BTreeMap;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use crate::error::EngineError;
use crate::fsio;
use crate::http::Client;
use crate::mirror::Mirror;
use crate::shard::{self, Requests};
use crate::state;

/// The folder of the logs, under [`shard::SHARDS_DIR`].
const RUNS_DIR: &str = "runs";

/// A part's request counts, written every [`RequestLog::EVERY`] (when
/// they changed), when flushed (as each phase ends) and when it ends to
/// `shards/runs/<part>/<run>.json` (and the mirror), from a thread of its
/// own; the run id keeps every run of a part apart.
pub(crate) struct RequestLog {
    done: Arc<AtomicBool>,
    writer: Arc<dyn Fn() + Send + Sync>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl RequestLog {
    const EVERY: Duration = Duration::from_millis(500);

    /// Starts logging `client`'s counts as part `part` of the job whose
    /// output folder is `out`.
    pub(crate) fn start(
        out: &Path,
        mirror: Option<Arc<dyn Mirror>>,
        part: &str,
        client: Arc<Client>,
    ) -> RequestLog {
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos());
        let run = format!("{nanos}-{}", std::process::id());
        let rel = format!("{}/{RUNS_DIR}/{part}/{run}.json", shard::SHARDS_DIR);
        let path = out.join(&rel);
        let counter = client.clone();
        let writer: Arc<dyn Fn() + Send + Sync> = Arc::new(move || {
            let requests: BTreeMap<&str, Requests> = client
                .counts()
                .into_iter()
                .map(|(s, c)| {
                    (
                        s.name(),
                        Requests {
                            requests: c.requests,
                            retries: c.retries,
                            failures: c.failures,
                        },
                    )
                })
                .collect();
            let bytes = state::to_json(&serde_json::json!({ "requests": requests }));
            // A log that cannot be written costs only its figures.
            if let Some(dir) = path.parent() {
                let _ = fsio::create_dir(dir);
            }
            let _ = fsio::write_atomic(&path, &bytes);
            if let Some(m) = &mirror {
                let _ = m.put(&rel, &bytes);
            }
        });
        writer();
        let done = Arc::new(AtomicBool::new(false));
        let (d, w) = (done.clone(), writer.clone());
        let thread = std::thread::spawn(move || {
            // Written only when a request was made since the last time.
            let mut last = client_total(&counter);
            while !d.load(Ordering::Relaxed) {
                std::thread::sleep(Self::EVERY);
                let now = client_total(&counter);
                if now != last {
                    last = now;
                    w();
                }
            }
        });
        RequestLog {
            done,
            writer,
            thread: Some(thread),
        }
    }

    /// Writes the counts now.
    pub(crate) fn flush(&self) {
        (self.writer)();
    }
}

/// Attempts and retries so far, all services: what changes with a request.
fn client_total(c: &Client) -> (u64, u64) {
    c.counts()
        .values()
        .fold((0, 0), |(r, t), c| (r + c.requests, t + c.retries))
}

impl Drop for RequestLog {
    fn drop(&mut self) {
        self.done.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
        (self.writer)();
    }
}

/// The requests logged under `out` by the parts of the job `part` accepts
/// (`shards/runs/<part>/<run>.json`), every run of each summed.
pub(crate) fn logged_requests(
    out: &Path,
    part: impl Fn(&str) -> bool,
) -> Result<BTreeMap<String, Requests>, EngineError> {
    let runs = out.join(shard::SHARDS_DIR).join(RUNS_DIR);
    let mut totals: BTreeMap<String, Requests> = BTreeMap::new();
    let mut parts: Vec<String> = match std::fs::read_dir(&runs) {
        Ok(d) => d
            .filter_map(|e| e.ok()?.file_name().into_string().ok())
            .collect(),
        Err(_) => Vec::new(),
    };
    parts.sort();
    for p in parts.into_iter().filter(|p| part(p)) {
        for name in fsio::list_files(&runs.join(&p))? {
            let v: serde_json::Value = state::read_json(&runs.join(&p).join(&name))?;
            let r: BTreeMap<String, Requests> =
                serde_json::from_value(v["requests"].clone()).unwrap_or_default();
            for (s, c) in r {
                let t = totals.entry(s).or_default();
                t.requests += c.requests;
                t.retries += c.retries;
                t.failures += c.failures;
            }
        }
    }
    Ok(totals)
}
