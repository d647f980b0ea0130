//! What a response means for the request that got it: the [`Verdict`]
//! type and the classifiers of the services mapit talks to. The client
//! acts on a verdict; only these functions read status codes and bodies.

use super::transport::Response;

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
}
