//! A blocking HTTP client shaped by what the services tolerate: a
//! token-bucket rate limit per service, one global concurrency cap,
//! retries with exponential backoff and seeded jitter, a timeout per
//! request, and request counters per service.
//!
//! MIA sent Graph and CDN requests without any retry, retried tiles three
//! times without backoff (bad tokens included) and had no Nominatim throttle
//!. Here every answer goes through a [`Verdict`]:
//! the caller's classifier says whether a response is data, a retryable
//! failure (timeouts, 5xx, `"is_transient": true`, a truncated body, an
//! Overpass "timed out" remark), a spent rate-limit window (429, Mapillary's
//! code 4), a request the server cannot afford at that size (a Graph query
//! timeout, an Overpass "out of memory" remark: the caller asks for less),
//! or a permanent failure (bad token, missing image), and only the
//! retryable ones are tried again as they are.
//!
//! A spent window is a window, not a blip: the whole service pauses (every
//! worker) until it reopens — for the `Retry-After` the server sent, in
//! full; for the slot the service's status page names (Overpass's
//! `/api/status`); or for the window's documented length — and those waits
//! are not attempts. The wall time a service stayed closed is counted
//! ([`Client::waited`]) for the run's summary.
//!
//! The Mapillary token is never part of a URL: [`Client::get`] takes the
//! headers of a [`mapit_mapillary::request::Request`], whose
//! `Authorization: OAuth …` value is the only place the token travels, and
//! [`Redactor`] scrubs it from any text the engine writes or prints.

use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};

pub use mapit_config::Service;

/// What the caller makes of one response.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Verdict {
    /// The response is usable.
    Accept,
    /// Try again after a backoff; the text says why.
    Retry(String),
    /// The service's rate-limit window is spent (HTTP 429, Mapillary's code
    /// 4): pause the service until it reopens, then ask again. Not an
    /// attempt.
    Wait(String),
    /// The server cannot answer a request this large (a Graph search that
    /// timed out, an Overpass query that ran out of memory): repeating it
    /// would fail the same way, so the caller is told to ask for less.
    Shrink(String),
    /// Give up; the text says why.
    Fail(String),
    /// Give up, and nothing else will work either (a rejected token).
    Fatal(String),
}

/// Why a request produced no usable response.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum HttpError {
    /// Retrying cannot help (bad token, missing object, bad request).
    #[error("{service} {url}: {reason}")]
    Permanent {
        /// Service name.
        service: &'static str,
        /// The URL (never holds the token).
        url: String,
        /// The classifier's or transport's reason.
        reason: String,
        /// HTTP status, when there was one.
        status: Option<u16>,
    },
    /// Every attempt failed with a retryable error.
    #[error("{service} {url}: gave up after {attempts} attempts: {reason}")]
    Exhausted {
        /// Service name.
        service: &'static str,
        /// The URL.
        url: String,
        /// Attempts made.
        attempts: u32,
        /// The last reason.
        reason: String,
    },
    /// The service refused the credentials: stop the whole run.
    #[error("{service} {url}: {reason}")]
    Fatal {
        /// Service name.
        service: &'static str,
        /// The URL.
        url: String,
        /// Why.
        reason: String,
    },
    /// The server could not afford the request at this size: ask for less
    /// (a smaller box). A later run may succeed, so it counts as transient.
    #[error("{service} {url}: too large for the server: {reason}")]
    TooLarge {
        /// Service name.
        service: &'static str,
        /// The URL.
        url: String,
        /// The classifier's reason.
        reason: String,
    },
    /// The run is stopping (an abort was requested).
    #[error("stopped before {url} could be requested")]
    Stopped {
        /// The URL that was not requested.
        url: String,
    },
}

