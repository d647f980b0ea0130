//! The engine's HTTP client: the request loop that puts the other modules
//! together. Each attempt waits for its service's window and rate, takes a
//! slot, goes on the wire, and its answer's [`Verdict`] decides what comes
//! next: the data, a backoff and another attempt, a closed window, or an
//! [`HttpError`] (a fatal one stops every worker).

use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use mapit_config::Service;

use super::backoff::Backoff;
use super::bucket::Bucket;
use super::counters::{ServiceCounters, ServiceCounts};
use super::error::HttpError;
use super::options::{ClientOptions, DEFAULT_WINDOW, LONGEST_WINDOW};
use super::slots::Semaphore;
use super::transport::{Method, Response, Transport, TransportError};
use super::verdict::Verdict;
use super::windows::Windows;

/// The engine's HTTP client; share it by reference across worker threads.
pub struct Client {
    transport: Transport,
    buckets: Vec<Bucket>,
    counters: ServiceCounters,
    slots: Semaphore,
    backoff: Backoff,
    options: ClientOptions,
    stop: Arc<AtomicBool>,
    fatal: Mutex<Option<HttpError>>,
    windows: Windows,
}

impl Client {
    /// A client with `options`; `stop` makes waiting requests give up.
    pub fn new(options: ClientOptions, stop: Arc<AtomicBool>) -> Client {
        let transport = Transport::new(
            options.user_agent.as_str(),
            options.retry.timeout,
            options.max_body,
        );
        let buckets = Service::ALL
            .iter()
            .map(|s| match options.rates.get(s) {
                Some(&r) => Bucket::new(r, r.max(1.0)),
                None => Bucket::new(f64::INFINITY, 1.0),
            })
            .collect();
        Client {
            transport,
            buckets,
            counters: ServiceCounters::new(),
            slots: Semaphore::new(options.concurrency),
            backoff: Backoff::new(options.retry, options.seed),
            options,
            stop,
            fatal: Mutex::new(None),
            windows: Windows::new(),
        }
    }

    /// Wall time each service's rate-limit window was closed so far (only
    /// services that were).
    pub fn waited(&self) -> BTreeMap<Service, Duration> {
        self.windows.waited()
    }

    /// The first fatal error (a rejected token), which stopped the run.
    pub fn fatal(&self) -> Option<HttpError> {
        self.fatal.lock().unwrap_or_else(|p| p.into_inner()).clone()
    }

    /// Requests so far, per service.
    pub fn counts(&self) -> BTreeMap<Service, ServiceCounts> {
        self.counters.snapshot()
    }

    /// Total requests sent, all services.
    pub fn total_requests(&self) -> u64 {
        self.counters.total_requests()
    }

    /// `GET url` with `headers`, retried as `classify` says.
    pub fn get(
        &self,
        service: Service,
        url: &str,
        headers: &[(String, String)],
        classify: &dyn Fn(&Response) -> Verdict,
    ) -> Result<Response, HttpError> {
        self.request(service, Method::Get, url, headers, classify)
    }

    /// One request with retries.
    pub fn request(
        &self,
        service: Service,
        method: Method<'_>,
        url: &str,
        headers: &[(String, String)],
        classify: &dyn Fn(&Response) -> Verdict,
    ) -> Result<Response, HttpError> {
        let policy = self.options.retry;
        let counters = &self.counters;
        let timeout = self
            .options
            .timeouts
            .get(&service)
            .copied()
            .unwrap_or(policy.timeout);
        let (mut attempt, mut waits) = (0u32, 0u32);
        loop {
            attempt += 1;
            if self.stop.load(Ordering::Relaxed) {
                return Err(HttpError::Stopped { url: url.into() });
            }
            if !self.windows.wait(service, &self.stop)
                || !self.buckets[service.index()].acquire(&self.stop)
            {
                return Err(HttpError::Stopped { url: url.into() });
            }
            let outcome = {
                let _slot = self.slots.acquire();
                counters.request(service);
                self.transport.send(method, url, headers, timeout)
            };
            let (reason, retry_after) = match outcome {
                Ok(resp) => match classify(&resp) {
                    Verdict::Accept => return Ok(resp),
                    Verdict::Retry(r) => (format!("HTTP {}: {r}", resp.status), resp.retry_after_s),
                    Verdict::Wait(r) => {
                        // A window is not an attempt; but a window that
                        // never reopens must end too.
                        attempt -= 1;
                        waits += 1;
                        if waits > self.options.max_waits {
                            counters.failure(service);
                            return Err(HttpError::Exhausted {
                                service: service.name(),
                                url: url.into(),
                                attempts: attempt + waits,
                                reason: format!(
                                    "HTTP {}: {r} (waited for {} windows)",
                                    resp.status, self.options.max_waits
                                ),
                            });
                        }
                        counters.retry(service);
                        let d = self.window_delay(service, resp.retry_after_s);
                        self.close_window(service, d);
                        continue;
                    }
                    Verdict::Shrink(r) => {
                        return Err(HttpError::TooLarge {
                            service: service.name(),
                            url: url.into(),
                            reason: format!("HTTP {}: {r}", resp.status),
                        })
                    }
                    Verdict::Fatal(r) => {
                        counters.failure(service);
                        let e = HttpError::Fatal {
                            service: service.name(),
                            url: url.into(),
                            reason: format!("HTTP {}: {r}", resp.status),
                        };
                        // Nothing else can succeed: stop the other workers.
                        self.fatal
                            .lock()
                            .unwrap_or_else(|p| p.into_inner())
                            .get_or_insert_with(|| e.clone());
                        self.stop.store(true, Ordering::SeqCst);
                        return Err(e);
                    }
                    Verdict::Fail(r) => {
                        counters.failure(service);
                        return Err(HttpError::Permanent {
                            service: service.name(),
                            url: url.into(),
                            reason: format!("HTTP {}: {r}", resp.status),
                            status: Some(resp.status),
                        });
                    }
                },
                Err(TransportError::Retryable(r)) => (r, None),
                Err(TransportError::Permanent(r)) => {
                    counters.failure(service);
                    return Err(HttpError::Permanent {
                        service: service.name(),
                        url: url.into(),
                        reason: r,
                        status: None,
                    });
                }
            };
            if attempt >= policy.max_attempts {
                counters.failure(service);
                return Err(HttpError::Exhausted {
                    service: service.name(),
                    url: url.into(),
                    attempts: attempt,
                    reason,
                });
            }
            counters.retry(service);
            let delay = self.backoff(attempt, retry_after);
            self.sleep(delay);
        }
    }

