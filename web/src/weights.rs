//! Mapper's weights, as the worker gets them: downloaded once (with
//! progress) and kept in the Cache API for the next visit (`cache`), or
//! parsed from a local file's bytes. A Lightning checkpoint (MIA's release
//! on Hugging Face) is read by HTTP ranges ([`RangedCheckpoint`]): its
//! directory, `data.pkl` and the state_dict's storages, never the
//! optimizer state; what is kept is the converted safetensors (also when a
//! server without ranges sends the whole checkpoint), so the next visit
//! reads no checkpoint at all — in f16 where the WebGPU adapter has
//! `shader-f16` (half the cache and the GPU's memory), f32 otherwise. All
//! of it runs in the Mapper Web Worker (`crate::worker`), which hands the
//! parsed weights on to its backend; terminating the worker is the
//! cancel.
//!
//! Every request is CORS-simple: Hugging Face's `resolve/` URL redirects to
//! a CDN of another origin whose preflights can fail, and the Fetch
//! standard safelists only `Range: bytes=N-` and `bytes=N-M`. So the file's
//! length comes from a one-byte range at offset 0 (its `Content-Range`),
//! and the ranges the reader plans are all `bytes=N-M`. Whatever keeps the
//! ranges from being read — no `Content-Range` the page may see, a request
//! the network refuses, a 200 instead of a 206, an `ETag` that changes
//! between ranges — ends in one whole-file GET, with the same result. The
//! cached weights keep the `ETag` they were read under; a later visit asks
//! for it again (HEAD, also simple) and downloads a changed file anew,
//! never mixing it with what is cached.

mod cache;

use mapit_mapper::ranged::{parse_content_range, range_header};
use mapit_mapper::{RangedCheckpoint, StoreAs, Weights};

use crate::net;
use cache::{cached, changed, forget, store};

pub use cache::clear_cache;

fn network_failure(url: &str, e: gloo_net::Error) -> String {
    net::network_error(&format!("The weights server ({url})"), e)
}

fn refused(url: &str, status: u16) -> String {
    match status {
        404 => format!(
            "No Mapper weights at {url} (HTTP 404). Set another weights URL in Settings \
             (a Lightning .ckpt or a safetensors file from `mapit weights convert`), or load \
             a local file."
        ),
        401 | 403 => format!(
            "The weights server refused {url} (HTTP {status}): the file needs a login. Set a \
             public weights URL in Settings, or load a local file."
        ),
        s => format!("Downloading the weights from {url} failed (HTTP {s})."),
    }
}

/// Weights as [`fetch_weights`] got them.
pub struct Fetched {
    pub weights: Weights,
    /// The size of what is cached (the converted safetensors for a
    /// checkpoint).
    pub size: u64,
    pub from_cache: bool,
    /// The warning about tensors of the file that the architecture does
    /// not read and that were dropped ([`Weights::ignored_warning`]), for
    /// the model note; MIA's legacy confidence head gets none.
    pub warning: Option<String>,
}

/// Parses weights; the error names where they came from.
pub fn parse(bytes: &[u8], source: &str) -> Result<Weights, String> {
    Weights::from_bytes(bytes).map_err(|e| format!("The weights from {source} are not usable: {e}"))
}

/// Keeps `w` in the cache: `body` as served when it is already safetensors
/// and f32 is wanted, else `w` converted to safetensors of `precision`
/// (never the optimizer state). f32 keeps the values the file holds, so the
/// prediction equals `mapit predict`'s on it; f16 (for an adapter with
/// `shader-f16`) halves the cache and the GPU's memory, and the weights
/// handed on are read back from the f16 bytes, so this visit predicts what
/// the next one, from the cache, will (and what `mapit predict` does on
/// `mapit weights convert --f16`'s file).
async fn keep(
    url: &str,
    w: Weights,
    body: Option<Vec<u8>>,
    precision: StoreAs,
    etag: Option<String>,
) -> Result<Fetched, String> {
    let warning = w.ignored_warning();
    let (weights, bytes) = match (body, precision) {
        (Some(b), StoreAs::F32) if !b.starts_with(b"PK") => (w, b),
        (_, StoreAs::F32) => {
            let b = w.to_safetensors(StoreAs::F32);
            (w, b)
        }
        (_, StoreAs::F16) => {
            let b = w.to_safetensors(StoreAs::F16);
            drop(w);
            (parse(&b, &format!("the f16 conversion of {url}"))?, b)
        }
    };
    store(url, &bytes, etag.as_deref()).await;
    Ok(Fetched {
        weights,
        size: bytes.len() as u64,
        from_cache: false,
        warning,
    })
}

