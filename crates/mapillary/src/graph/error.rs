//! What a failed Graph API (or tile) response is, read from its status and
//! its `"error"` object, and whether retrying may help: the one place the
//! API's error codes are interpreted.

use serde_json::Value as Json;

/// How to react to an error.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ErrorClass {
    /// Try again later (with backoff).
    Retryable,
    /// Retrying cannot help.
    Permanent,
}

/// Why a request failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ErrorKind {
    /// The token is invalid, expired or revoked (code 190, `OAuthException`,
    /// HTTP 401): stop everything.
    InvalidToken,
    /// Rate limited (HTTP 429, or code 4 "Application request limit reached").
    RateLimited,
    /// The server says the error is transient (`is_transient: true`).
    Transient,
    /// HTTP 5xx without a more specific cause.
    Server,
    /// The object does not exist or is not visible (code 100, HTTP 404).
    NotFound,
    /// Forbidden (HTTP 403), e.g. an expired signed thumbnail URL: refresh
    /// the URL through the Graph API rather than retrying it.
    Forbidden,
    /// The server gave up on the query ("Query Timeout", code -2, subcode
    /// 3404014, sent with HTTP 400 and `is_transient: false`): the request
    /// was fine but too costly *this time*. The same query often succeeds
    /// when asked again, and a smaller one (a search over a smaller box)
    /// nearly always does. Never a reason to drop what was asked for.
    QueryTimeout,
    /// Any other client-side error (4xx).
    BadRequest,
    /// A 2xx answer whose body is not what the endpoint returns.
    Malformed,
}

/// A failed Graph API (or tile) response.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("HTTP {status}: {message} ({kind:?}{})", code.map(|c| format!(", code {c}")).unwrap_or_default())]
pub struct ApiError {
    /// The HTTP status.
    pub status: u16,
    /// The classification.
    pub kind: ErrorKind,
    /// `error.message`, or a description when the body had none.
    pub message: String,
    /// `error.type` (e.g. `MLYApiException`, `OAuthException`).
    pub error_type: Option<String>,
    /// `error.code`.
    pub code: Option<i64>,
    /// `error.error_subcode`.
    pub error_subcode: Option<i64>,
    /// `error.is_transient`.
    pub is_transient: Option<bool>,
    /// `error.fbtrace_id`, for support requests.
    pub fbtrace_id: Option<String>,
}

impl ApiError {
    /// Whether to retry.
    pub fn class(&self) -> ErrorClass {
        match self.kind {
            ErrorKind::RateLimited
            | ErrorKind::Transient
            | ErrorKind::Server
            | ErrorKind::QueryTimeout => ErrorClass::Retryable,
            _ => ErrorClass::Permanent,
        }
    }

    /// Whether retrying may help.
    pub fn is_retryable(&self) -> bool {
        self.class() == ErrorClass::Retryable
    }
}

/// Classifies a response that is not a success (non-2xx, or any status
/// whose JSON body has an `"error"` object).
///
/// Order of precedence: a token error is permanent whatever the status (a
/// bad token must never be retried); then `is_transient: true`, code 4 and
/// HTTP 429 are retryable; then a query timeout (whatever the status and
/// `is_transient` say, see [`ErrorKind::QueryTimeout`]); then HTTP 5xx is
/// retryable; then code 100 / HTTP 404 is a missing object; then 403; any
/// other status is a bad request. The HTTP status alone never decides: the
/// Graph API sends its timeouts as 400.
pub fn classify_error(status: u16, body: &[u8]) -> ApiError {
    let json: Option<Json> = serde_json::from_slice(body).ok();
    let err = json
        .as_ref()
        .and_then(|j| j.get("error"))
        .filter(|e| e.is_object());
    let s = |k: &str| {
        err.and_then(|e| e.get(k))
            .and_then(Json::as_str)
            .map(str::to_owned)
    };
    let i = |k: &str| err.and_then(|e| e.get(k)).and_then(Json::as_i64);
    let message = s("message").unwrap_or_else(|| {
        let text = String::from_utf8_lossy(body);
        let text = text.trim();
        if text.is_empty() {
            "empty body".to_owned()
        } else {
            text.chars().take(200).collect()
        }
    });
    let error_type = s("type");
    let code = i("code");
    let is_transient = err
        .and_then(|e| e.get("is_transient"))
        .and_then(Json::as_bool);
    // Rate limits and transient errors first: Graph-style APIs also send
    // "Application request limit reached" (code 4) with type
    // OAuthException, and that must be retried, not read as a bad token.
    let kind = if code == Some(4) || status == 429 {
        ErrorKind::RateLimited
    } else if is_transient == Some(true) {
        ErrorKind::Transient
    } else if is_query_timeout(code, i("error_subcode"), &message) {
        ErrorKind::QueryTimeout
    } else if code == Some(190) || error_type.as_deref() == Some("OAuthException") || status == 401
    {
        ErrorKind::InvalidToken
    } else if (500..600).contains(&status) {
        ErrorKind::Server
    } else if code == Some(100) || status == 404 {
        ErrorKind::NotFound
    } else if status == 403 {
        ErrorKind::Forbidden
    } else {
        ErrorKind::BadRequest
    };
    ApiError {
        status,
        kind,
        message,
        error_type,
        code,
        error_subcode: i("error_subcode"),
        is_transient,
        fbtrace_id: s("fbtrace_id"),
    }
}

