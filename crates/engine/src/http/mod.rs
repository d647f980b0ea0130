//! A blocking HTTP client shaped by what the services tolerate: a
//! token-bucket rate limit per service, one global concurrency cap,
//! retries with exponential backoff and seeded jitter, a timeout per
//! request, and request counters per service.
//!
//! MIA sent Graph and CDN requests without any retry, retried tiles three
//! times without backoff (bad tokens included) and had no Nominatim
//! throttle. Here every answer goes through a [`Verdict`]: the caller's
//! classifier says whether a response is data, a retryable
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
//!
//! One module per job, each using only those listed after it: `client`
//! (the request loop: the verdict of each answer, waits, retries and the
//! fatal stop), `verdict` (the classifiers), `transport` (one request on
//! the wire, TLS and the body limit), `windows` (spent rate-limit windows
//! and the wall time they cost), `backoff` (seeded jitter), `options`
//! (settings, defaults and the `User-Agent`), `bucket` (the per-service
//! rate limit), `slots` (the global concurrency cap), `counters` (requests
//! per service), `error` ([`HttpError`]) and `redact` ([`Redactor`]).

mod backoff;
mod bucket;
mod client;
mod counters;
mod error;
mod options;
mod redact;
mod slots;
mod transport;
mod verdict;
mod windows;

pub use client::Client;
pub use counters::ServiceCounts;
pub use error::HttpError;
pub use mapit_config::Service;
pub use options::{ClientOptions, RetryPolicy, DEFAULT_WINDOW, USER_AGENT};
pub use redact::Redactor;
pub use transport::{tls_config, Method, Response};
pub use verdict::{classify_mapillary, classify_plain, snippet, Verdict};
