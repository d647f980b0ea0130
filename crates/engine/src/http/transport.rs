//! One request on the wire, and nothing more: the ureq agent with mapit's
//! TLS settings, the body read whole under a size limit, and transport
//! failures sorted into "worth another try" and "will not get better".
//! Whether to try again is the client's decision, not this module's.

use std::sync::Arc;
use std::time::Duration;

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

/// Why a request got no response to classify.
pub(super) enum TransportError {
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

/// The agent every request of a client goes through.
pub(super) struct Transport {
    agent: ureq::Agent,
    max_body: u64,
}

impl Transport {
    /// An agent sending `user_agent`, giving up on a request after
    /// `timeout` unless told otherwise, and refusing bodies over
    /// `max_body` bytes.
    pub(super) fn new(user_agent: &str, timeout: Duration, max_body: u64) -> Transport {
        let agent = ureq::Agent::config_builder()
            .tls_config(tls_config())
            .http_status_as_error(false)
            .user_agent(user_agent)
            .timeout_global(Some(timeout))
            .build()
            .new_agent();
        Transport { agent, max_body }
    }

    /// Sends one request and reads its whole body.
    pub(super) fn send(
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
            .limit(self.max_body)
            .read_to_vec()
            .map_err(TransportError::from_ureq)?;
        Ok(Response {
            status,
            body,
            retry_after_s,
        })
    }
}