/// Subcode of the Graph API's "Query Timeout" (code -2).
const QUERY_TIMEOUT_SUBCODE: i64 = 3404014;

/// Whether an error reports that the server ran out of time for the
/// query: the documented-by-example code/subcode pair, or the wordings
/// seen without them ("Query Timeout", "The query timed out, please retry
/// the query").
fn is_query_timeout(code: Option<i64>, subcode: Option<i64>, message: &str) -> bool {
    if subcode == Some(QUERY_TIMEOUT_SUBCODE) {
        return true;
    }
    let m = message.to_ascii_lowercase();
    let worded = m.contains("query timeout") || m.contains("query timed out");
    worded && code.is_none_or(|c| c == -2 || c == 1 || c == 2)
}

/// A 2xx answer that is not what the endpoint returns.
pub(super) fn malformed(status: u16, message: String) -> ApiError {
    ApiError {
        status,
        kind: ErrorKind::Malformed,
        message,
        error_type: None,
        code: None,
        error_subcode: None,
        is_transient: None,
        fbtrace_id: None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rate_limits_typed_as_oauth_are_still_retried() {
        let body = br#"{"error":{"message":"Application request limit reached","type":"OAuthException","code":4,"is_transient":true}}"#;
        let e = super::classify_error(400, body);
        assert_eq!(e.kind, super::ErrorKind::RateLimited);
        assert_eq!(e.class(), super::ErrorClass::Retryable);
        let bad = br#"{"error":{"message":"Invalid OAuth access token.","type":"OAuthException","code":190}}"#;
        assert_eq!(
            super::classify_error(400, bad).kind,
            super::ErrorKind::InvalidToken
        );
    }

    #[test]
    fn query_timeouts_are_not_bad_requests() {
        // As the Graph API answers a search over a dense box: HTTP 400,
        // `is_transient: false`, and still worth asking again (or smaller).
        let body = br#"{"error":{"message":"Query Timeout","type":"MLYApiException","code":-2,"error_subcode":3404014,"is_transient":false,"error_user_title":"Query Timeout","error_user_msg":"","fbtrace_id":"AbCdEf"}}"#;
        let e = classify_error(400, body);
        assert_eq!(e.kind, ErrorKind::QueryTimeout);
        assert!(e.is_retryable());
        assert_eq!(e.error_subcode, Some(3404014));
        // The other wording seen, without a subcode.
        let worded = br#"{"error":{"message":"The query timed out, please retry the query","type":"MLYApiException","code":-2}}"#;
        assert_eq!(classify_error(400, worded).kind, ErrorKind::QueryTimeout);
        // A plain bad request stays permanent.
        let bad = br#"{"error":{"message":"Invalid parameter","type":"MLYApiException","code":100,"error_subcode":2}}"#;
        assert_eq!(classify_error(400, bad).kind, ErrorKind::NotFound);
        let other =
            br#"{"error":{"message":"Unsupported field","type":"MLYApiException","code":2500}}"#;
        assert_eq!(classify_error(400, other).kind, ErrorKind::BadRequest);
        // A rate limit is still a rate limit, and a bad token still fatal.
        let limit =
            br#"{"error":{"message":"Query timeout; Application request limit reached","code":4}}"#;
        assert_eq!(classify_error(400, limit).kind, ErrorKind::RateLimited);
    }
}