    /// How long `service` stays closed after a spent window: the server's
    /// `Retry-After` in full; else the slot its status page names; else the
    /// configured window.
    fn window_delay(&self, service: Service, retry_after_s: Option<f64>) -> Duration {
        if let Some(s) = retry_after_s {
            return Duration::try_from_secs_f64(s).unwrap_or(LONGEST_WINDOW);
        }
        let window = self
            .options
            .windows
            .get(&service)
            .copied()
            .unwrap_or(DEFAULT_WINDOW);
        let Some(status_url) = self.options.slot_status.get(&service) else {
            return window;
        };
        // The status page is no query: it takes no slot, so it is asked
        // without the rate limit, once, and any failure means "not named".
        self.counters.request(service);
        let named = self
            .transport
            .send(Method::Get, status_url, &[], self.options.retry.timeout)
            .ok()
            .filter(|r| r.status == 200)
            .map(|r| mapit_osm::overpass::parse_status(&String::from_utf8_lossy(&r.body)));
        match named {
            Some(mapit_osm::overpass::SlotStatus::FreeNow) => self.options.retry.base_delay,
            // A second more than named: the server's clock and ours round
            // apart.
            Some(mapit_osm::overpass::SlotStatus::FreeIn(s)) => {
                Duration::from_secs(u64::from(s) + 1)
            }
            Some(mapit_osm::overpass::SlotStatus::Unknown) | None => window,
        }
    }

    /// Closes `service` for `d` from now (see [`Windows::close`]).
    fn close_window(&self, service: Service, d: Duration) {
        self.windows.close(service, d);
    }

    /// Sleeps the backoff of the `attempt`-th retry (seeded jitter; stops
    /// early when the run stops): for callers that ask again differently
    /// (smaller) rather than the same request.
    pub fn pause(&self, attempt: u32) {
        self.sleep(self.backoff(attempt, None));
    }

    /// The wait before the `attempt`-th retry (see [`Backoff::delay`]).
    fn backoff(&self, attempt: u32, retry_after_s: Option<f64>) -> Duration {
        self.backoff.delay(attempt, retry_after_s)
    }

    /// Sleeps `d`, or less when the run stops meanwhile.
    fn sleep(&self, d: Duration) {
        let end = Instant::now() + d;
        while !self.stop.load(Ordering::Relaxed) {
            let now = Instant::now();
            if now >= end {
                break;
            }
            std::thread::sleep((end - now).min(Duration::from_millis(100)));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jitter_is_seeded_and_bounded() {
        let stop = Arc::new(AtomicBool::new(false));
        let opts = ClientOptions {
            seed: 7,
            ..ClientOptions::default()
        };
        let a = Client::new(opts.clone(), stop.clone());
        let b = Client::new(opts, stop);
        for attempt in 1..8 {
            let (da, db) = (a.backoff(attempt, None), b.backoff(attempt, None));
            assert_eq!(da, db);
            let ceiling = (0.5 * 2f64.powi(attempt as i32 - 1)).min(60.0);
            assert!(da.as_secs_f64() >= ceiling / 2.0 && da.as_secs_f64() <= ceiling);
        }
        assert!(a.backoff(1, Some(3.0)) >= Duration::from_secs(3));
    }

    #[test]
    fn a_retry_after_is_honoured_in_full() {
        // Past the backoff cap (60 s), and past the configured window: the
        // server's word counts. An absurd one is bounded, not a panic.
        let stop = Arc::new(AtomicBool::new(false));
        let mut o = ClientOptions::default();
        o.windows.insert(Service::Graph, Duration::from_secs(5));
        let c = Client::new(o, stop);
        assert_eq!(
            c.window_delay(Service::Graph, Some(90.0)),
            Duration::from_secs(90)
        );
        assert_eq!(c.window_delay(Service::Graph, None), Duration::from_secs(5));
        assert_eq!(c.window_delay(Service::Cdn, None), DEFAULT_WINDOW);
        assert_eq!(c.window_delay(Service::Graph, Some(1e300)), LONGEST_WINDOW);
        c.close_window(Service::Graph, Duration::MAX);
        assert!(c.waited()[&Service::Graph] <= LONGEST_WINDOW);
    }
}
