//! The page's only transport: `fetch` through gloo-net, with headers, a
//! body, a timeout and download progress. Answers come back as status +
//! bytes so that the sans-I/O crates (`mapit-mapillary`, `mapit-osm`)
//! classify them exactly as the CLI does; only failures to get any answer
//! are errors here, as gloo-net's [`Error`].
//!
//! gloo-net sends the request and reads the answer (status, headers, the
//! whole body, or its `ReadableStream` chunk by chunk for the weights'
//! progress bar). The request itself is a `web_sys::Request` handed to
//! gloo-net whole rather than made with its `RequestBuilder`, for two
//! reasons of gloo-net 0.6: the builder re-serialises the URL and appends
//! an `&` to one that already has a query (every Graph API URL, which
//! `mapit-mapillary` builds byte for byte), and its `Headers::set` throws a
//! JS exception where `web_sys::Headers::set` returns an error. The
//! timeout is an `AbortSignal` on that request, which aborts the body's
//! stream as well as the wait for headers.

use gloo_net::http::{Request, Response};
use gloo_net::Error;
use gloo_utils::errors::JsError;
use wasm_bindgen::{JsCast, JsValue};
use wasm_bindgen_futures::JsFuture;

/// A JS exception as text; its `message` when it has one.
pub fn js_text(v: JsValue) -> String {
    v.dyn_ref::<js_sys::Error>()
        .map(|e| String::from(e.message()))
        .or_else(|| v.as_string())
        .unwrap_or_else(|| format!("{v:?}"))
}

/// A JS exception as gloo-net's error, keeping the exception's name
/// (`TimeoutError`, `TypeError`) where there is one.
fn failure(v: JsValue) -> Error {
    match JsError::try_from(v) {
        Ok(e) => Error::JsError(e),
        Err(other) => Error::GlooError(other.to_string()),
    }
}

/// One HTTP exchange's answer.
pub struct Answer {
    pub status: u16,
    pub body: Vec<u8>,
    /// `Content-Range` of a 206 answer.
    pub content_range: Option<String>,
    /// The `ETag`, where the server sends and exposes one.
    pub etag: Option<String>,
}

impl Answer {
    pub fn ok(&self) -> bool {
        (200..300).contains(&self.status)
    }
}

/// A request to send.
pub struct Call<'a> {
    pub url: &'a str,
    pub method: &'a str,
    pub headers: &'a [(String, String)],
    pub body: Option<&'a str>,
    pub content_type: Option<&'a str>,
    /// Give up after this long (a hung server must not hang the page).
    pub timeout_ms: u32,
}

impl<'a> Call<'a> {
    pub fn get(url: &'a str) -> Self {
        Call {
            url,
            method: "GET",
            headers: &[],
            body: None,
            content_type: None,
            timeout_ms: 60_000,
        }
    }
}

/// What went wrong before any answer arrived. `what` names the service
/// for the message; URLs carrying no secret may be shown.
pub fn network_error(what: &str, e: Error) -> String {
    let (name, text) = match &e {
        Error::JsError(j) => (j.name.as_str(), j.message.clone()),
        other => ("", other.to_string()),
    };
    if matches!(name, "TimeoutError" | "AbortError")
        || text.contains("timed out")
        || text.contains("aborted")
    {
        format!("{what} did not answer in time.")
    } else {
        format!("{what} could not be reached ({text}). Check the network connection.")
    }
}

/// The request of `call`, with its timeout (see the module docs for why
/// it is not made with gloo-net's builder).
fn request(call: &Call<'_>) -> Result<Request, Error> {
    let init = web_sys::RequestInit::new();
    init.set_method(call.method);
    let headers = web_sys::Headers::new().map_err(failure)?;
    for (k, v) in call.headers {
        headers.set(k, v).map_err(failure)?;
    }
    if let Some(ct) = call.content_type {
        headers.set("Content-Type", ct).map_err(failure)?;
    }
    init.set_headers(&headers);
    if let Some(b) = call.body {
        init.set_body(&JsValue::from_str(b));
    }
    init.set_signal(Some(&web_sys::AbortSignal::timeout_with_u32(
        call.timeout_ms,
    )));
    web_sys::Request::new_with_str_and_init(call.url, &init)
        .map(Request::from)
        .map_err(failure)
}

async fn start(call: &Call<'_>) -> Result<Response, Error> {
    request(call)?.send().await
}

/// Sends `call`; `Err` only when no complete answer arrived (network down,
/// CORS refused, timeout, a body cut short).
pub async fn send(call: &Call<'_>) -> Result<Answer, Error> {
    let resp = start(call).await?;
    let content_range = resp.headers().get("content-range");
    let etag = resp.headers().get("etag");
    Ok(Answer {
        status: resp.status(),
        body: resp.binary().await?,
        content_range,
        etag,
    })
}

/// Like [`send`] for a GET with `headers`, reporting `(received, total)`
/// bytes as the body streams in (`total` from `Content-Length`, when the
/// server sends one). The Mapper worker runs it; terminating the worker
/// is what cancels it.
pub async fn get_with_progress(
    url: &str,
    headers: &[(String, String)],
    timeout_ms: u32,
    progress: impl Fn(u64, Option<u64>),
) -> Result<Answer, Error> {
    let mut call = Call::get(url);
    call.timeout_ms = timeout_ms;
    call.headers = headers;
    let resp = start(&call).await?;
    let status = resp.status();
    let content_range = resp.headers().get("content-range");
    let etag = resp.headers().get("etag");
    let total = resp
        .headers()
        .get("content-length")
        .and_then(|v| v.parse::<u64>().ok());
    let Some(stream) = resp.body() else {
        return Ok(Answer {
            status,
            body: Vec::new(),
            content_range,
            etag,
        });
    };
    let reader: web_sys::ReadableStreamDefaultReader = stream.get_reader().unchecked_into();
    let mut body = Vec::with_capacity(total.unwrap_or(0).min(1 << 30) as usize);
    loop {
        let chunk = JsFuture::from(reader.read()).await.map_err(failure)?;
        let done = js_sys::Reflect::get(&chunk, &"done".into())
            .map_err(failure)?
            .as_bool()
            .unwrap_or(true);
        if done {
            break;
        }
        let value = js_sys::Reflect::get(&chunk, &"value".into()).map_err(failure)?;
        let bytes: js_sys::Uint8Array = value.unchecked_into();
        let at = body.len();
        body.resize(at + bytes.length() as usize, 0);
        bytes.copy_to(&mut body[at..]);
        progress(body.len() as u64, total);
    }
    Ok(Answer {
        status,
        body,
        content_range,
        etag,
    })
}

/// A short, printable excerpt of a plain-text error body.
pub fn excerpt(body: &[u8]) -> String {
    let t = String::from_utf8_lossy(body);
    let t: String = t.split_whitespace().collect::<Vec<_>>().join(" ");
    if t.chars().count() > 160 {
        format!("{}…", t.chars().take(160).collect::<String>())
    } else {
        t
    }
}
