//! Hugging Face's download path as the Hub answers it, for clients that must
//! cope with it (the browser app above all).
//!
//! `https://huggingface.co/<repo>/resolve/<rev>/<file>` does not send a large
//! file itself: it answers `302 Found` (to GET and HEAD alike) with a
//! `Location` on a CDN of another origin (`cas-bridge.xethub.hf.co`, a
//! signed URL), and the file's metadata on that first answer only:
//! `X-Linked-Size`, `X-Linked-ETag` (the SHA-256 of the contents, quoted),
//! `ETag` and `X-Repo-Commit`. The CDN serves GET and HEAD with ranges (206,
//! `Content-Range`), its own `ETag`, and CORS on the answer
//! (`Access-Control-Allow-Origin: *`, exposing `Content-Range`, `ETag`, …);
//! its CORS preflights have been seen failing ("does not have HTTP ok
//! status"), so a page gets the file only with CORS-simple requests (a
//! `Range: bytes=N-M`, never a suffix range `bytes=-N`).
//!
//! [`HfMode`] picks how `/hf/…` answers: `direct` serves the file at the
//! resolve URL itself (the stand-in's default), `redirect` answers as the
//! Hub does, with the CDN on a second port of 127.0.0.1 (another origin),
//! and `strict` also refuses the CDN's preflights with a 403 without CORS
//! headers. The CDN's path is `/hf-cdn/{owner}/{repo}/{rev}/{file}` with a
//! stand-in signature in the query; without it the CDN answers 403, as S3
//! does to an unsigned request.

use std::sync::atomic::{AtomicU64, Ordering};

use crate::http::{Request, Response};
use crate::modes::HfMode;
use crate::state::State;

/// The commit every resolve answer names (a fixed, made-up revision).
pub(crate) const REPO_COMMIT: &str = "5e1f2a0c9d8b7a6f5e4d3c2b1a0f9e8d7c6b5a49";

/// The stand-in's signature on CDN URLs (checked for presence only).
const SIGNATURE: &str =
    "X-Amz-Algorithm=AWS4-HMAC-SHA256&X-Amz-Expires=3600&X-Amz-Signature=5374616e642d696e";

/// The CDN path prefix.
pub(crate) const CDN_PREFIX: &str = "/hf-cdn/";

/// `"<sha256 hex>"`: the Hub's `X-Linked-ETag` of a file.
fn linked_etag(bytes: &[u8]) -> String {
    let d = ring::digest::digest(&ring::digest::SHA256, bytes);
    let hex: String = d.as_ref().iter().map(|b| format!("{b:02x}")).collect();
    format!("\"{hex}\"")
}

/// The CDN's own ETag: another value than the linked one, as on the Hub
/// (derived from the contents, so a changed file changes it).
fn cdn_etag(bytes: &[u8]) -> String {
    let d = ring::digest::digest(&ring::digest::SHA1_FOR_LEGACY_USE_ONLY, bytes);
    let hex: String = d.as_ref().iter().map(|b| format!("{b:02x}")).collect();
    format!("\"{hex}-1\"")
}

/// In a redirect mode, the Hub's answer to `resolve/` (`rest` is
/// `{owner}/{repo}/resolve/{rev}/{file}`, `bytes` the file): a 302 to the
/// CDN carrying the file's metadata. `None` in [`HfMode::Direct`].
pub(crate) fn resolve(state: &State, rest: &str, bytes: &[u8]) -> Option<Response> {
    let mode = state.modes.lock().expect("modes").hf;
    if mode == HfMode::Direct {
        return None;
    }
    // Each redirect signs a new URL (as the Hub's expire), so no HTTP
    // cache serves one file's answer for another version's.
    static SIGNED: AtomicU64 = AtomicU64::new(0);
    let n = SIGNED.fetch_add(1, Ordering::Relaxed);
    let cdn_path = rest.replacen("/resolve/", "/", 1);
    let mut r = Response::new(302, "text/plain; charset=utf-8", Vec::new());
    let etag = linked_etag(bytes);
    r.headers.push((
        "Location",
        format!(
            "{}{CDN_PREFIX}{cdn_path}?{SIGNATURE}&X-Amz-Date={n:08}",
            state.hf_cdn_base
        ),
    ));
    r.headers.push(("X-Linked-Size", bytes.len().to_string()));
    r.headers.push(("X-Linked-ETag", etag.clone()));
    r.headers.push(("ETag", etag));
    r.headers.push(("X-Repo-Commit", REPO_COMMIT.to_string()));
    r.headers.push((
        "Access-Control-Expose-Headers",
        "X-Repo-Commit, X-Linked-Size, X-Linked-ETag, ETag".to_string(),
    ));
    Some(r)
}

/// The CDN's answer for `rest` (`{owner}/{repo}/{rev}/{file}`): the
/// resolve path it stands for, or a 403 for an unsigned URL.
pub(crate) fn cdn_path(rest: &str, req: &Request) -> Result<String, Response> {
    if req.param("X-Amz-Signature").is_none() {
        let mut r = Response::new(
            403,
            "application/xml",
            b"<?xml version=\"1.0\" encoding=\"UTF-8\"?><Error><Code>AccessDenied</Code><Message>Access Denied</Message></Error>".to_vec(),
        );
        r.headers.push(("X-Cache", "Error from cloudfront".into()));
        return Err(r);
    }
    let parts: Vec<&str> = rest.splitn(4, '/').collect();
    match parts.as_slice() {
        [owner, repo, rev, file] => Ok(format!("{owner}/{repo}/resolve/{rev}/{file}")),
        _ => Err(Response::text(404, "Not Found")),
    }
}

/// The CDN's headers on a file answer.
pub(crate) fn cdn_headers(r: &mut Response, bytes: &[u8], file: &str) {
    let name = file.rsplit('/').next().unwrap_or(file);
    r.headers.push(("ETag", cdn_etag(bytes)));
    r.headers
        .push(("Cache-Control", "public, max-age=31536000".into()));
    r.headers.push((
        "Content-Disposition",
        format!("inline; filename*=UTF-8''{name}; filename=\"{name}\";"),
    ));
    r.headers.push(("X-Cache", "Hit from cloudfront".into()));
    r.headers.push((
        "Access-Control-Expose-Headers",
        "Accept-Ranges, Content-Range, Content-Type, Content-Disposition, ETag, X-Cache".into(),
    ));
}

/// Whether the preflight `req` is refused ([`HfMode::Strict`] at the CDN).
pub(crate) fn refuses_preflight(state: &State, req: &Request) -> bool {
    req.path.starts_with(CDN_PREFIX) && state.modes.lock().expect("modes").hf == HfMode::Strict
}