impl HttpError {
    /// The same error naming `url` instead: for requests whose URL to send
    /// carries the token (coverage tiles with `?access_token=`), so that
    /// only the token-free URL reaches a message.
    pub fn with_url(mut self, safe: &str) -> HttpError {
        match &mut self {
            HttpError::Permanent { url, .. }
            | HttpError::Exhausted { url, .. }
            | HttpError::Fatal { url, .. }
            | HttpError::TooLarge { url, .. }
            | HttpError::Stopped { url } => *url = safe.to_string(),
        }
        self
    }

    /// The HTTP status of a permanent failure, when there was one.
    pub fn status(&self) -> Option<u16> {
        match self {
            HttpError::Permanent { status, .. } => *status,
            _ => None,
        }
    }

    /// Whether a later run may succeed where this one failed (the failure
    /// was transient, or the run was stopped).
    pub fn is_transient(&self) -> bool {
        !matches!(self, HttpError::Permanent { .. } | HttpError::Fatal { .. })
    }
}

/// A response with its body read completely.
#[derive(Debug, Clone)]
pub struct Response {
    /// HTTP status.
    pub status: u16,
    /// The whole body (decompressed).
    pub body: Vec<u8>,
    /// `Retry-After` in seconds, when the server sent one.
    pub retry_after_s: Option<f64>,
}

/// Retry and timing settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RetryPolicy {
    /// Attempts in all, the first included.
    pub max_attempts: u32,
    /// Backoff before the second attempt; doubles each time.
    pub base_delay: Duration,
    /// Backoff cap.
    pub max_delay: Duration,
    /// Timeout of one whole request (connect to last body byte).
    pub timeout: Duration,
}

impl Default for RetryPolicy {
    fn default() -> Self {
        RetryPolicy {
            max_attempts: 6,
            base_delay: Duration::from_millis(500),
            max_delay: Duration::from_secs(60),
            timeout: Duration::from_secs(120),
        }
    }
}

/// A token bucket: `rate` requests per second, bursts of `burst`.
struct Bucket {
    rate: f64,
    burst: f64,
    state: Mutex<(f64, Instant)>,
}

impl Bucket {
    fn new(rate: f64, burst: f64) -> Bucket {
        let burst = burst.max(1.0);
        Bucket {
            rate,
            burst,
            state: Mutex::new((burst, Instant::now())),
        }
    }

    /// Blocks until a token is available, then takes it.
    fn acquire(&self, stop: &AtomicBool) -> bool {
        if !(self.rate.is_finite() && self.rate > 0.0) {
            return true; // unlimited
        }
        loop {
            if stop.load(Ordering::Relaxed) {
                return false;
            }
            let wait = {
                let mut s = self.state.lock().unwrap_or_else(|p| p.into_inner());
                let now = Instant::now();
                let refill = now.duration_since(s.1).as_secs_f64() * self.rate;
                s.0 = (s.0 + refill).min(self.burst);
                s.1 = now;
                if s.0 >= 1.0 {
                    s.0 -= 1.0;
                    return true;
                }
                (1.0 - s.0) / self.rate
            };
            std::thread::sleep(Duration::from_secs_f64(wait.min(0.25)));
        }
    }
}

/// A counting semaphore (the global cap on requests in flight).
struct Semaphore {
    free: Mutex<usize>,
    cv: Condvar,
}

impl Semaphore {
    fn acquire(&self) -> SemaphoreGuard<'_> {
        let mut n = self.free.lock().unwrap_or_else(|p| p.into_inner());
        while *n == 0 {
            n = self.cv.wait(n).unwrap_or_else(|p| p.into_inner());
        }
        *n -= 1;
        SemaphoreGuard(self)
    }
}

struct SemaphoreGuard<'a>(&'a Semaphore);

impl Drop for SemaphoreGuard<'_> {
    fn drop(&mut self) {
        *self.0.free.lock().unwrap_or_else(|p| p.into_inner()) += 1;
        self.0.cv.notify_one();
    }
}

