//! Why a request produced no usable response, in the terms the stages act
//! on: give up on this item, ask for less, or stop the whole run.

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
