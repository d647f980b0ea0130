//! The faults a test can queue per service ([`crate::StandIn::inject`],
//! `POST /_control/fault`): the failures a client must survive, each
//! answered once in place of the real answer by the connection loop.

/// A fault to answer a request with instead of the real answer.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Fault {
    /// HTTP 429 with Mapillary's recorded transient error body
    /// (`"is_transient": true`, code 4).
    RateLimited,
    /// HTTP 500 with a plain-text body.
    ServerError,
    /// The right status and `Content-Length`, then only half the body and a
    /// closed connection.
    Truncated,
    /// The right answer after a delay (milliseconds).
    Slow(u64),
    /// The Graph API's "Query Timeout" (HTTP 400, code −2, subcode
    /// 3404014, `"is_transient": false`).
    QueryTimeout,
    /// HTTP 200 with an Overpass "Query timed out" runtime-error remark.
    RemarkTimeout,
    /// HTTP 200 with an Overpass "out of memory" runtime-error remark.
    RemarkOutOfMemory,
    /// HTTP 504 from a gateway in front of the service, without CORS
    /// headers (a browser sees a network error).
    GatewayTimeout,
}

impl Fault {
    /// Parses `429`, `500`, `504`, `truncate`, `slow:<ms>`,
    /// `query-timeout`, `remark-timeout`, `remark-oom`.
    pub fn parse(s: &str) -> Option<Fault> {
        match s {
            "429" => Some(Fault::RateLimited),
            "500" => Some(Fault::ServerError),
            "504" => Some(Fault::GatewayTimeout),
            "truncate" => Some(Fault::Truncated),
            "query-timeout" => Some(Fault::QueryTimeout),
            "remark-timeout" => Some(Fault::RemarkTimeout),
            "remark-oom" => Some(Fault::RemarkOutOfMemory),
            _ => s
                .strip_prefix("slow:")
                .and_then(|ms| ms.parse().ok())
                .map(Fault::Slow),
        }
    }
}
