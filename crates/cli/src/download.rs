//! Fetching a checkpoint by URL for `mapit weights convert --from-url`.
//!
//! MIA's released checkpoint carries the optimizer state, twice the
//! weights' size again. The requests here are HTTP `Range` requests that
//! [`RangedCheckpoint`] plans (the end of the archive, `data.pkl`, the
//! state_dict's storages), so the optimizer state never crosses the
//! network. A server that ignores `Range` answers 200 with the whole file,
//! which is read the ordinary way: the same weights, more bytes.
//!
//! Hugging Face's `resolve/` URL answers 302 to a signed URL on its CDN,
//! with the file's metadata (`X-Linked-ETag`: its SHA-256, `X-Linked-Size`,
//! `X-Repo-Commit`) on that answer only. The first request therefore does
//! not follow redirects: it reads the metadata, and every request after it
//! goes to the one signed URL, so all ranges come from the version the
//! redirect named. The `ETag` of the first ranged answer is pinned too: a
//! range answered under another one (the file changed) is an error, never
//! mixed in. A whole file is checked against its known SHA-256 (the
//! `X-Linked-ETag`, or [`KNOWN_SHA256`] for MIA's release).

use std::time::Duration;

use anyhow::{anyhow, bail, ensure, Context, Result};
use mapit_mapper::ranged::{first_range_header, range_header};
use mapit_mapper::{RangedCheckpoint, Weights};

/// What one download did.
pub struct Fetched {
    /// The validated weights.
    pub weights: Weights,
    /// Body bytes received.
    pub transferred: u64,
    /// The checkpoint's size.
    pub file_len: u64,
    /// Requests sent.
    pub requests: u32,
    /// Whether the server honoured the ranges.
    pub ranged: bool,
}

/// SHA-256 of released checkpoints, by URL: what a whole-file download of
/// one of them must hash to (the value a public loader pins for MIA's).
pub const KNOWN_SHA256: &[(&str, &str)] = &[(
    "https://huggingface.co/mapitanywhere/mapper/resolve/main/weights/mapper-excl-ood/model.ckpt",
    "51a063fa03c24984bcf4bbd15d64011d83f72af209727bc6a5c3caee5aea2735",
)];

struct Answer {
    status: u16,
    content_range: Option<String>,
    etag: Option<String>,
    /// `Location` of a redirect.
    location: Option<String>,
    /// Hugging Face's `X-Linked-ETag` (the SHA-256 of an LFS file, quoted).
    linked_etag: Option<String>,
    body: Vec<u8>,
}

fn agent(redirects: u32) -> ureq::Agent {
    ureq::Agent::config_builder()
        .tls_config(mapit_engine::http::tls_config())
        .http_status_as_error(false)
        .max_redirects(redirects)
        .user_agent(mapit_engine::http::USER_AGENT)
        .timeout_global(Some(Duration::from_secs(600)))
        .build()
        .new_agent()
}

/// The SHA-256 a whole download of `url` must have, if one is known: the
/// redirect's `X-Linked-ETag` when it is one, else [`KNOWN_SHA256`].
fn known_sha256(url: &str, linked_etag: Option<&str>) -> Option<String> {
    let linked = linked_etag
        .map(|e| {
            e.trim()
                .trim_start_matches("W/")
                .trim_matches('"')
                .to_ascii_lowercase()
        })
        .filter(|e| e.len() == 64 && e.bytes().all(|b| b.is_ascii_hexdigit()));
    linked.or_else(|| {
        KNOWN_SHA256
            .iter()
            .find(|(u, _)| *u == url)
            .map(|(_, h)| (*h).to_string())
    })
}

/// Checks a whole file against the SHA-256 it must have.
fn check_sha256(url: &str, bytes: &[u8], expected: Option<&str>) -> Result<()> {
    let Some(expected) = expected else {
        return Ok(());
    };
    let digest = ring::digest::digest(&ring::digest::SHA256, bytes);
    let got: String = digest.as_ref().iter().map(|b| format!("{b:02x}")).collect();
    ensure!(
        got == expected,
        "{url}: the downloaded file has SHA-256 {got}, not the {expected} it is published with; \
         it is not the released checkpoint (or arrived damaged): run again, or pass a local file"
    );
    Ok(())
}

/// One GET with `Range: range`, retried on transport errors and 5xx.
fn get(agent: &ureq::Agent, url: &str, range: &str, requests: &mut u32) -> Result<Answer> {
    let mut last = String::new();
    for attempt in 0..4u32 {
        if attempt > 0 {
            std::thread::sleep(Duration::from_millis(500 << attempt));
        }
        *requests += 1;
        let resp = match agent.get(url).header("Range", range).call() {
            Ok(r) => r,
            Err(e) => {
                last = e.to_string();
                continue;
            }
        };
        let status = resp.status().as_u16();
        let header = |name: &str| {
            resp.headers()
                .get(name)
                .and_then(|v| v.to_str().ok())
                .map(str::to_string)
        };
        let content_range = header("content-range");
        let etag = header("etag");
        let location = header("location");
        let linked_etag = header("x-linked-etag");
        let body = match resp.into_body().with_config().limit(16 << 30).read_to_vec() {
            Ok(b) => b,
            Err(e) => {
                last = e.to_string();
                continue;
            }
        };
        if (500..600).contains(&status) || status == 429 {
            last = format!("HTTP {status}");
            continue;
        }
        return Ok(Answer {
            status,
            content_range,
            etag,
            location,
            linked_etag,
            body,
        });
    }
    bail!("{url}: {last} (after 4 attempts)")
}

