//! The worker's copy of the weights in the Cache API: what a download
//! leaves there (the converted safetensors, with the `ETag` it was read
//! under), whether that copy is still the file at its URL, and the page's
//! "Delete cached weights". Both the page and the worker have `caches`.

use wasm_bindgen::JsCast;
use wasm_bindgen_futures::JsFuture;

use crate::net;

/// The Cache API bucket; bump the suffix when the cached form changes.
const CACHE: &str = "mapit-weights-v2";

/// The Cache API of the page or of the worker (both have `caches`).
fn caches() -> Option<web_sys::CacheStorage> {
    js_sys::Reflect::get(&js_sys::global(), &"caches".into())
        .ok()?
        .dyn_into()
        .ok()
}

async fn cache() -> Option<web_sys::Cache> {
    let c = JsFuture::from(caches()?.open(CACHE)).await.ok()?;
    c.dyn_into().ok()
}

/// The header of a cached entry that holds the `ETag` it was read under.
const ETAG_HEADER: &str = "x-mapit-etag";

/// The cached weights for `url` and the `ETag` they were read under.
pub(super) async fn cached(url: &str) -> Option<(Vec<u8>, Option<String>)> {
    let c = cache().await?;
    let hit = JsFuture::from(c.match_with_str(url)).await.ok()?;
    let resp: web_sys::Response = hit.dyn_into().ok()?;
    let etag = resp.headers().get(ETAG_HEADER).ok().flatten();
    let buf = JsFuture::from(resp.array_buffer().ok()?).await.ok()?;
    Some((js_sys::Uint8Array::new(&buf).to_vec(), etag))
}

/// Keeps `bytes` as the weights for `url`, read under `etag`.
pub(super) async fn store(url: &str, bytes: &[u8], etag: Option<&str>) {
    let Some(c) = cache().await else { return };
    let arr = js_sys::Uint8Array::from(bytes);
    let init = web_sys::ResponseInit::new();
    if let Some(e) = etag {
        let Ok(headers) = web_sys::Headers::new() else {
            return;
        };
        if headers.set(ETAG_HEADER, e).is_err() {
            return;
        }
        init.set_headers(&headers);
    }
    let Ok(resp) = web_sys::Response::new_with_opt_buffer_source_and_init(Some(&arr), &init) else {
        return;
    };
    // A full cache (quota) only costs the next visit a download.
    let _ = JsFuture::from(c.put_with_str(url, &resp)).await;
}

/// Whether the file at `url` is no longer the one read under `etag`: its
/// `ETag` now (a HEAD, which follows the redirect like the GETs) differs.
/// Without an `ETag` to compare, or without an answer (offline), the cached
/// weights stand.
pub(super) async fn changed(url: &str, etag: Option<&str>) -> bool {
    let Some(etag) = etag else { return false };
    let mut call = net::Call::get(url);
    call.method = "HEAD";
    call.timeout_ms = 15_000;
    match net::send(&call).await {
        Ok(a) if a.ok() => a.etag.is_some_and(|now| now != etag),
        _ => false,
    }
}

/// Drops the cached weights for `url` (the file changed).
pub(super) async fn forget(url: &str) {
    if let Some(c) = cache().await {
        let _ = JsFuture::from(c.delete_with_str(url)).await;
    }
}

/// Forgets every cached weights file.
pub async fn clear_cache() {
    if let Some(caches) = caches() {
        let _ = JsFuture::from(caches.delete(CACHE)).await;
    }
}