/// SplitMix64: a tiny seeded generator for backoff jitter, so two runs with
/// the same seed wait the same amounts (no dependency for ten lines).
struct SplitMix(u64);

impl SplitMix {
    fn next_f64(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Scrubs secrets from text before it is printed or written.
#[derive(Clone, Default)]
pub struct Redactor {
    secrets: Vec<String>,
}

impl Redactor {
    /// A redactor for these secrets (empty ones are ignored), as written
    /// and as percent-encoded in a URL query.
    pub fn new(secrets: impl IntoIterator<Item = String>) -> Redactor {
        let mut all: Vec<String> = Vec::new();
        for s in secrets.into_iter().filter(|s| s.len() >= 4) {
            let encoded = mapit_core::url::encode_query_value(&s);
            if encoded != s {
                all.push(encoded);
            }
            all.push(s);
        }
        Redactor { secrets: all }
    }

    /// `text` with every secret replaced by `…redacted`.
    pub fn apply(&self, text: &str) -> String {
        let mut out = text.to_owned();
        for s in &self.secrets {
            if out.contains(s.as_str()) {
                out = out.replace(s.as_str(), "…redacted");
            }
        }
        out
    }
}

impl std::fmt::Debug for Redactor {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Redactor({} secrets)", self.secrets.len())
    }
}

/// The `User-Agent` mapit sends: the project and a working contact (the
/// repository, as Cargo.toml and README name it), which Overpass (406
/// without one) and Nominatim's usage policy ask for.
pub const USER_AGENT: &str = concat!(
    "mapit/",
    env!("CARGO_PKG_VERSION"),
    " (+",
    env!("CARGO_PKG_REPOSITORY"),
    ")"
);

/// Client settings.
#[derive(Debug, Clone)]
pub struct ClientOptions {
    /// `User-Agent` of every request (Nominatim's policy requires one that
    /// identifies the application).
    pub user_agent: String,
    /// Requests in flight at once, all services together.
    pub concurrency: usize,
    /// Requests per second per service (missing: unlimited).
    pub rates: BTreeMap<Service, f64>,
    /// Retries and timeout.
    pub retry: RetryPolicy,
    /// Seed of the jitter.
    pub seed: u64,
    /// Largest body accepted, bytes.
    pub max_body: u64,
    /// Per service: how long a spent rate-limit window stays closed when
    /// the server names no time of its own (missing: [`DEFAULT_WINDOW`]).
    pub windows: BTreeMap<Service, Duration>,
    /// Per service: a page that names when the next slot opens, asked
    /// after a 429 (Overpass's `/api/status`).
    pub slot_status: BTreeMap<Service, String>,
    /// Per service: the timeout of one request when it differs from
    /// `retry.timeout` (Overpass: longer than the query's own
    /// `[timeout:…]` plus the download).
    pub timeouts: BTreeMap<Service, Duration>,
    /// Windows one request may wait for before it counts as exhausted.
    pub max_waits: u32,
}

impl ClientOptions {
    /// The client of a run of `config`'s job, as one of `share` parts
    /// (each of N shards takes 1/N of the job's rates).
    pub fn for_job(config: &mapit_config::Config, share: f64) -> ClientOptions {
        let l = &config.limits;
        let overpass = config.services.overpass.trim_end_matches('/');
        let timeout = Duration::from_secs_f64(l.timeout_s);
        let overpass_timeout = Duration::from_secs_f64(l.overpass_timeout_s);
        ClientOptions {
            user_agent: config
                .user_agent
                .clone()
                .unwrap_or_else(|| USER_AGENT.to_owned()),
            concurrency: l.concurrency,
            rates: l.rates.iter().map(|(s, r)| (*s, r / share)).collect(),
            retry: RetryPolicy {
                max_attempts: l.max_attempts,
                base_delay: Duration::from_millis(l.backoff_base_ms),
                max_delay: Duration::from_millis(l.backoff_max_ms),
                timeout,
            },
            seed: l.seed,
            max_body: 1 << 30,
            windows: l
                .windows_s
                .iter()
                .map(|(s, w)| {
                    let w = Duration::try_from_secs_f64(*w).unwrap_or(LONGEST_WINDOW);
                    (*s, w.min(LONGEST_WINDOW))
                })
                .collect(),
            slot_status: [(Service::Overpass, format!("{overpass}/status"))].into(),
            timeouts: [(Service::Overpass, overpass_timeout)].into(),
            max_waits: l.max_waits,
        }
    }
}

/// How long a spent window stays closed when neither the server nor the
/// configuration says: Mapillary's limits are per minute.
pub const DEFAULT_WINDOW: Duration = Duration::from_secs(60);

/// The longest a window is kept closed, whatever a server or the
/// configuration says: no service names more than a day, and an absurd
/// `Retry-After` must not overflow the clock arithmetic.
const LONGEST_WINDOW: Duration = Duration::from_secs(7 * 86_400);

impl Default for ClientOptions {
    fn default() -> Self {
        ClientOptions {
            user_agent: USER_AGENT.to_owned(),
            concurrency: 8,
            rates: BTreeMap::new(),
            retry: RetryPolicy::default(),
            seed: 0,
            max_body: 1 << 30,
            windows: BTreeMap::new(),
            slot_status: BTreeMap::new(),
            timeouts: BTreeMap::new(),
            max_waits: 30,
        }
    }
}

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

/// The engine's HTTP client; share it by reference across worker threads.
pub struct Client {
    agent: ureq::Agent,
    buckets: Vec<Bucket>,
    counters: Vec<Counters>,
    slots: Semaphore,
    rng: Mutex<SplitMix>,
    options: ClientOptions,
    stop: Arc<AtomicBool>,
    fatal: Mutex<Option<HttpError>>,
    /// Per service: until when its rate-limit window is closed.
    closed_until: Vec<Mutex<Option<Instant>>>,
    /// Per service: wall time it was closed, ms.
    waited_ms: Vec<AtomicU64>,
}

/// A request method and body.
#[derive(Debug, Clone, Copy)]
pub enum Method<'a> {
    /// `GET`.
    Get,
    /// `POST` of a form-encoded body.
    PostForm(&'a [u8]),
}

/// The TLS settings of every mapit HTTP client (the engine's, and the
/// CLI's weights download): rustls with ring, not aws-lc-rs (which needs
/// cmake to build). rustls marks ring's provider deprecated only for
/// lacking post-quantum key exchange, which none of these services require.
pub fn tls_config() -> ureq::tls::TlsConfig {
    #[allow(deprecated)]
    let crypto = Arc::new(rustls::crypto::ring::default_provider());
    ureq::tls::TlsConfig::builder()
        .provider(ureq::tls::TlsProvider::Rustls)
        .unversioned_rustls_crypto_provider(crypto)
        .build()
}

impl Client {
    /// A client with `options`; `stop` makes waiting requests give up.
    pub fn new(options: ClientOptions, stop: Arc<AtomicBool>) -> Client {
        let agent = ureq::Agent::config_builder()
            .tls_config(tls_config())
            .http_status_as_error(false)
            .user_agent(options.user_agent.as_str())
            .timeout_global(Some(options.retry.timeout))
            .build()
            .new_agent();
        let buckets = Service::ALL
            .iter()
            .map(|s| match options.rates.get(s) {
                Some(&r) => Bucket::new(r, r.max(1.0)),
                None => Bucket::new(f64::INFINITY, 1.0),
            })
            .collect();
        Client {
            agent,
            buckets,
            counters: Service::ALL.iter().map(|_| Counters::default()).collect(),
            slots: Semaphore {
                free: Mutex::new(options.concurrency.max(1)),
                cv: Condvar::new(),
            },
            rng: Mutex::new(SplitMix(options.seed)),
            options,
            stop,
            fatal: Mutex::new(None),
            closed_until: Service::ALL.iter().map(|_| Mutex::new(None)).collect(),
            waited_ms: Service::ALL.iter().map(|_| AtomicU64::new(0)).collect(),
        }
    }

