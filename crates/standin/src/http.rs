//! Just enough HTTP/1.1 for a test server: requests with keep-alive,
//! query strings, `Content-Length` bodies; responses with faults applied.

use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::time::Duration;

use crate::{routes, Fault, State};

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
}

impl Response {
    pub fn json(status: u16, body: impl Into<Vec<u8>>) -> Response {
        Response {
            status,
            content_type: "application/json",
            body: body.into(),
        }
    }
    pub fn text(status: u16, body: &str) -> Response {
        Response {
            status,
            content_type: "text/plain; charset=utf-8",
            body: body.as_bytes().to_vec(),
        }
    }
}

fn reason(status: u16) -> &'static str {
    match status {
        200 => "OK",
        400 => "Bad Request",
        401 => "Unauthorized",
        404 => "Not Found",
        429 => "Too Many Requests",
        500 => "Internal Server Error",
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

fn read_request(reader: &mut BufReader<TcpStream>) -> Option<Request> {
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
    let mut body = vec![0; len.min(16 << 20)];
    reader.read_exact(&mut body).ok()?;
    let (path, query) = target.split_once('?').unwrap_or((&target, ""));
    Some(Request {
        method,
        path: url_decode(path),
        query: parse_query(query),
        headers,
        body,
    })
}

/// Serves one connection until the client closes it or asks to.
pub(crate) fn serve_connection(stream: TcpStream, state: &State) {
    let _ = stream.set_read_timeout(Some(Duration::from_secs(30)));
    let Ok(write_half) = stream.try_clone() else {
        return;
    };
    let mut reader = BufReader::new(stream);
    let mut out = write_half;
    while let Some(req) = read_request(&mut reader) {
        let close = req
            .header("connection")
            .is_some_and(|c| c.eq_ignore_ascii_case("close"));
        if req.method == "OPTIONS" {
            // A CORS preflight (the browser app sends `Authorization`, so
            // every Graph and tile request has one). It is no request to
            // the service: it neither counts nor consumes a fault.
            if !write_preflight(&mut out, close) || close {
                break;
            }
            continue;
        }
        let (service, response) = routes::handle(state, &req);
        let fault = service.and_then(|s| {
            *state.counts.lock().expect("counts").entry(s).or_default() += 1;
            let mut faults = state.faults.lock().expect("faults");
            let queue = faults.get_mut(&s)?;
            (!queue.is_empty()).then(|| queue.remove(0))
        });
        let keep = match fault {
            None => write_response(&mut out, &response, close),
            Some(Fault::Slow(ms)) => {
                std::thread::sleep(Duration::from_millis(ms));
                write_response(&mut out, &response, close)
            }
            Some(Fault::RateLimited) => {
                let body = state.data.rate_limit_body.clone();
                write_response(&mut out, &Response::json(429, body), close)
            }
            Some(Fault::ServerError) => write_response(
                &mut out,
                &Response::text(500, "Internal Server Error"),
                close,
            ),
            Some(Fault::Truncated) => {
                // Promise at least one byte more than is sent, so even an
                // empty answer arrives truncated.
                let declared = response.body.len().max(1);
                let head = format!(
                    "HTTP/1.1 {} {}\r\nContent-Type: {}\r\nContent-Length: {}\r\n{CORS}Connection: close\r\n\r\n",
                    response.status,
                    reason(response.status),
                    response.content_type,
                    declared
                );
                let _ = out.write_all(head.as_bytes());
                let _ = out.write_all(&response.body[..response.body.len() / 2]);
                let _ = out.flush();
                false
            }
        };
        if !keep || close {
            break;
        }
    }
}

/// The real services answer browsers from any origin (Mapillary's Graph
/// API and tiles, Overpass, Nominatim all send `Access-Control-Allow-Origin:
/// *`), so the stand-in does too: the browser app is tested against it from
/// another origin, as it runs in production.
const CORS: &str = "Access-Control-Allow-Origin: *\r\n";

fn write_preflight(out: &mut TcpStream, close: bool) -> bool {
    let head = format!(
        "HTTP/1.1 204 No Content\r\n{CORS}Access-Control-Allow-Methods: GET, POST, OPTIONS\r\n\
         Access-Control-Allow-Headers: Authorization, Content-Type\r\nAccess-Control-Max-Age: 600\r\n\
         Content-Length: 0\r\n{}\r\n",
        if close { "Connection: close\r\n" } else { "" }
    );
    out.write_all(head.as_bytes())
        .and_then(|_| out.flush())
        .is_ok()
}

fn write_response(out: &mut TcpStream, r: &Response, close: bool) -> bool {
    let head = format!(
        "HTTP/1.1 {} {}\r\nContent-Type: {}\r\nContent-Length: {}\r\n{CORS}{}\r\n",
        r.status,
        reason(r.status),
        r.content_type,
        r.body.len(),
        if close { "Connection: close\r\n" } else { "" }
    );
    out.write_all(head.as_bytes())
        .and_then(|_| out.write_all(&r.body))
        .and_then(|_| out.flush())
        .is_ok()
}
