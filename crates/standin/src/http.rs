//! Just enough HTTP/1.1 for a test server: requests with keep-alive,
//! query strings, `Content-Length` bodies, and the bytes of responses. The
//! wire format only; what to answer is `routes`, and the connection loop
//! that applies faults is `server`.

use std::io::{BufRead, Read, Write};

/// A parsed request.
pub(crate) struct Request {
    pub method: String,
    pub path: String,
    pub query: Vec<(String, String)>,
    pub headers: Vec<(String, String)>,
    pub body: Vec<u8>,
}

impl Request {
    pub fn param(&self, key: &str) -> Option<&str> {
        self.query
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.as_str())
    }
    pub fn header(&self, key: &str) -> Option<&str> {
        self.headers
            .iter()
            .find(|(k, _)| k.eq_ignore_ascii_case(key))
            .map(|(_, v)| v.as_str())
    }
}

/// A response before faults.
pub(crate) struct Response {
    pub status: u16,
    pub content_type: &'static str,
    pub body: Vec<u8>,
    /// Headers beyond the type, length and CORS (`Content-Range`, …).
    pub headers: Vec<(&'static str, String)>,
    /// The `Content-Length` of an answer to HEAD (the body is empty, the
    /// length that of the GET's); `None`: the body's.
    pub head_length: Option<u64>,
    /// Whether the CORS headers are sent: every service sends them, but a
    /// proxy's error page or a CDN's refused preflight does not (a browser
    /// then sees only a failed fetch).
    pub cors: bool,
}

impl Response {
    pub fn new(status: u16, content_type: &'static str, body: Vec<u8>) -> Response {
        Response {
            status,
            content_type,
            body,
            headers: Vec::new(),
            head_length: None,
            cors: true,
        }
    }

    /// The same answer without CORS headers.
    pub fn without_cors(mut self) -> Response {
        self.cors = false;
        self
    }
    pub fn json(status: u16, body: impl Into<Vec<u8>>) -> Response {
        Response::new(status, "application/json", body.into())
    }
    pub fn text(status: u16, body: &str) -> Response {
        Response::new(
            status,
            "text/plain; charset=utf-8",
            body.as_bytes().to_vec(),
        )
    }
}

fn reason(status: u16) -> &'static str {
    match status {
        200 => "OK",
        206 => "Partial Content",
        302 => "Found",
        400 => "Bad Request",
        401 => "Unauthorized",
        403 => "Forbidden",
        404 => "Not Found",
        416 => "Range Not Satisfiable",
        429 => "Too Many Requests",
        406 => "Not Acceptable",
        500 => "Internal Server Error",
        504 => "Gateway Time-out",
        _ => "Status",
    }
}

/// Percent-decoding with `+` as space, as in form-encoded query strings.
pub(crate) fn url_decode(s: &str) -> String {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        match b[i] {
            b'+' => out.push(b' '),
            b'%' if i + 2 < b.len() => {
                match u8::from_str_radix(std::str::from_utf8(&b[i + 1..i + 3]).unwrap_or("zz"), 16)
                {
                    Ok(v) => {
                        out.push(v);
                        i += 2;
                    }
                    Err(_) => out.push(b'%'),
                }
            }
            c => out.push(c),
        }
        i += 1;
    }
    String::from_utf8_lossy(&out).into_owned()
}

pub(crate) fn parse_query(q: &str) -> Vec<(String, String)> {
    q.split('&')
        .filter(|p| !p.is_empty())
        .map(|p| {
            let (k, v) = p.split_once('=').unwrap_or((p, ""));
            (url_decode(k), url_decode(v))
        })
        .collect()
}

/// Reads the next request; `None` at the end of the stream or on a request
/// that is not HTTP/1.1 enough to answer.
pub(crate) fn read_request(reader: &mut impl BufRead) -> Option<Request> {
    let mut line = String::new();
    if reader.read_line(&mut line).ok()? == 0 {
        return None;
    }
    let mut parts = line.split_whitespace();
    let method = parts.next()?.to_string();
    let target = parts.next()?.to_string();
    let mut headers = Vec::new();
    loop {
        let mut h = String::new();
        if reader.read_line(&mut h).ok()? == 0 {
            return None;
        }
        let h = h.trim_end();
        if h.is_empty() {
            break;
        }
        if let Some((k, v)) = h.split_once(':') {
            headers.push((k.trim().to_string(), v.trim().to_string()));
        }
    }
    let len: usize = headers
        .iter()
        .find(|(k, _)| k.eq_ignore_ascii_case("content-length"))
        .and_then(|(_, v)| v.parse().ok())
        .unwrap_or(0);
    // The body grows with what arrives, so a Content-Length the stream does
    // not back costs nothing.
    let mut body = Vec::new();
    reader
        .take(len.min(16 << 20) as u64)
        .read_to_end(&mut body)
        .ok()?;
    if body.len() != len {
        return None;
    }
    let (path, query) = target.split_once('?').unwrap_or((&target, ""));
    Some(Request {
        method,
        path: url_decode(path),
        query: parse_query(query),
        headers,
        body,
    })
}

/// The real services answer browsers from any origin (Mapillary's Graph
/// API and tiles, Overpass, Nominatim all send `Access-Control-Allow-Origin:
/// *`), so the stand-in does too: the browser app is tested against it from
/// another origin, as it runs in production. Hugging Face also exposes the
/// range headers, which a page needs to read a file piece by piece.
const CORS: &str = "Access-Control-Allow-Origin: *\r\n\
    Access-Control-Expose-Headers: Content-Range, Accept-Ranges, Content-Length\r\n";

pub(crate) fn write_preflight(out: &mut impl Write, close: bool) -> bool {
    let head = format!(
        "HTTP/1.1 204 No Content\r\n{CORS}Access-Control-Allow-Methods: GET, POST, OPTIONS\r\n\
         Access-Control-Allow-Headers: Authorization, Content-Type, Range\r\nAccess-Control-Max-Age: 600\r\n\
         Content-Length: 0\r\n{}\r\n",
        if close { "Connection: close\r\n" } else { "" }
    );
    out.write_all(head.as_bytes())
        .and_then(|_| out.flush())
        .is_ok()
}

pub(crate) fn write_response(out: &mut impl Write, r: &Response, close: bool) -> bool {
    let extra: String = r
        .headers
        .iter()
        .map(|(k, v)| format!("{k}: {v}\r\n"))
        .collect();
    let head = format!(
        "HTTP/1.1 {} {}\r\nContent-Type: {}\r\nContent-Length: {}\r\n{}{extra}{}\r\n",
        r.status,
        reason(r.status),
        r.content_type,
        r.head_length.unwrap_or(r.body.len() as u64),
        if r.cors { CORS } else { "" },
        if close { "Connection: close\r\n" } else { "" }
    );
    out.write_all(head.as_bytes())
        .and_then(|_| out.write_all(&r.body))
        .and_then(|_| out.flush())
        .is_ok()
}

/// Parses every request in `bytes` as one connection would, returning how
/// many were read. For the fuzzer: a hostile client must never make the
/// parser panic, hang or allocate what the bytes do not back.
#[doc(hidden)]
pub fn parse_requests(bytes: &[u8]) -> usize {
    let mut reader = std::io::BufReader::new(bytes);
    let mut n = 0;
    while let Some(req) = read_request(&mut reader) {
        std::hint::black_box(&req.path);
        n += 1;
    }
    n
}