/// The weights at `url`: from the cache (unless the file changed since),
/// else downloaded with `progress` (bytes so far, and the total once known)
/// and then cached. A checkpoint is read by ranges where the server lets
/// the page (see the module doc); otherwise, or for a safetensors file, the
/// whole file is read the ordinary way. A download is kept in `precision`
/// (see `keep`); cached weights are used in whichever precision an
/// earlier visit kept them. Runs in the Mapper worker, whose termination
/// is the cancel.
pub async fn fetch_weights(
    url: &str,
    precision: StoreAs,
    progress: impl Fn(u64, Option<u64>),
) -> Result<Fetched, String> {
    if let Some((b, etag)) = cached(url).await {
        if !changed(url, etag.as_deref()).await {
            return Ok(Fetched {
                weights: parse(&b, url)?,
                size: b.len() as u64,
                from_cache: true,
                warning: None,
            });
        }
        forget(url).await;
    }
    // A safetensors file is read whole; anything else may be a checkpoint.
    let path = url.split(['?', '#']).next().unwrap_or(url);
    if !path.ends_with(".safetensors") {
        // The length, from a simple range at offset 0 (see the module doc).
        let probe = vec![("Range".to_string(), range_header(&(0..1)))];
        // A network error here is answered by the whole-file GET below.
        if let Ok(first) =
            net::get_with_progress(url, &probe, 60_000, |n, _| progress(n, None)).await
        {
            match first.status {
                200 => {
                    let w = parse(&first.body, url)?;
                    let etag = first.etag.clone();
                    return keep(url, w, Some(first.body), precision, etag).await;
                }
                206 => {
                    if let Some((w, etag)) = read_ranges(url, first, &progress).await? {
                        return keep(url, w, None, precision, etag).await;
                    }
                    // Not a ZIP archive, or the ranges could not be read:
                    // the whole file below.
                }
                s => return Err(refused(url, s)),
            }
        }
    }
    let a = net::get_with_progress(url, &[], 30 * 60_000, &progress)
        .await
        .map_err(|e| network_failure(url, e))?;
    if !a.ok() {
        return Err(refused(url, a.status));
    }
    let w = parse(&a.body, url)?;
    let etag = a.etag.clone();
    keep(url, w, Some(a.body), precision, etag).await
}

/// The rest of a ranged read whose first answer was a 206 for its first
/// byte: the state_dict's weights and the `ETag` they were read under.
/// `None` when the ranges cannot be read to the end (no usable
/// `Content-Range`, a request that fails, a 200, the `ETag` changing) or
/// the file is no ZIP archive: the caller reads the whole file instead.
async fn read_ranges(
    url: &str,
    first: net::Answer,
    progress: &impl Fn(u64, Option<u64>),
) -> Result<Option<(Weights, Option<String>)>, String> {
    let unusable =
        |e: mapit_mapper::WeightsError| format!("The checkpoint at {url} is not usable: {e}");
    let not_zip = |e: &mapit_mapper::WeightsError| {
        matches!(
            e,
            mapit_mapper::WeightsError::Zip(mapit_core::zip::ZipError::NotZip)
        )
    };
    let Some((_, total)) = first.content_range.as_deref().and_then(parse_content_range) else {
        return Ok(None);
    };
    let etag = first.etag;
    let mut reader = RangedCheckpoint::new(total);
    while !reader.is_complete() {
        for want in reader.wanted().to_vec() {
            let done = reader.transferred();
            let sd = reader.state_dict_bytes();
            let total = (sd > 0).then_some(sd);
            let Ok(a) = net::get_with_progress(
                url,
                &[("Range".to_string(), range_header(&want))],
                30 * 60_000,
                |n, _| progress(done + n, total),
            )
            .await
            else {
                return Ok(None);
            };
            match a.status {
                206 if a.etag == etag => {}
                // A 200, or another version of the file: read it whole.
                200 | 206 => return Ok(None),
                s => return Err(refused(url, s)),
            }
            match reader.supply_answer(want, a.content_range.as_deref(), a.body) {
                Err(e) if not_zip(&e) => return Ok(None),
                Err(mapit_mapper::WeightsError::Ranged(_)) => return Ok(None),
                r => r.map_err(unusable)?,
            }
        }
    }
    reader.finish().map(|w| Some((w, etag))).map_err(unusable)
}