    /// Wall time each service's rate-limit window was closed so far (only
    /// services that were).
    pub fn waited(&self) -> BTreeMap<Service, Duration> {
        Service::ALL
            .iter()
            .filter_map(|&s| {
                let ms = self.waited_ms[s.index()].load(Ordering::Relaxed);
                (ms > 0).then(|| (s, Duration::from_millis(ms)))
            })
            .collect()
    }

    /// The first fatal error (a rejected token), which stopped the run.
    pub fn fatal(&self) -> Option<HttpError> {
        self.fatal.lock().unwrap_or_else(|p| p.into_inner()).clone()
    }

    /// Requests so far, per service.
    pub fn counts(&self) -> BTreeMap<Service, ServiceCounts> {
        Service::ALL
            .iter()
            .map(|&s| {
                let c = &self.counters[s.index()];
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

    /// Total requests sent, all services.
    pub fn total_requests(&self) -> u64 {
        self.counters
            .iter()
            .map(|c| c.requests.load(Ordering::Relaxed))
            .sum()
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
        let counters = &self.counters[service.index()];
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
            if !self.wait_for_window(service) || !self.buckets[service.index()].acquire(&self.stop)
            {
                return Err(HttpError::Stopped { url: url.into() });
            }
            let outcome = {
                let _slot = self.slots.acquire();
                counters.requests.fetch_add(1, Ordering::Relaxed);
                self.send(method, url, headers, timeout)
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
                            counters.failures.fetch_add(1, Ordering::Relaxed);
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
                        counters.retries.fetch_add(1, Ordering::Relaxed);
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
                        counters.failures.fetch_add(1, Ordering::Relaxed);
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
                        counters.failures.fetch_add(1, Ordering::Relaxed);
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
                    counters.failures.fetch_add(1, Ordering::Relaxed);
                    return Err(HttpError::Permanent {
                        service: service.name(),
                        url: url.into(),
                        reason: r,
                        status: None,
                    });
                }
            };
            if attempt >= policy.max_attempts {
                counters.failures.fetch_add(1, Ordering::Relaxed);
                return Err(HttpError::Exhausted {
                    service: service.name(),
                    url: url.into(),
                    attempts: attempt,
                    reason,
                });
            }
            counters.retries.fetch_add(1, Ordering::Relaxed);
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
        self.counters[service.index()]
            .requests
            .fetch_add(1, Ordering::Relaxed);
        let named = self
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

    /// Closes `service` for `d` from now (never shortening a closure
    /// already set), counting the wall time added.
    fn close_window(&self, service: Service, d: Duration) {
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
    fn wait_for_window(&self, service: Service) -> bool {
        loop {
            if self.stop.load(Ordering::Relaxed) {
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

    /// Sleeps the backoff of the `attempt`-th retry (seeded jitter; stops
    /// early when the run stops): for callers that ask again differently
    /// (smaller) rather than the same request.
    pub fn pause(&self, attempt: u32) {
        self.sleep(self.backoff(attempt, None));
    }

    /// Full jitter on an exponential ceiling, at least the server's
    /// `Retry-After` (capped by `max_delay`).
    fn backoff(&self, attempt: u32, retry_after_s: Option<f64>) -> Duration {
        let p = self.options.retry;
        let ceiling = p
            .base_delay
            .as_secs_f64()
            .mul_add(2f64.powi(attempt.saturating_sub(1).min(30) as i32), 0.0)
            .min(p.max_delay.as_secs_f64());
        let u = self
            .rng
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .next_f64();
        // Half fixed, half random: never hammer at once, never all in step.
        let d = ceiling * (0.5 + 0.5 * u);
        let d = d.max(retry_after_s.unwrap_or(0.0).min(p.max_delay.as_secs_f64()));
        Duration::from_secs_f64(d)
    }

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

    fn send(
        &self,
        method: Method<'_>,
        url: &str,
        headers: &[(String, String)],
        timeout: Duration,
    ) -> Result<Response, TransportError> {
        let result = match method {
            Method::Get => {
                let mut r = self
                    .agent
                    .get(url)
                    .config()
                    .timeout_global(Some(timeout))
                    .build();
                for (k, v) in headers {
                    r = r.header(k.as_str(), v.as_str());
                }
                r.call()
            }
            Method::PostForm(body) => {
                let mut r = self
                    .agent
                    .post(url)
                    .config()
                    .timeout_global(Some(timeout))
                    .build()
                    .header("Content-Type", "application/x-www-form-urlencoded");
                for (k, v) in headers {
                    r = r.header(k.as_str(), v.as_str());
                }
                r.send(body)
            }
        };
        let resp = result.map_err(TransportError::from_ureq)?;
        let status = resp.status().as_u16();
        let retry_after_s = resp
            .headers()
            .get("retry-after")
            .and_then(|v| v.to_str().ok())
            .and_then(|v| v.trim().parse::<f64>().ok())
            .filter(|v| v.is_finite() && *v >= 0.0);
        let body = resp
            .into_body()
            .with_config()
            .limit(self.options.max_body)
            .read_to_vec()
            .map_err(TransportError::from_ureq)?;
        Ok(Response {
            status,
            body,
            retry_after_s,
        })
    }
}

enum TransportError {
    Retryable(String),
    Permanent(String),
}

impl TransportError {
    fn from_ureq(e: ureq::Error) -> TransportError {
        use ureq::Error as E;
        match e {
            // A bad URL or an oversized body will not get better.
            E::BadUri(_) | E::BodyExceedsLimit(_) | E::InvalidProxyUrl | E::TooManyRedirects => {
                TransportError::Permanent(e.to_string())
            }
            // Timeouts, resets, truncated bodies, DNS hiccups, TLS
            // handshakes cut short: all worth another try.
            other => TransportError::Retryable(other.to_string()),
        }
    }
}

/// The classifier for services that speak plain HTTP (Nominatim, Overpass,
/// the CDN): 2xx is data, 429 is a spent window, 408/425/5xx are retried,
/// other statuses fail.
pub fn classify_plain(r: &Response) -> Verdict {
    match r.status {
        200..=299 => Verdict::Accept,
        429 => Verdict::Wait(snippet(&r.body)),
        408 | 425 | 500..=599 => Verdict::Retry(snippet(&r.body)),
        _ => Verdict::Fail(snippet(&r.body)),
    }
}

/// The classifier for Mapillary (tiles and Graph): errors are read with
/// [`mapit_mapillary::graph::classify_error`], so code 4 and 429 wait for
/// the window, `"is_transient": true`, query timeouts and 5xx are retried,
/// and a bad token or a missing image is not. (A search that may ask for
/// less turns query timeouts into [`Verdict::Shrink`] itself.)
pub fn classify_mapillary(r: &Response) -> Verdict {
    let error_object = r.body.first() == Some(&b'{')
        && serde_json::from_slice::<serde_json::Value>(&r.body)
            .ok()
            .and_then(|v| v.get("error").map(|e| e.is_object()))
            .unwrap_or(false);
    if (200..300).contains(&r.status) && !error_object {
        return Verdict::Accept;
    }
    let e = mapit_mapillary::graph::classify_error(r.status, &r.body);
    if e.kind == mapit_mapillary::graph::ErrorKind::InvalidToken {
        Verdict::Fatal(e.to_string())
    } else if e.kind == mapit_mapillary::graph::ErrorKind::RateLimited {
        Verdict::Wait(e.to_string())
    } else if e.is_retryable() {
        Verdict::Retry(e.to_string())
    } else {
        Verdict::Fail(e.to_string())
    }
}

/// The first 200 characters of a body, for messages.
pub fn snippet(body: &[u8]) -> String {
    let t = String::from_utf8_lossy(body);
    let t = t.trim();
    if t.is_empty() {
        "empty body".into()
    } else {
        t.chars().take(200).collect()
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
    fn classifiers() {
        let r = |status, body: &str| Response {
            status,
            body: body.as_bytes().to_vec(),
            retry_after_s: None,
        };
        assert_eq!(classify_plain(&r(200, "x")), Verdict::Accept);
        assert!(matches!(classify_plain(&r(503, "")), Verdict::Retry(_)));
        assert!(matches!(classify_plain(&r(404, "")), Verdict::Fail(_)));
        let transient = r#"{"error":{"message":"Application request limit reached","type":"MLYApiException","is_transient":true,"code":4}}"#;
        assert!(matches!(
            classify_mapillary(&r(429, transient)),
            Verdict::Wait(_)
        ));
        assert!(matches!(classify_plain(&r(429, "")), Verdict::Wait(_)));
        let timeout = r#"{"error":{"message":"Query Timeout","type":"MLYApiException","code":-2,"error_subcode":3404014,"is_transient":false}}"#;
        assert!(matches!(
            classify_mapillary(&r(400, timeout)),
            Verdict::Retry(_)
        ));
        let token = r#"{"error":{"message":"Invalid OAuth access token","type":"OAuthException","code":190}}"#;
        assert!(matches!(
            classify_mapillary(&r(401, token)),
            Verdict::Fatal(_)
        ));
        assert!(matches!(
            classify_mapillary(&r(200, r#"{"error":{"message":"x","code":100}}"#)),
            Verdict::Fail(_)
        ));
        assert_eq!(
            classify_mapillary(&r(200, r#"{"data":[]}"#)),
            Verdict::Accept
        );
    }

    #[test]
    fn the_user_agent_names_the_project_and_its_contact() {
        // Overpass answers 406 and Nominatim 403 to anonymous clients; the
        // contact must be the one README publishes, not a placeholder.
        let readme = std::fs::read_to_string(
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../README.md"),
        )
        .unwrap();
        let repo = env!("CARGO_PKG_REPOSITORY");
        assert!(repo.starts_with("https://"), "{repo}");
        assert!(readme.contains(repo), "README does not name {repo}");
        assert!(USER_AGENT.starts_with("mapit/"), "{USER_AGENT}");
        assert!(USER_AGENT.contains(repo), "{USER_AGENT}");
        assert_eq!(ClientOptions::default().user_agent, USER_AGENT);
    }

    #[test]
    fn overpass_gets_a_deadline_past_its_own_timeout() {
        let c = mapit_config::Config::new(vec![]);
        let o = ClientOptions::for_job(&c, 1.0);
        let t = o.timeouts[&Service::Overpass];
        assert!(t > Duration::from_secs(mapit_osm::overpass::QUERY_TIMEOUT_S.into()));
        assert!(o.slot_status[&Service::Overpass].ends_with("/api/status"));
        assert_eq!(o.windows[&Service::Overpass], Duration::from_secs(30));
        assert_eq!(o.windows[&Service::Graph], Duration::from_secs(60));
        // A shard of four takes a quarter of the job's rates.
        let shard = ClientOptions::for_job(&c, 4.0);
        assert_eq!(shard.rates[&Service::Graph] * 4.0, o.rates[&Service::Graph]);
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

    #[test]
    fn redactor() {
        let r = Redactor::new(["MLY|123|secret".to_string(), String::new()]);
        assert_eq!(r.apply("token MLY|123|secret here"), "token …redacted here");
        assert_eq!(
            r.apply("GET /t?access_token=MLY%7C123%7Csecret failed"),
            "GET /t?access_token=…redacted failed"
        );
    }
}