/// `location` resolved against `base` as RFC 3986 says (a redirect may
/// name a path, a relative path or another host).
fn absolute(base: &str, location: &str) -> Result<String> {
    let base = url::Url::parse(base).with_context(|| format!("{base}: not a URL"))?;
    let target = base
        .join(location)
        .with_context(|| format!("{base}: the redirect to {location:?} is not a URL"))?;
    Ok(target.into())
}

fn refused(url: &str, a: &Answer) -> anyhow::Error {
    let snippet: String = String::from_utf8_lossy(&a.body[..a.body.len().min(200)])
        .trim()
        .to_string();
    match a.status {
        404 => anyhow!(
            "{url}: HTTP 404, no checkpoint at this URL ({snippet}); pass another with --from-url URL, or a local file"
        ),
        401 | 403 => anyhow!(
            "{url}: HTTP {}, the server refuses the download ({snippet}); a gated or private repository needs a URL that can be fetched without a login",
            a.status
        ),
        s => anyhow!("{url}: HTTP {s} ({snippet})"),
    }
}

/// Downloads the state_dict of the checkpoint at `url`; `progress(done,
/// total)` is called after each answer (total known once `data.pkl` is in).
pub fn fetch_checkpoint(url: &str, progress: &mut dyn FnMut(u64, Option<u64>)) -> Result<Fetched> {
    let not_following = agent(0);
    let agent = agent(10);
    let mut requests = 0;
    // Not followed: a redirect's headers name the file's version and hash.
    let mut first = get(&not_following, url, &first_range_header(), &mut requests)?;
    let mut source = url.to_string();
    let mut linked_etag = None;
    if (300..400).contains(&first.status) {
        let Some(location) = first.location.clone() else {
            bail!("{url}: HTTP {} without a Location", first.status);
        };
        source = absolute(url, &location)?;
        linked_etag = first.linked_etag.take();
        first = get(&agent, &source, &first_range_header(), &mut requests)?;
    }
    let sha256 = known_sha256(url, linked_etag.as_deref());
    let whole = |a: Answer, requests: u32| -> Result<Fetched> {
        let len = a.body.len() as u64;
        check_sha256(url, &a.body, sha256.as_deref())?;
        let weights = Weights::from_bytes(&a.body).with_context(|| url.to_string())?;
        Ok(Fetched {
            weights,
            transferred: len,
            file_len: len,
            requests,
            ranged: false,
        })
    };
    match first.status {
        200 => return whole(first, requests),
        206 => {}
        _ => return Err(refused(url, &first)),
    }
    let pinned = first.etag.clone();
    let mut reader =
        RangedCheckpoint::from_first_answer(first.content_range.as_deref(), first.body)
            .with_context(|| url.to_string())?;
    progress(reader.transferred(), None);
    while !reader.is_complete() {
        for want in reader.wanted().to_vec() {
            let a = get(&agent, &source, &range_header(&want), &mut requests)?;
            match a.status {
                206 if a.etag != pinned => bail!(
                    "{url}: the file changed while it was read (ETag {} became {}); run again",
                    pinned.as_deref().unwrap_or("none"),
                    a.etag.as_deref().unwrap_or("none")
                ),
                206 => {}
                // The server stopped honouring ranges: the whole file it
                // sent is as good.
                200 => return whole(a, requests),
                _ => return Err(refused(url, &a)),
            }
            reader
                .supply_answer(want, a.content_range.as_deref(), a.body)
                .with_context(|| url.to_string())?;
            let sd = reader.state_dict_bytes();
            progress(reader.transferred(), (sd > 0).then_some(sd));
        }
    }
    let (transferred, reader_len) = (reader.transferred(), reader.file_len());
    let weights = reader.finish().with_context(|| url.to_string())?;
    Ok(Fetched {
        weights,
        transferred,
        file_len: reader_len,
        requests,
        ranged: true,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_whole_file_is_checked_against_its_known_sha256() {
        // SHA-256 of "abc" (FIPS 180-2, appendix B.1).
        let abc = "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad";
        let linked = format!("\"{abc}\"");
        let url = "http://example.org/x.ckpt";
        assert_eq!(known_sha256(url, Some(&linked)).as_deref(), Some(abc));
        assert!(check_sha256(url, b"abc", Some(abc)).is_ok());
        let e = check_sha256(url, b"abd", Some(abc))
            .unwrap_err()
            .to_string();
        assert!(e.contains(abc) && e.contains(url), "{e}");
        // An ETag that is no SHA-256 (a small file's git blob id) is none.
        assert_eq!(known_sha256(url, Some("\"9eb98c817f04b051b3bc\"")), None);
        assert_eq!(
            known_sha256(KNOWN_SHA256[0].0, None).as_deref(),
            Some(KNOWN_SHA256[0].1)
        );
        assert!(check_sha256(url, b"anything", None).is_ok());
    }

    #[test]
    fn relative_redirects_keep_the_origin() {
        let hub = "https://huggingface.co/a/b/resolve/main/f";
        assert_eq!(
            absolute(hub, "/api/resolve-cache/x").unwrap(),
            "https://huggingface.co/api/resolve-cache/x"
        );
        assert_eq!(
            absolute(hub, "g?x=1").unwrap(),
            "https://huggingface.co/a/b/resolve/main/g?x=1"
        );
        assert_eq!(
            absolute(hub, "//cdn.example/y").unwrap(),
            "https://cdn.example/y"
        );
        assert_eq!(
            absolute("http://h/x", "https://cdn/y?s=1").unwrap(),
            "https://cdn/y?s=1"
        );
    }
}
